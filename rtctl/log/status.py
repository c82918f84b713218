"""The live status of ``rtctl run``: a thread that redraws one line a few times a second.

It reads only what the executor publishes for other threads (cycle count,
scan time, state, the statistics counters and the ring of recent wake-up
latencies), and either the profile's ``status:`` figures (:class:`StatusFigures`:
channels and trace signals in display units, e.g. the pendulum angle in
degrees, the cart position in mm, the signed pulse frequency) or, for a
profile without them, the program's ``status()``, which the program contract
says is safe to call off the scan thread.  It never takes a lock the scan uses
and never writes anything the scan reads; all formatting happens here, off
the scan thread.  In ``rtctl run`` it runs in the housekeeping process
(:mod:`rtctl.housekeeping`): the executor it reads is the mirror there, and
``program.status()`` is what the scan published, at most once a second.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Sequence
from typing import TextIO

import numpy as np

from rtctl.units import unit_factor


class StatusFigures:
    """The profile's ``status:`` figures of a bound program, read and formatted off the scan thread.

    Parameters
    ----------
    fields
        The profile's :class:`~rtctl.profile.schema.StatusField` entries.
    profile
        For the channels' SI dimensions.
    image, program
        The running executor's process image and program.  A ``trace:`` field
        whose signal the program does not trace is left out (another
        controller of the same profile); input and output names were checked
        when the profile was loaded.
    """

    def __init__(self, fields: Sequence, profile, image, program) -> None:
        self._figures = []
        for field in fields:
            value = _reader(field.source, image, program)
            sign = _reader(field.negative_when, image, program) if field.negative_when else None
            if value is None or (field.negative_when and sign is None):
                continue
            self._figures.append((label_of(field), value, sign, display_factor(field, profile), field))

    def __len__(self) -> int:
        return len(self._figures)

    def values(self) -> dict[str, float | str]:
        """Label -> displayed value (a number in the field's unit, or its name)."""
        return {label: shown(field, factor, values[index], sign is not None and sign[0][sign[1]] >= 0.5)
                for label, (values, index), sign, factor, field in self._figures}

    def text(self) -> str:
        """``region=inverted  θ=+1.2 deg  x=-3 mm  f=+2150 Hz``."""
        parts = []
        for (label, _, _, _, field), value in zip(self._figures, self.values().values()):
            if isinstance(value, str):
                parts.append(f"{label}={value}")
            else:
                parts.append(f"{label}={value:{field.format}}" + (f" {field.display_unit}" if field.display_unit else ""))
        return "  ".join(parts)


def label_of(field) -> str:
    """The field's label: its ``label``, else the signal name after the colon."""
    return field.label or field.source.partition(":")[2]


def display_factor(field, profile) -> float:
    """SI value of one displayed unit of ``field`` (its source channel's dimension; any for a trace)."""
    kind, _, name = field.source.partition(":")
    channels = {c.name: c.unit for c in (*profile.io.inputs, *profile.io.outputs)}
    return unit_factor(field.display_unit, channels.get(name, "any") if kind != "trace" else "any")


def shown(field, factor: float, value: float, negative: bool) -> float | str:
    """One value as the status shows it: its name, or (value - reference), wrapped, signed, in the display unit."""
    if field.names:
        code = int(round(value)) if math.isfinite(value) else -1
        return field.names[code] if 0 <= code < len(field.names) else "-"
    return float(displayed(value, field.reference, field.wrap, factor, negative))


def displayed(value, reference: float, wrap: bool, factor: float, negative=False):
    """A number as the status shows it: (value - reference), wrapped into ±π, negated where ``negative``, / factor.

    ``value`` in SI (rad for a wrapped angle), ``factor`` the SI value of one
    display unit (:func:`display_factor`).  Floats, or numpy arrays of values
    and of ``negative`` (the dashboard's trend columns, :mod:`rtctl.web.display`).
    The wrap rounds halves to even, as ``math.remainder``: +π stays +π.
    """
    value = np.subtract(value, reference)
    if wrap:
        value = value - 2.0 * math.pi * np.round(value / (2.0 * math.pi))
    return np.where(negative, -value, value) / factor


def shown_series(field, profile, data) -> tuple[str, str, object] | None:
    """(label, unit, values) of ``field`` over a log's columns ``data`` (None when not logged).

    A ``names`` field is drawn as its code, the label listing the names.
    """
    name = field.source.partition(":")[2]
    sign_name = field.negative_when.partition(":")[2] if field.negative_when else None
    if name not in data or (sign_name is not None and sign_name not in data):
        return None
    factor = display_factor(field, profile)
    signs = data[sign_name] if sign_name else np.zeros(len(data[name]))
    if field.names:
        label = f"{label_of(field)} (" + ", ".join(f"{i} {n}" for i, n in enumerate(field.names)) + ")"
        return label, "1", np.asarray(data[name], dtype=float)
    values = np.array([shown(field, factor, float(v), s >= 0.5) for v, s in zip(data[name], signs)])
    return label_of(field), field.display_unit or "1", values


def _reader(source: str, image, program) -> tuple[list, int] | None:
    """(list, index) of ``input:``/``output:``/``trace:`` NAME in the running image or program, or None."""
    kind, _, name = source.partition(":")
    names, values = {"input": (image.input_names, image.inputs), "output": (image.output_names, image.outputs),
                     "trace": (program.trace_names, program.trace)}.get(kind, ((), None))
    return (values, names.index(name)) if name in names else None


class LiveStatus:
    """Redraws the status of a running executor.

    Parameters
    ----------
    executor
        The running :class:`~rtctl.scan.executor.Executor`.
    program
        Its program (``status()`` supplies the key signals: region, mode, PV, MV ...).
    stream
        Where to write; on a TTY one line is redrawn with ``\\r`` every
        ``interval`` s, otherwise one line is written per second.
    interval
        Redraw period on a TTY, s.
    figures
        The profile's :class:`StatusFigures`; when None or empty the line shows ``program.status()``.
    """

    def __init__(self, executor, program, stream: TextIO, interval: float = 0.25,
                 figures: StatusFigures | None = None) -> None:
        self.executor = executor
        self.program = program
        self.figures = figures if figures else None
        self.stream = stream
        self.tty = bool(getattr(stream, "isatty", lambda: False)())
        self.interval = interval if self.tty else 1.0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="rtctl-status", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop redrawing and end the line (idempotent)."""
        if self._thread is None:
            return
        self._stop.set()
        self._thread.join(2.0)
        self._thread = None
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()

    def __enter__(self) -> LiveStatus:
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def _run(self) -> None:
        while not self._stop.wait(self.interval):
            self.stream.write(("\r" + self.line() + "\x1b[K") if self.tty else (self.line() + "\n"))
            self.stream.flush()

    def line(self) -> str:
        """One status line: time, cycle, state, the program's key signals, latency and overruns."""
        ex = self.executor
        stats = ex.stats
        if self.figures is not None:
            signals = self.figures.text()
        else:
            try:
                status = self.program.status()
            except Exception as exc:  # a status() bug must not kill the status thread
                status = {"status": f"<{type(exc).__name__}>"}
            signals = "  ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in status.items())
        recent = getattr(stats, "recent_latency_percentile", None)
        p99 = recent(99.0) if recent is not None else float("nan")
        latency = f"wake p99 {p99 / 1e3:.0f}µs" if not math.isnan(p99) else "wake p99 -"
        maximum = stats.latency.maximum / 1e3 if stats.latency.count else 0.0
        return (f"t={ex.t:8.2f}s cycle={ex.cycle} {ex.state.value}  {signals}  {latency} max {maximum:.0f}µs  "
                f"overruns {stats.overruns} (host {stats.overruns_host})")
