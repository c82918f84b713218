"""The HIL comparison of a set-point loop: its ``settle:`` figures over the link beside the simulated run's.

A profile without ``balance:`` (a tank level, a motor speed) is judged on the
signal its ``settle:`` section watches (:mod:`rtctl.log.settle`): the runtime
against the emulator reports the verdict's figures in its ``--stats-json``;
the same controller on the simulated clock gives them again.  It passes when
the runtime ran to the end without a fault, the emulator recorded at least 95 %
of the duration, both runs settle, and

* the settling times differ by at most ``tolerance`` s (default: a quarter of
  the simulated one, and never less than :data:`SETTLING_FLOOR_SCANS` scans);
* the overshoots differ by at most a quarter of the simulated one, and never
  less than :data:`OVERSHOOT_FLOOR` of the step;
* the steady-state errors differ by at most the band's width.
"""

from __future__ import annotations

import math
from typing import Any

#: fraction of the simulated settling time / overshoot the HIL run may differ by
FRACTION = 0.25
#: ... but never tighter than this many scan periods of settling time
SETTLING_FLOOR_SCANS = 10
#: ... or this fraction of the step of overshoot
OVERSHOOT_FLOOR = 0.02

_FIGURES = (("settling_time_s", "settling time, s"), ("overshoot", "overshoot, fraction of the step"),
            ("steady_state_error", "steady-state error, SI"))


def compare_settle(profile, sim, loop, duration: float, tolerance: float | None) -> dict[str, Any]:
    """The report of a set-point loop's HIL run ``loop`` beside the simulated run ``sim``."""
    from rtctl.log.settle import SettleVerdict

    sim_figures = SettleVerdict.of_run(profile, sim).result()
    hil_figures = dict(loop.stats.get("verdict") or {})
    recorded = float(loop.record["t"][-1]) if loop.record and len(loop.record.get("t", ())) else 0.0
    sim_time = sim_figures["settling_time_s"]
    allowed = {
        "settling_time_s": tolerance if tolerance is not None else
        max(FRACTION * (sim_time or 0.0), SETTLING_FLOOR_SCANS * profile.scan.period),
        "overshoot": max(FRACTION * (sim_figures["overshoot"] or 0.0), OVERSHOOT_FLOOR),
        "steady_state_error": sim_figures["band"] if sim_figures["band"] is not None else math.inf,
    }
    differences = {key: abs(_number(hil_figures.get(key)) - _number(sim_figures.get(key))) for key, _ in _FIGURES}
    return {"kind": "settle", "signal": profile.settle.signal, "sim": sim_figures, "hil": hil_figures,
            "differences": differences, "allowed": allowed, "recorded_s": recorded}


def _number(value: Any) -> float:
    return float(value) if isinstance(value, (int, float)) else math.nan


def settle_misses(report: dict[str, Any]) -> list[str]:
    """What keeps a set-point loop's HIL run from passing, one line each (see the module docstring)."""
    found = []
    if report["fault"] or report["returncode"] != 0:
        found.append(f"runtime {'fault: ' + report['fault'] if report['fault'] else 'failed'} "
                     f"(exit {report['returncode']})")
    if report["recorded_s"] < 0.95 * report["duration"]:
        found.append(f"the emulator recorded {report['recorded_s']:.2f} s of {report['duration']:g} s")
    if report["sim_fault"]:
        found.append(f"the simulated run faulted: {report['sim_fault']}")
    if not report["sim"].get("settled"):
        found.append(f"the simulated run does not settle on {report['signal']}")
    if not report["hil"].get("settled"):
        found.append(f"the HIL run does not settle on {report['signal']}")
    for key, label in _FIGURES:
        difference, allowed = report["differences"][key], report["allowed"][key]
        if report["sim"].get(key) is not None and not difference <= allowed:
            found.append(f"{label.split(',')[0]} differs from the simulated run by {difference:.4g}, "
                         f"more than {allowed:.4g}")
    return found


def format_settle(report: dict[str, Any]) -> list[str]:
    """The figure rows of the report: HIL beside simulated, the difference and what is allowed."""
    rows = [f"{'':34}{'HIL':>12}{'simulated':>12}{'difference':>12}{'allowed':>12}"]
    for key, label in _FIGURES:
        rows.append(f"{label:<34}{_number(report['hil'].get(key)):>12.5g}{_number(report['sim'].get(key)):>12.5g}"
                    f"{report['differences'][key]:>12.5g}{report['allowed'][key]:>12.5g}")
    return rows
