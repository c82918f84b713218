"""The end-of-run verdict's catches, falls and fault scans: its definitions, then each case from a log and a run.

Each case runs ``rtctl run --fast --log`` on cp1h-cart and checks the verdict
it printed (and wrote to ``--stats-json``) against the log's rows: the verdict
of those rows, the stop row left out (status 3, the last image again), is the
run's verdict, the fault's row (status 4) included; then the same run recorded
by :func:`rtctl.scan.session.simulate` gives the same verdict in ``rtctl sim``'s
way (:meth:`BalanceVerdict.of_run`).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from rtctl.log.recorder import read_log
from rtctl.log.verdict import DWELL, BalanceVerdict
from rtctl.profile.loader import load_profile, read_override
from rtctl.profile.schema import BalanceWatch
from rtctl.scan.lifecycle import CycleStatus
from rtctl.scan.session import simulate
from tests.conftest import REPO
from tests.machines.cp1h_cart.old_sum_rung import YAML as old_sum_rung_yaml

WATCH = BalanceWatch(angle="a", upright=0.0, region=math.radians(30), position="x")


def _samples(angles_deg, period=0.1):
    """A verdict of one sample per ``period`` s, |x| = 0.1 m throughout."""
    t = [round(i * period, 6) for i in range(len(angles_deg))]
    return BalanceVerdict.of_samples(WATCH, t, [math.radians(a) for a in angles_deg], [0.1] * len(t), period=period)


def test_a_pass_shorter_than_the_dwell_is_no_catch_and_a_run_that_starts_up_starts_caught():
    # hanging, a pass through the region for 0.3 s (< DWELL), out, then in for good from 1.0 s
    r = _samples([180, 90, 20, 10, 20, 40, 90, 40, 25, 10, 5, 2, 1, 1, 1, 1]).result()
    assert DWELL == 0.5 and r["outcome"] == "balanced" and r["falls"] == 0 and r["passes"] == 1
    assert r["first_catch_s"] == r["last_catch_s"] == 0.8 and r["balanced_s"] == pytest.approx(0.8)
    r = _samples([180, 90, 20, 10, 20, 40]).result()
    assert r["outcome"] == "never balanced" and r["first_catch_s"] is None and r["passes"] == 1
    assert "passed through |θ| < 30° once but never stayed 0.5 s" in _samples([180, 90, 20, 10, 20, 40]).text()
    # upright from the first sample: caught at once, so a fall 0.2 s later is a fall, not a pass
    r = _samples([2, 20, 40, 90]).result()
    assert r["outcome"] == "fell" and r["falls"] == 1 and r["fell_at_s"] == 0.2 and r["fell_after_s"] == 0.2


def test_falls_re_catches_and_balanced_since_the_last_catch():
    up, down = [5] * 8, [60] * 3
    v = _samples([180] + up + down + up + down + up)  # caught at 0.1, fell 0.9, caught 1.2, fell 2.0, caught 2.3
    r = v.result()
    assert r["outcome"] == "balanced" and r["falls"] == 2 and r["first_catch_s"] == 0.1
    assert r["last_catch_s"] == 2.3 and r["fell_at_s"] == 2.0 and r["first_fall_s"] == 0.9
    assert r["balanced_s"] == pytest.approx(0.8) and r["fell_after_s"] == pytest.approx(0.8)
    assert v.text().startswith("fell twice, the last at 2.00 s after balancing 0.80 s, caught again at 2.30 s, "
                               "balanced for 0.80 s from there (2 falls, first caught at 0.10 s, |θ| < 30°); "
                               "after the last catch:")
    # fell and not caught again: the peaks and the time balanced are those of the stay that fell
    r = _samples([180] + up + [25, 60, 60]).result()
    assert r["outcome"] == "fell" and r["falls"] == 1 and r["balanced_s"] == pytest.approx(0.9)
    assert r["max_angle_rad"] == pytest.approx(math.radians(25))


def _rtctl(*args):
    return subprocess.run([sys.executable, "-m", "rtctl", *args], cwd=REPO, capture_output=True, text=True,
                          timeout=180)


def _rod(factor: float) -> str:
    """An override scaling the rod's length by ``factor`` (centre of mass and inertia with it)."""
    return (f"plant:\n  params:\n    pendulum_length: {0.25 * factor!r}\n    pendulum_com_distance: "
            f"{0.125 * factor!r}\n    pendulum_inertia: {8.125e-4 * factor ** 2!r}\n")


def _pushed(rate: float, old_sum_rung: bool = False) -> str:
    """Balanced at rest, then ``rate`` rad/s; ``old_sum_rung``: plc-flow's sum rung before block_span (it fell)."""
    return (f"plant:\n  initial:\n    pendulum_angle: 0 deg\n    pendulum_rate: {rate}\n"
            + (old_sum_rung_yaml if old_sum_rung else ""))


#: case -> (override, duration s, controller, what the verdict must say)
CASES = {
    "caught and held": ("{}\n", 5.0, "plc-flow", {"outcome": "balanced", "falls": 0}),
    "never caught": ("{}\n", 1.5, "plc-flow", {"outcome": "never balanced", "falls": 0, "last_catch_s": None}),
    "fell and caught again": (_pushed(3.0, old_sum_rung=True), 4.0, "plc-flow", {"outcome": "balanced", "falls": 1,
                                                               "first_catch_s": 0.0}),
    "fell, not caught again": (_pushed(3.0, old_sum_rung=True), 1.3, "plc-flow", {"outcome": "fell", "falls": 1}),
    "fault in the region": (_rod(1.6), 5.0, "plc-flow", {"outcome": "fault", "falls": 0}),
    "fault that is the fall": (_pushed(7.0), 3.0, "lqr-reference", {"outcome": "fell", "falls": 1}),
}


@pytest.mark.parametrize("case", list(CASES))
def test_the_verdict_of_a_run_is_the_verdict_of_its_log_and_of_its_recorded_run(tmp_path, case):
    override, duration, controller, expected = CASES[case]
    (tmp_path / "o.yaml").write_text(override)
    log, stats = tmp_path / "run.csv", tmp_path / "stats.json"
    done = _rtctl("run", "--profile", "cp1h-cart", "--fast", "--no-status", "--duration", f"{duration:g}",
                  "--controller", controller, "--override", str(tmp_path / "o.yaml"), "--log", str(log),
                  "--stats-json", str(stats))
    assert "Traceback" not in done.stderr, done.stderr
    verdict = json.loads(stats.read_text())["verdict"]
    assert {k: verdict[k] for k in expected} == expected, verdict
    printed = next(line for line in done.stdout.splitlines() if line.startswith("verdict: "))

    rows = read_log(log)
    kept = rows["status"] != CycleStatus.STOPPED
    t, angle, x = rows["t"][kept], rows["pendulum_angle"][kept], rows["cart_position"][kept]
    profile = load_profile("cp1h-cart", read_override(str(tmp_path / "o.yaml")))
    of_log = BalanceVerdict.of_samples(profile.balance, t, angle, x, verdict["fault"], profile.scan.period)
    assert of_log.result() == verdict and f"verdict: {of_log.text()}" == printed
    assert verdict["end_s"] == t[-1]                          # the fault's scan, when a fault ended the run
    if verdict["fault"]:
        assert rows["status"][-1] == CycleStatus.FAULT and verdict["end_s"] == rows["t"][-1]
    if verdict["last_catch_s"] is not None:
        stay = t >= verdict["last_catch_s"]
        if verdict["outcome"] == "fell":
            stay &= t < verdict["fell_at_s"]
        assert verdict["max_position"] == float(np.abs(x[stay]).max())     # the fault's scan's |x| included

    recorded = simulate(profile, controller, duration=duration)
    assert BalanceVerdict.of_run(profile, recorded).result() == verdict


def test_the_fall_and_catch_again_is_told_with_its_times(tmp_path):
    (tmp_path / "o.yaml").write_text(_pushed(3.0, old_sum_rung=True))
    done = _rtctl("run", "--profile", "cp1h-cart", "--fast", "--no-status", "--duration", "4",
                  "--override", str(tmp_path / "o.yaml"))
    assert ("verdict: fell at 1.01 s after balancing 1.01 s, caught again at 1.53 s, balanced for 2.47 s from "
            "there (1 fall, first caught at 0.00 s, |θ| < 30°); after the last catch:") in done.stdout
