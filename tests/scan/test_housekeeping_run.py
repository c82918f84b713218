"""``rtctl run`` with everything on: the scan process runs one Python thread; either process may be killed.

Each test starts ``rtctl run`` (real time, ``--no-rt``) on the HMI test
profile with a log, the HMI server, the dashboard and the status line, and
looks at it from outside: ``py-spy dump`` for the scan process's threads, a
SIGKILL of the scan process (the housekeeping process ends the log), a
SIGKILL of the housekeeping process (the scan notices it and ends per
``scan.housekeeping_lost``).
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from rtctl.commands.report import run_lines
from rtctl.errors import HOUSEKEEPING_LOST_EXIT
from rtctl.log.recorder import log_info, read_log
from rtctl_hil.modbus_server import free_port
from tests.hmi.harness import PROFILE, wait_for
from tests.processes import housekeeping_pid

#: the part of the test map the profile's own controller can serve (the full map needs the test program)
REGISTERS = """  registers:
    - {address: 0, name: state, source: "status:state", type: uint16}
    - {address: 2, name: cycle, source: "status:cycle", type: uint32}
"""
PY_SPY = Path(sys.executable).with_name("py-spy")


def _profile(tmp_path: Path, policy: str) -> Path:
    text = PROFILE.read_text()
    text = text[:text.index("  registers:")] + REGISTERS
    profile = tmp_path / "everything.yaml"
    text = text.replace("  port: 0", f"  port: {free_port('127.0.0.1')}")
    profile.write_text(text.replace("scan:\n", f"scan:\n  housekeeping_lost: {policy}\n", 1))
    return profile


def _start(tmp_path: Path, duration: float, policy: str = "safe-stop") -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "rtctl", "run", "--profile", str(_profile(tmp_path, policy)), "--duration",
         str(duration), "--no-rt", "--log", str(tmp_path / "run.csv"), "--web", "127.0.0.1:0", "--web-linger", "0",
         "--stats-json", str(tmp_path / "stats.json")],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _rows_logged(path: Path) -> int:
    try:
        return path.read_text().count("\n")
    except OSError:
        return 0


def _running(run: subprocess.Popen, tmp_path: Path) -> int:
    """Wait until the run logs rows; its housekeeping process's pid."""
    wait_for(lambda: _rows_logged(tmp_path / "run.csv") > 100 or run.poll() is not None, what="logged rows")
    assert run.poll() is None, run.communicate()
    pid = housekeeping_pid(run.pid)
    assert pid is not None, "no housekeeping process beside the scan"
    return pid


@pytest.mark.skipif(not PY_SPY.exists(), reason="py-spy is not installed in the venv (the test extra has it)")
def test_the_scan_process_runs_one_python_thread_with_log_status_hmi_and_dashboard_on(tmp_path):
    run = _start(tmp_path, 30.0)
    try:
        _running(run, tmp_path)
        dump = subprocess.run([str(PY_SPY), "dump", "--pid", str(run.pid)], capture_output=True, text=True,
                              timeout=60)
        assert dump.returncode == 0, dump.stderr
        threads = re.findall(r"^Thread \d+ \([\w+]+\): \"([^\"]*)\"", dump.stdout, re.M)
        assert threads == ["MainThread"], dump.stdout
    finally:
        run.send_signal(signal.SIGINT)
        out, err = run.communicate(timeout=120)
    assert run.returncode == 0, err
    assert "stopped: SIGINT (Ctrl-C)" in out and re.search(r"log: \d+ rows written", out), out


def test_a_sigkill_of_the_scan_process_leaves_a_readable_log_ended_by_the_housekeeping_side(tmp_path):
    run = _start(tmp_path, 60.0)
    try:
        housekeeping = _running(run, tmp_path)
        time.sleep(1.0)
        run.kill()
        run.wait(30)
        wait_for(lambda: not Path(f"/proc/{housekeeping}").exists()
                 or (Path(f"/proc/{housekeeping}/stat").read_text().split()[2] == "Z"), what="housekeeping to end")
    finally:
        if run.poll() is None:
            run.kill()
        run.communicate()
    data, info = read_log(tmp_path / "run.csv"), log_info(tmp_path / "run.csv")
    cycles = data["cycle"]
    assert info["complete"] and info["state"] == "lost", info
    assert info["reason"] == "runtime process ended without a stop (killed)", info
    assert info["dropped"] == 0 and info["rows"] == len(cycles) > 100, info
    # every cycle from the first to the last row, none missing, and no safe-output row the scan never wrote
    assert list(cycles) == list(range(len(cycles))), cycles
    assert set(data["status"]) == {0.0}, set(data["status"])
    lines = run_lines(data, info)
    assert lines[0] == (f"ended: lost: runtime process ended without a stop (killed) after {len(cycles)} cycles, "
                        f"{info['duration']:.3f} s"), lines
    assert any(line.startswith("written last (last row): voltage=") for line in lines), lines


@pytest.mark.parametrize("policy", ["safe-stop", "continue"])
def test_a_sigkill_of_the_housekeeping_process_ends_the_run_with_a_named_warning_and_exit_code(tmp_path, policy):
    run = _start(tmp_path, 8.0, policy)
    try:
        os.kill(_running(run, tmp_path), signal.SIGKILL)
        out, err = run.communicate(timeout=120)
    finally:
        if run.poll() is None:
            run.kill()
    assert run.returncode == HOUSEKEEPING_LOST_EXIT, (out, err)
    warnings = [line for line in err.splitlines() if line.startswith("rtctl run: warning: housekeeping lost: ")]
    assert len(warnings) == 1, err
    assert f"(scan.housekeeping_lost: {policy})" in warnings[0]
    stats = json.loads((tmp_path / "stats.json").read_text())
    assert stats["state"] == "stopped" and stats["safe_outputs"] == {"voltage": 0.0}, stats
    if policy == "safe-stop":
        assert re.fullmatch(r"housekeeping lost: the housekeeping process was killed by signal 9 at cycle \d+",
                            stats["stop"]), stats["stop"]
    else:
        assert stats["stop"] == "duration reached", stats["stop"]
    assert stats["housekeeping_lost"] and "log: " not in out
