"""rtctl as a user runs it: subprocesses, exit codes, statistics, the safe state on SIGTERM, bad input."""

from __future__ import annotations

import json

import numpy as np
import signal
import subprocess
import time

import pytest

from tests.conftest import REPO, tolerant_copy


def run(cmd, *args, timeout=120):
    return subprocess.run([*cmd, *args], cwd=REPO, capture_output=True, text=True, timeout=timeout)


def one_line_error(result, code=2):
    assert result.returncode == code, result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    return lines[0]


def test_profiles_lists_the_three_machines(rtctl_cmd):
    result = run(rtctl_cmd, "profiles")
    assert result.returncode == 0, result.stderr
    names = [line.split()[0] for line in result.stdout.splitlines()]
    assert {"cp1h-cart", "quanser-rip", "gobilda-cart"} <= set(names)


def test_validate_accepts_each_profile_and_rejects_a_bad_one(rtctl_cmd, write_profile, minimal_text):
    for name in ("cp1h-cart", "quanser-rip", "gobilda-cart"):
        result = run(rtctl_cmd, "validate", name)
        assert result.returncode == 0, result.stderr
    bad = write_profile(minimal_text.replace("R: 1.02", "R: -1"))
    line = one_line_error(run(rtctl_cmd, "validate", str(bad)))
    assert "R" in line and "> 0" in line


def test_fast_run_on_the_simulated_clock(rtctl_cmd, tmp_path):
    stats = tmp_path / "stats.json"
    result = run(rtctl_cmd, "run", "--profile", "cp1h-cart", "--fast", "--duration", "5", "--stats-json", str(stats))
    assert result.returncode == 0, result.stderr
    data = json.loads(stats.read_text())
    assert data["state"] == "stopped" and data["stop"] == "duration reached"
    assert data["stats"]["cycles"] == 500  # 5 s at 10 ms
    assert data["stats"]["overruns"] == 0
    assert "wake-up" in result.stdout and "p99.9" in result.stdout


def test_real_time_1khz_run_prints_statistics(rtctl_cmd, tmp_path):
    stats = tmp_path / "stats.json"
    result = run(rtctl_cmd, "run", "--profile", tolerant_copy("quanser-rip", tmp_path), "--duration", "3", "--no-status",
                 "--no-hmi",  # the profile's port 5021 may be in use by another run on this machine
                 "--stats-json", str(stats))
    assert result.returncode == 0, result.stdout + result.stderr
    data = json.loads(stats.read_text())
    summary = data["stats"]
    # cycles run plus slots skipped after host stalls cover the 3 s at 1 kHz
    assert summary["cycles"] + summary["missed_slots"] == pytest.approx(3000, abs=2)
    for key in ("latency", "cycle", "cpu", "program", "period"):
        assert {"min", "median", "p99", "p99.9", "max"} <= set(summary[key])
    assert summary["overruns"] == summary["overruns_runtime"] + summary["overruns_host"]
    bins = data["latency_bins"]    # the wake-up histogram, to pool runs (bench_stress)
    assert sum(n for _, _, n in bins) == summary["latency"]["count"] == summary["cycles"]
    assert bins[0][0] <= summary["latency"]["min"] * 1e3 and bins[-1][0] <= summary["latency"]["max"] * 1e3


def test_sigterm_writes_the_safe_outputs_and_exits_zero(rtctl_cmd, tmp_path):
    stats = tmp_path / "stats.json"
    profile = tolerant_copy("cp1h-cart", tmp_path)
    # --no-hmi: the profile's HMI endpoint process takes ~1 s to start on a loaded host; this test is the stop path
    process = subprocess.Popen([*rtctl_cmd, "run", "--profile", profile, "--no-status", "--no-hmi",
                                "--stats-json", str(stats)],
                               cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert process.stdout.readline().startswith("rtctl run: cp1h-cart")
        time.sleep(1.5)
        process.send_signal(signal.SIGTERM)
        out, err = process.communicate(timeout=30)
    finally:
        process.kill()
    assert process.returncode == 0, err
    data = json.loads(stats.read_text())
    assert data["state"] == "stopped" and data["stop"] == "SIGTERM"
    assert data["stats"]["cycles"] > 50
    assert data["safe_outputs"] == {"pulse_frequency": 0.0, "direction": 0.0}
    assert data["raw_written"] == [0.0, 0.0]
    assert "outputs left at the safe state: pulse_frequency=0  direction=0" in out


def test_a_fall_is_a_named_fault_with_exit_code_4(rtctl_cmd, write_profile, minimal_text):
    path = write_profile(minimal_text.replace("initial: {pendulum_angle: 3 deg}", "initial: {pendulum_angle: 40 deg}"))
    result = run(rtctl_cmd, "run", "--profile", str(path), "--fast", "--duration", "1")
    assert result.returncode == 4
    assert "pendulum fell" in result.stderr and "voltage=0" in result.stdout


@pytest.mark.parametrize("args, needle", [
    (("run", "--profile", "no-such-machine"), "no profile 'no-such-machine'"),
    (("run", "--profile", "cp1h-cart", "--bogus"), "unrecognized arguments: --bogus"),
    (("run", "--profile", "cp1h-cart", "--duration", "-3"), "positive duration"),
    (("run", "--profile", "cp1h-cart", "--fast"), "--fast needs --duration"),
    (("run", "--profile", "cp1h-cart", "--controller", "nope"), "no controller 'nope'"),
    (("frobnicate",), "unknown command 'frobnicate'"),
])
def test_bad_input_is_one_line_and_exit_2(rtctl_cmd, args, needle):
    assert needle in one_line_error(run(rtctl_cmd, *args))


def test_malformed_yaml_is_one_line_and_exit_2(rtctl_cmd, write_profile, minimal_text):
    path = write_profile(minimal_text.replace("controllers:", "controllers: [oops"))
    assert "malformed YAML" in one_line_error(run(rtctl_cmd, "run", "--profile", str(path), "--duration", "1"))


def test_a_period_the_machine_cannot_meet_is_refused_before_starting(rtctl_cmd, write_profile, minimal_text):
    # 100 µs scan with 1 µs RK4 sub-steps: the simulated plant alone needs far longer than the period
    text = minimal_text.replace("period: 1 ms", "period: 100 us").replace("  model: rotary-pendulum",
                                                                         "  model: rotary-pendulum\n  max_step: 1 us")
    line = one_line_error(run(rtctl_cmd, "run", "--profile", str(write_profile(text)), "--duration", "1"))
    assert "scan.period 0.1 ms" in line and "I/O" in line


def test_real_time_options_from_the_command_line_are_validated(rtctl_cmd, tmp_path):
    stats = tmp_path / "stats.json"
    result = run(rtctl_cmd, "run", "--profile", tolerant_copy("cp1h-cart", tmp_path), "--duration", "0.5", "--no-status",
                 "--no-hmi", "--priority", "10",
                 "--no-mlock", "--gc", "disable", "--cpu", "0", "--stats-json", str(stats))
    assert result.returncode == 0, result.stderr
    applied = json.loads(stats.read_text())["realtime"]
    assert "mlockall" not in applied and "gc frozen and disabled" in applied
    assert "SCHED_FIFO 10" in applied or any("SCHED_FIFO" in w for w in json.loads(stats.read_text())["warnings"])
    line = one_line_error(run(rtctl_cmd, "run", "--profile", "cp1h-cart", "--priority", "120", "--duration", "1"))
    assert "scan.realtime.priority" in line and "<= 99" in line


def test_an_override_file_changes_the_profile_and_is_validated(rtctl_cmd, tmp_path):
    override = tmp_path / "override.yaml"
    override.write_text("plant:\n  initial:\n    pendulum_angle: 3 deg\n"
                        "controllers:\n  lqr-reference:\n    params:\n      R: 2.0e-7\n")
    stats = tmp_path / "stats.json"
    # the profile's hmi map is the default flow's words: another controller runs with --no-hmi
    result = run(rtctl_cmd, "run", "--profile", "cp1h-cart", "--controller", "lqr-reference", "--override", str(override),
                 "--fast", "--duration", "1", "--stats-json", str(stats), "--no-hmi")
    assert result.returncode == 0, result.stderr
    override.write_text("scan:\n  period: 3 s\n")
    line = one_line_error(run(rtctl_cmd, "run", "--profile", "cp1h-cart", "--override", str(override), "--fast",
                              "--duration", "1"))
    assert "scan.period" in line and "<= 1" in line


def test_the_default_flow_swings_up_and_ends_on_its_duration_inside_the_travel(rtctl_cmd, tmp_path):
    """The issue's "done when": rtctl run --profile cp1h-cart --fast --duration 60 from hanging."""
    stats = tmp_path / "stats.json"
    log = tmp_path / "run.rlog"
    result = run(rtctl_cmd, "run", "--profile", "cp1h-cart", "--fast", "--duration", "60",
                 "--stats-json", str(stats), "--log", str(log))
    assert result.returncode == 0, result.stderr
    summary = json.loads(stats.read_text())
    assert summary["stop"] == "duration reached" and summary["fault"] in (None, "")
    program = summary["program"]
    assert "program: region transitions" in result.stdout
    total = program["time in the pendulum region (s)"] + program["time in the inverted region (s)"]
    assert total == pytest.approx(60.0, abs=0.011)  # every scan is in one region
    assert program["entries into the inverted region"] == 1 and program["last transition at (s)"] < 10.0
    from rtctl.log.recorder import read_log

    rows = read_log(str(log))
    assert np.max(np.abs(rows["cart_position"])) < 0.2  # 80 % of the +-250 mm travel

