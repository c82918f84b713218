"""The trend CSV: what the file is in its first lines, units in the header, the window, empty non-finite cells."""

from __future__ import annotations

import csv
import io
import math

from rtctl.web.export import trend_csv

SIGNALS = [{"source": "input:pendulum_angle", "label": "θ", "unit": "deg", "names": []},
           {"source": "trace:mode", "label": "mode", "unit": "", "names": ["swing-up", "balance"]},
           {"source": "output:u", "label": "=HYPERLINK(1)", "unit": "V", "names": []}]
SETUP = {"profile": "quanser-rip", "controller": "lqr", "period": 0.001}


def _parse(text: str):
    comments = [line for line in text.splitlines() if line.startswith("#")]
    rows = list(csv.reader(io.StringIO("\n".join(line for line in text.splitlines() if not line.startswith("#")))))
    return comments, rows[0], rows[1:]


def test_the_csv_names_its_run_units_and_window():
    history = [[0.004 * k, 1.5 * k, float(k % 2), math.nan if k == 3 else -k] for k in range(10)]
    comments, header, rows = _parse(trend_csv(history, SIGNALS, "20261219T014233-abc123", SETUP, None, 250.0))
    assert "run 20261219T014233-abc123" in comments[0] and "quanser-rip" in comments[1]
    assert header == ["t [s]", "θ [deg] (input:pendulum_angle)", "mode (trace:mode; 0 swing-up, 1 balance)",
                      "'=HYPERLINK(1) [V] (output:u)"]                       # never run as a formula
    assert len(rows) == 10 and float(rows[9][1]) == 13.5 and rows[3][3] == ""
    _, _, window = _parse(trend_csv(history, SIGNALS, "r", SETUP, (0.01, 0.02), 250.0))
    assert [float(r[0]) for r in window] == [0.012, 0.016, 0.02]
