"""How the dashboard shows a trend signal: the profile's ``status:`` entry for it, else its SI unit.

The live status line of ``rtctl run`` already says what an operator reads
(:class:`rtctl.profile.schema.StatusField`): a label (θ), a display unit
(deg, mm), a reference subtracted first (180 deg: "from upright"), a wrap
into ±180°, names for a code (a region or mode), and a sign: ``negative_when``
names a signal that negates the value while it reads >= 0.5 (cp1h-cart's
pulse frequency, negative while ``output:direction`` is 1).  A trend signal
with the same source is shown the same way (by the status line's own rule,
:func:`rtctl.log.status.displayed`), on the charts, as its latest value and in
the CSV export; one without is shown in SI, with its channel's unit.  The sign
is read from the trend's own column of that signal (an output as written): a
``web.signals`` list that leaves it out shows the value unsigned, and its label
says so.
"""

from __future__ import annotations

import numpy as np

from rtctl.log.status import display_factor, displayed, label_of


def display_of(source: str, kind: str, name: str, unit: str, profile) -> dict:
    """The display of one trend signal (JSON-able; sent to the web process and the page).

    Parameters
    ----------
    source
        ``input:NAME``, ``output:NAME`` or ``trace:NAME``.
    unit
        The SI unit of the signal (``"1"`` for a trace).
    profile
        The loaded profile (its ``status`` entries and channels).
    """
    field = next((f for f in profile.status if f.source == source), None)
    if field is None:
        return {"label": name, "unit": unit, "factor": 1.0, "reference": 0.0, "wrap": False, "names": [],
                "negative_when": None, "from_status": False}
    return {"label": label_of(field), "unit": "" if field.names else (field.display_unit or unit),
            "factor": display_factor(field, profile), "reference": float(field.reference), "wrap": bool(field.wrap),
            "names": list(field.names), "negative_when": field.negative_when, "from_status": True}


def with_signs(signals: list[dict]) -> list[dict]:
    """The trend signals, each with ``sign``: the index of the signal that negates it, or None.

    A ``negative_when`` signal that is not among them: no sign, and the label says the value is unsigned.
    """
    index = {signal["source"]: i for i, signal in enumerate(signals)}
    resolved = []
    for signal in signals:
        source = signal["negative_when"]
        sign = index.get(source) if source else None
        label = signal["label"]
        if source and sign is None:
            label += f" (unsigned: web.signals leaves out {source}, which negates it on the status line)"
        resolved.append({**signal, "label": label, "sign": sign})
    return resolved


def shown(columns: np.ndarray, signals: list[dict]) -> list[np.ndarray]:
    """Rows x signals of SI values (``columns``) as the displays of ``signals`` show them, one column each.

    A ``names`` signal keeps its codes; a signed one is negated where its sign column reads >= 0.5.
    """
    result = []
    for i, display in enumerate(signals):
        column, sign = columns[:, i], display["sign"]
        if display["names"] or (display["factor"] == 1.0 and display["reference"] == 0.0 and not display["wrap"]
                                and sign is None):
            result.append(column)
            continue
        negative = columns[:, sign] >= 0.5 if sign is not None else False
        result.append(displayed(column, display["reference"], display["wrap"], display["factor"], negative))
    return result
