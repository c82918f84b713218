"""How the dashboard shows a trend signal: the profile's ``status:`` entry for it, else its SI unit.

The live status line of ``rtctl run`` already says what an operator reads
(:class:`rtctl.profile.schema.StatusField`): a label (θ), a display unit
(deg, mm), a reference subtracted first (180 deg: "from upright"), a wrap
into ±180°, and names for a code (a region or mode).  A trend signal with the
same source is shown the same way, on the charts, as its latest value and in
the CSV export; one without is shown in SI, with its channel's unit.  A
``negative_when`` sign is the status line's only rule the trends leave out
(they show the value unsigned, and say so in the label).
"""

from __future__ import annotations

import math

import numpy as np

from rtctl.log.status import display_factor, label_of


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
                "from_status": False}
    label = label_of(field)
    if field.negative_when:
        label += f" (unsigned; the status line negates it by {field.negative_when})"
    return {"label": label, "unit": "" if field.names else (field.display_unit or unit),
            "factor": display_factor(field, profile), "reference": float(field.reference), "wrap": bool(field.wrap),
            "names": list(field.names), "from_status": True}


def shown(column: np.ndarray, display: dict) -> np.ndarray:
    """A column of SI values as the display shows them (codes of a ``names`` signal unchanged)."""
    if display["names"] or (display["factor"] == 1.0 and display["reference"] == 0.0 and not display["wrap"]):
        return column
    value = column - display["reference"]
    if display["wrap"]:
        value = value - 2.0 * math.pi * np.round(value / (2.0 * math.pi))     # into [-π, π], as math.remainder
    return value / display["factor"]
