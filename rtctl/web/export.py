"""The trend history as CSV: ``GET /api/trend.csv`` (all of it) or ``?from=T0&to=T1`` (a window, s).

The first lines say what the file is (``#`` comments: the run id, profile,
controller, the window, the trend rate); the header row names every column
with its unit as the page shows it (``θ [deg] (input:pendulum_angle)``; a code
signal lists its names), then one row per trend point: scan time in s, the
values as displayed (empty where a value was not finite).
"""

from __future__ import annotations

import csv
import io
import math

#: header cells a spreadsheet would run as a formula are written as text
_FORMULA = ("=", "+", "@", "\t", "\r")


def _cell(text: str) -> str:
    return "'" + text if text.startswith(_FORMULA) else text


def column_title(signal: dict) -> str:
    """``label [unit] (source)``; a code signal: ``label (source; 0 name, 1 name ...)``."""
    if signal["names"]:
        codes = ", ".join(f"{i} {name}" for i, name in enumerate(signal["names"]))
        return f"{signal['label']} ({signal['source']}; {codes})"
    return f"{signal['label']} [{signal['unit']}] ({signal['source']})"


def trend_csv(rows, signals: list[dict], run: str, setup: dict, window: tuple[float, float] | None,
              points_per_second: float) -> str:
    """The CSV text of the history ``rows`` ((t, signals ...), oldest first), ``window`` (t0, t1) or all."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    span = "all of the history kept" if window is None else f"t = {window[0]:.6f} .. {window[1]:.6f} s"
    for line in (f"rtctl dashboard trend export, run {run}",
                 f"profile {setup['profile']}, controller {setup['controller']}, period {setup['period']:g} s",
                 f"{span}, {points_per_second:g} points per second, values as the page shows them"):
        out.write(f"# {line}\n")
    writer.writerow(["t [s]", *(_cell(column_title(s)) for s in signals)])
    for row in rows:
        t = row[0]
        if window is not None and not window[0] <= t <= window[1]:
            continue
        writer.writerow([repr(t), *(repr(v) if math.isfinite(v) else "" for v in row[1:])])
    return out.getvalue()
