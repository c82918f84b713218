"""A slow drive and late replies on the Modbus links: nothing counted wrong, nothing left enabled.

Real processes on loopback: ``rtctl hil serve`` with a timing fault (``--latency``:
every reply 20 ms late, a drive slower than the 5-8 ms I/O budget of cp1h-cart's
10 ms scan; ``--late-every 10 --late-by``: every 10th reply comes after the
master's timeout) and ``rtctl run --io URL``.  The late-reply run has a CPU hog
beside it, as a loaded machine would.  Counts are compared with what the
emulator says it did; no time is asserted.  The profile's watchdogs are relaxed
(tests/conftest.py: tolerant_copy): a host stall under the hog must not trip the
drive's 90 ms communication timeout, which is not what these tests are about.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from rtctl_hil.closed_loop import run_closed_loop
from rtctl_hil.faults import FaultPlan
from tests.conftest import tolerant_copy

LINKS = ("modbus-tcp", "modbus-rtu")


def _last_line(text: str) -> str:
    return text.strip().splitlines()[-1]


def _hog() -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", "while True: pass"])


@pytest.mark.parametrize("link", LINKS)
def test_a_slow_drive_faults_on_the_link_and_is_disabled_with_confirmation(link, tmp_path):
    loop = run_closed_loop(tolerant_copy("cp1h-cart", tmp_path), link, 1.0, FaultPlan(latency=0.02))
    stats = loop.stats
    assert loop.returncode == 4, loop.run_stdout[-2000:] + loop.run_stderr[-2000:]
    assert stats["fault"].startswith("I/O fault: ") and "watchdog" not in stats["fault"], stats["fault"]
    assert "crc_error" not in stats["io_status"], stats["io_status"]
    assert stats["io_status"]["late"] > 0, stats["io_status"]
    assert "longer than the I/O budget" in loop.run_stderr, "set-up said the drive is slower than the budget"
    # the disable reached the drive, the drive said so, and the emulated drive is disabled
    assert stats["disable"]["confirmed"] and stats["disable"]["enabled"] is False, stats["disable"]
    assert loop.emulator["enabled"] is False, loop.emulator
    last = _last_line(loop.run_stdout)
    assert last.startswith("disable: ") and "confirmed by the drive" in last, last


def test_fc3_and_fc16_share_one_budget_so_a_slow_drive_is_an_io_fault_not_a_watchdog_one(tmp_path):
    """TCP only: at 115200 baud FC3 + FC16 do not fit cp1h-cart's 10 ms scan (the run is refused)."""
    link = "modbus-tcp"
    hog = _hog()
    try:
        loop = run_closed_loop(tolerant_copy("cp1h-cart", tmp_path), link, 1.0, FaultPlan(latency=0.02),
                               url_options="combined=0")
    finally:
        hog.kill()
        hog.wait()
    fault = loop.stats.get("fault") or ""
    assert loop.returncode == 4, loop.run_stdout[-2000:] + loop.run_stderr[-2000:]
    assert fault.startswith("I/O fault: timeout for 50 consecutive cycles"), fault
    assert "crc_error" not in loop.stats["io_status"], loop.stats["io_status"]
    assert loop.stats["disable"]["confirmed"] and loop.emulator["enabled"] is False


def _balanced_copy(tmp_path) -> str:
    """cp1h-cart's tolerant copy starting 3° from upright: the flow balances from the first scan.

    A late reply every 10th scan while the swing-up catches the rod can carry the cart to the travel limit
    (a held output for each late scan): the default flow does in 2 of 6 simulated 4 s swing-ups with 10 %
    of the reads lost (`LinkImpairment(drop=0.1)`), as the flow before issue 25's faster swing-up did in
    3 of 6.  These tests are about the link's counts, so the rod starts where the flow balances it.
    """
    path = tmp_path / "cp1h-cart.yaml"
    text = Path(tolerant_copy("cp1h-cart", tmp_path)).read_text()
    start = "    pendulum_angle: 180 deg"
    assert text.count(start) == 1
    path.write_text(text.replace(start, "    pendulum_angle: 3 deg"))
    return str(path)


@pytest.mark.parametrize("link", LINKS)
def test_late_replies_are_counted_late_never_crc_errors_and_cost_no_fault(link, tmp_path):
    hog = _hog()
    try:
        loop = run_closed_loop(_balanced_copy(tmp_path), link, 2.0, FaultPlan(late_every=10, late_by=0.01))
    finally:
        hog.kill()
        hog.wait()
    stats, io = loop.stats, loop.stats["io_status"]
    assert loop.returncode == 0, loop.run_stdout[-2000:] + loop.run_stderr[-2000:]
    assert "crc_error" not in io, io
    made_late = loop.emulator["faults"]["late"]
    assert made_late >= 10, loop.emulator
    # every reply the drive sent after its timeout was discarded and counted (host stalls may add more)
    assert io["late"] >= made_late - 1, (io, made_late)     # the last one may still be on its way at close
    assert io.get("timeout", 0) >= made_late - 1, io
    assert stats["disable"]["confirmed"] and loop.emulator["enabled"] is False
    assert "confirmed by the drive" in _last_line(loop.run_stdout)


@pytest.mark.parametrize("link", LINKS)
def test_a_drive_too_slow_for_set_up_is_one_line_naming_the_late_replies(link, tmp_path):
    loop = run_closed_loop(tolerant_copy("cp1h-cart", tmp_path), link, 1.0, FaultPlan(latency=0.6))
    assert loop.returncode == 3, loop.run_stdout[-2000:] + loop.run_stderr[-2000:]
    error = [line for line in loop.run_stderr.splitlines() if "error:" in line]
    assert len(error) == 1 and "Traceback" not in loop.run_stderr, loop.run_stderr
    assert "no valid answer to " in error[0] and "crc_error" not in error[0], error[0]
    assert "late repl" in error[0] and "ms after its timeout" in error[0], error[0]


@pytest.mark.parametrize("link", LINKS)
def test_a_drive_that_stops_answering_before_the_stop_is_a_named_warning_and_exit_4(link, tmp_path):
    # silent from 0.7 s of a 1 s run: fewer bad cycles than the 50 of a fault, so the run stops normally
    loop = run_closed_loop(tolerant_copy("cp1h-cart", tmp_path), link, 1.0, FaultPlan(silent_at=0.7))
    assert loop.returncode == 4, loop.run_stdout[-2000:] + loop.run_stderr[-2000:]
    assert loop.stats["state"] == "stopped" and loop.stats["disable"]["confirmed"] is False, loop.stats
    warnings = [w for w in loop.stats["warnings"] if w.startswith("disable not confirmed: ")]
    assert len(warnings) == 1 and "NOT confirmed by the drive within 1 s" in warnings[0], loop.stats["warnings"]
    last = _last_line(loop.run_stdout)
    assert last.startswith("disable: ") and "NOT confirmed" in last, last
    assert "still enabled after the run" in loop.run_stderr, loop.run_stderr
