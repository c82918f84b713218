"""The data logger: round trips of both formats, drop counting, SIGTERM and SIGKILL."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys

import numpy as np
import pytest

from rtctl.errors import ConfigError
from rtctl.image import ProcessImage
from rtctl.log.recorder import Recorder, log_info, read_log
from rtctl.profile.loader import load_profile
from rtctl.profile.schema import LogConfig
from tests.hmi.harness import PROFILE, ProportionalProgram, Run, wait_for
from tests.processes import housekeeping_pid

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


@pytest.fixture(scope="module")
def profile():
    return load_profile(str(PROFILE))


def _simulated_log(profile, path) -> Run:
    recorder = Recorder.for_profile(path, profile, experiment="round-trip")
    run = Run([recorder], simulated=True, duration=2.0, profile=profile)
    with run:
        run.thread.join(60)
    return run, recorder


@pytest.mark.parametrize("suffix", [".csv", ".rlog"])
def test_log_round_trips_every_cycle(profile, tmp_path, suffix):
    path = tmp_path / f"run{suffix}"
    run, recorder = _simulated_log(profile, path)
    data, info = read_log(path), log_info(path)
    n = run.executor.cycle
    # every cycle, then one row of the safe outputs written at the stop (t = 2 s, cycle n)
    assert n == 1000 and recorder.rows == n + 1 and recorder.dropped == 0
    assert info["complete"] is True and info["rows"] == n + 1 and info["dropped"] == 0
    assert info["state"] == "stopped" and info["reason"] == "duration reached" and info["cycles"] == n
    assert info["problems"] == []
    assert info["experiment"] == "round-trip" and info["profile"] == "hmi-test" and info["clock"] == "simulated"
    assert info["columns"][:6] == ["t", "cycle", "arm_angle", "pendulum_angle", "voltage", "gain"]
    assert dict(zip(info["columns"], info["units"]))["arm_angle"] == "rad"
    assert dict(zip(info["columns"], info["units"]))["latency"] == "ns"
    np.testing.assert_array_equal(data["cycle"], np.arange(n + 1))
    np.testing.assert_allclose(data["t"], np.arange(n + 1) * 0.002, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(data["status"], [0] * n + [3])   # ok ... ok, stopped
    np.testing.assert_array_equal(data["voltage.written"][:-1], np.clip(data["voltage"][:-1], -10.0, 10.0))
    assert data["voltage.written"][-1] == 0.0                       # the safe value
    # the program's own relation holds exactly in the log (shortest repr round-trips floats)
    np.testing.assert_array_equal(data["voltage"], 2.0 * data["error"])
    np.testing.assert_array_equal(data["error"], -data["arm_angle"])


def test_csv_and_rlog_hold_the_same_numbers(profile, tmp_path):
    _simulated_log(profile, tmp_path / "a.csv")
    _simulated_log(profile, tmp_path / "a.rlog")
    csv, rlog = read_log(tmp_path / "a.csv"), read_log(tmp_path / "a.rlog")
    for name in ("t", "cycle", "arm_angle", "pendulum_angle", "voltage", "gain", "error"):
        np.testing.assert_array_equal(csv[name], rlog[name])
    assert os.path.getsize(tmp_path / "a.rlog") < os.path.getsize(tmp_path / "a.csv")


def test_full_ring_drops_and_counts_instead_of_waiting(tmp_path):
    image = ProcessImage(["x"], ["u"])
    program = ProportionalProgram()
    recorder = Recorder(tmp_path / "drops.rlog", LogConfig(flush=60.0, buffer=0.1))
    recorder.open(image, program, period=1.0)      # ring: 64 rows minimum, 4 x flush / period = 240
    capacity = recorder._capacity
    for n in range(capacity + 30):                  # the drain thread sleeps for 60 s: nothing is drained
        image.inputs[0] = float(n)
        recorder.on_cycle(n, float(n), image, program)
    assert recorder.dropped == 30
    recorder.stop()
    data, info = read_log(tmp_path / "drops.rlog"), log_info(tmp_path / "drops.rlog")
    assert info["rows"] == capacity and info["dropped"] == 30
    np.testing.assert_array_equal(data["x"], np.arange(capacity))


def test_partial_files_read_up_to_the_last_whole_row(profile, tmp_path):
    for suffix in (".csv", ".rlog"):
        path = tmp_path / f"cut{suffix}"
        _simulated_log(profile, path)
        whole = read_log(path)
        raw = path.read_bytes()
        if suffix == ".csv":
            cut = raw[: raw.rindex(b"\n# end")]          # no end marker ...
            cut = cut[: cut.rindex(b"\n") + 12]          # ... and half a line
        else:
            cut = raw[:-8 * 3]                            # the last record cut in the middle
        path.write_bytes(cut)
        data = read_log(path)
        assert len(data["t"]) == len(whole["t"]) - 1
        np.testing.assert_array_equal(data["arm_angle"], whole["arm_angle"][:-1])


def test_signals_selection_and_bad_names(profile, tmp_path):
    image = ProcessImage(["x", "y"], ["u"])
    recorder = Recorder(tmp_path / "sel.csv", LogConfig(signals=("u", "x")))
    recorder.open(image, ProportionalProgram(), period=0.01)
    recorder.stop()
    assert log_info(tmp_path / "sel.csv")["columns"] == ["t", "cycle", "u", "x"]
    with pytest.raises(ConfigError, match="no signal 'z'"):
        Recorder(tmp_path / "bad.csv", LogConfig(signals=("z",))).open(image, ProportionalProgram(), 0.01)
    with pytest.raises(ConfigError, match=".csv or .rlog"):
        Recorder(tmp_path / "bad.txt")


def _start_run(log_path, duration="60 s"):
    env = dict(os.environ, PYTHONPATH=ROOT)
    return subprocess.Popen([sys.executable, "-m", "rtctl", "run", "--profile", str(PROFILE), "--no-hmi",
                             "--no-status", "--no-rt", "--duration", duration, "--log", str(log_path),
                             "--stats-json", str(log_path) + ".json"],
                            cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def _wait_for_rows(path, rows=100):
    def enough():
        try:
            return len(read_log(path)["t"]) >= rows
        except (ValueError, KeyError, OSError, json.JSONDecodeError):
            return False
    wait_for(enough, timeout=60, what=f"{rows} rows in {path}")


@pytest.mark.parametrize("suffix", [".csv", ".rlog"])
def test_sigterm_leaves_a_complete_log(tmp_path, suffix):
    path = tmp_path / f"term{suffix}"
    process = _start_run(path)
    try:
        _wait_for_rows(path)
        process.send_signal(signal.SIGTERM)
        out, err = process.communicate(timeout=60)
    finally:
        process.kill()
    assert process.returncode == 0, err.decode()
    stats = json.loads((tmp_path / f"term{suffix}.json").read_text())
    data, info = read_log(path), log_info(path)
    assert stats["stop"] == "SIGTERM" and info["complete"] is True
    assert info["rows"] == len(data["t"]) == stats["stats"]["cycles"] + 1   # + the safe outputs on the stop
    assert info["state"] == "stopped" and info["reason"] == "SIGTERM" and data["status"][-1] == 3
    assert f"log: {info['rows']} rows written" in out.decode()


def test_sigkill_leaves_a_log_valid_up_to_the_last_flush(tmp_path):
    """Both processes of the run killed (the recorder's, the housekeeping process, first): no end marker.

    (A SIGKILL of the scan process alone leaves a complete log: tests/scan/test_housekeeping_run.py.)
    """
    path = tmp_path / "kill.rlog"
    process = _start_run(path)
    try:
        _wait_for_rows(path, rows=200)
        os.kill(housekeeping_pid(process.pid), signal.SIGKILL)
        process.kill()
        process.wait(30)
    finally:
        process.kill()
    data, info = read_log(path), log_info(path)
    assert info["complete"] is False and len(data["t"]) >= 200
    np.testing.assert_array_equal(data["cycle"], np.arange(len(data["t"])))
