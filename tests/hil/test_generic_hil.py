"""HIL on machines that are not pendulums: a block-diagram tank and the user's own DC-motor PlantModel.

Each test copies the example folders (tests/data/tank-level, tests/data/motor-speed) into a temp
directory outside the checkout, so the profile-relative ``./file.py:attr`` references are what finds the
user's plant and program.  Processes run on loopback and are stopped in ``finally``.
"""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
from pathlib import Path

import pytest

DATA = Path(__file__).resolve().parents[1] / "data"


@pytest.fixture
def machines(tmp_path) -> Path:
    for name in ("tank-level", "motor-speed"):
        shutil.copytree(DATA / name, tmp_path / name)
    return tmp_path


@pytest.mark.parametrize("name", ["tank-level", "motor-speed"])
def test_hil_test_over_modbus_tcp_settles_like_the_simulated_run(machines, rtctl_cmd, name, tmp_path):
    profile = machines / name / f"{name}.yaml"
    report_path = tmp_path / "report.json"
    run = subprocess.run([*rtctl_cmd, "hil", "test", "--profile", str(profile), "--link", "modbus-tcp",
                          "--duration", "4", "--no-rt", "--json", str(report_path)],
                         capture_output=True, text=True, timeout=180)
    assert run.returncode == 0, run.stdout + run.stderr
    assert "PASS: input:" in run.stdout
    report = json.loads(report_path.read_text())
    assert report["kind"] == "settle" and report["ok"]
    assert report["hil"]["settled"] and report["sim"]["settled"]
    assert report["differences"]["settling_time_s"] <= report["allowed"]["settling_time_s"]


def test_a_profile_without_a_plant_runs_on_field_io_against_the_emulator(machines, rtctl_cmd):
    tank = machines / "tank-level" / "tank-level.yaml"
    text = tank.read_text()
    field_only = tank.with_name("field-only.yaml")
    field_only.write_text(text[:text.index("plant:\n")] + text[text.index("io:\n"):])
    serve = subprocess.Popen([*rtctl_cmd, "hil", "serve", "--profile", str(tank), "--link", "modbus-tcp",
                              "--priority", "0"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = serve.stdout.readline()
        assert line.startswith("READY "), line + serve.stderr.read()
        url = line.split()[1]
        stats_path = field_only.with_name("stats.json")
        run = subprocess.run([*rtctl_cmd, "run", "--profile", str(field_only), "--io", url, "--duration", "4",
                              "--no-rt", "--no-status", "--no-hmi", "--stats-json", str(stats_path)],
                             capture_output=True, text=True, timeout=120)
    finally:
        serve.send_signal(signal.SIGTERM)
        serve.communicate(timeout=30)
    assert run.returncode == 0, run.stdout + run.stderr
    assert any(line.startswith("verdict: ") for line in run.stdout.splitlines()), run.stdout
    # it controlled the emulated tank over the link: the level came to the set-point (whether it stayed
    # inside the 2 % band to the end depends on the host's load: a late read holds, then writes the safe 0 V)
    verdict = json.loads(stats_path.read_text())["verdict"]
    assert verdict["setpoint"] == pytest.approx(0.5)
    assert abs(verdict["steady_state_error"]) < 5 * verdict["band"], verdict
    assert verdict["overshoot"] < 0.2, verdict
