"""Profiles on the generic plants and without a plant: load checks, one-line errors, the settle verdict."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from rtctl.errors import ConfigError
from rtctl.plant import build
from rtctl.profile.loader import load_profile

TANK = Path(__file__).resolve().parents[1] / "data" / "tank-level"


@pytest.fixture
def tank(tmp_path) -> Path:
    """The tank-level example copied into a temp directory (profile and its ./tank_pi.py)."""
    folder = tmp_path / "tank"
    shutil.copytree(TANK, folder)
    return folder / "tank-level.yaml"


def _error(path: Path, old: str, new: str) -> str:
    text = path.read_text()
    assert old in text, old
    path.write_text(text.replace(old, new))
    with pytest.raises(ConfigError) as caught:
        load_profile(str(path))
    message = str(caught.value)
    assert "\n" not in message
    return message


def _line(path: Path, needle: str) -> int:
    return next(i for i, line in enumerate(path.read_text().splitlines(), 1) if needle in line)


def test_the_tank_profile_loads_and_its_plant_names_come_from_its_params(tank):
    profile = load_profile(str(tank))
    plant = build(profile)
    assert plant.input_names == ("pump",)
    assert plant.output_names == ("level_reading",)
    assert plant.state_names == ("pump_ramp", "pump_flow", "level")
    assert profile.settle.band == pytest.approx(0.02) and profile.settle.relative
    assert profile.settle.setpoint == pytest.approx(0.5)


def test_a_channel_the_generic_plant_does_not_measure_is_one_line_naming_its_signals(tank):
    message = _error(tank, "signal: level_reading,", "signal: levle,")
    assert f"tank-level.yaml:{_line(tank, 'signal: levle')}: io.inputs[0].signal" in message
    assert "a signal the block-diagram plant measures (level_reading), found 'levle'" in message


def test_an_initial_state_the_plant_lacks_is_refused(tank):
    message = _error(tank, "initial: {level: 0.1}", "initial: {volume: 0.1}")
    assert "plant.initial.volume: expected a state of block-diagram (pump_ramp, pump_flow, level)" in message


def test_an_algebraic_loop_is_refused_at_load_naming_its_blocks(tank):
    message = _error(tank, "{name: outflow, type: gain, input: level,", "{name: outflow, type: gain, input: net_flow,")
    assert "plant.params.blocks: expected no algebraic loop" in message
    assert re.search(r"found <the loop (net_flow <- outflow <- net_flow|outflow <- net_flow <- outflow) "
                     r"\(each reads the next\)>$", message), message


def test_an_unknown_block_signal_names_the_line_and_the_signals(tank):
    message = _error(tank, "inputs: [pump_flow, -outflow]", "inputs: [pump_flow, -outflw]")
    assert f"tank-level.yaml:{_line(tank, '-outflw')}: plant.params.blocks[3].inputs[1]: expected a signal " in message
    assert "found 'outflw'" in message


def test_a_block_parameter_in_the_wrong_unit_is_refused(tank):
    message = _error(tank, "time_constant: 0.3 s", "time_constant: 0.3 m")
    assert "plant.params.blocks[1].params.time_constant: expected a unit of s" in message


def test_a_state_space_matrix_of_the_wrong_shape_names_matrix_and_shapes(write_profile, minimal_text):
    text = minimal_text.replace("  model: rotary-pendulum\n  params: {}\n  initial: {pendulum_angle: 3 deg}\n", """\
  model: state-space
  params:
    states: [arm_angle, pendulum_angle]
    inputs: [voltage]
    outputs: [arm_angle, pendulum_angle]
    a: [[0, 1], [0, 0]]
    b: [[0, 1], [1, 0]]
    c: [[1, 0], [0, 1]]
""")
    path = write_profile(text)
    with pytest.raises(ConfigError) as caught:
        load_profile(str(path))
    line = _line(path, "b: [[0, 1]")
    assert re.search(rf"variant\.yaml:{line}: plant\.params\.b: expected a 2x1 matrix \(2 states x 1 inputs\), "
                     r"found <2x2>$", str(caught.value))


def test_settle_names_a_channel_or_a_trace(tank):
    message = _error(tank, "settle: {signal: input:level,", "settle: {signal: input:lvl,")
    assert "settle.signal: expected a channel (input:level, output:pump) or trace:NAME, found 'input:lvl'" in message


def test_settle_band_is_a_percentage_or_a_value(tank):
    message = _error(tank, "band: 2 %", "band: wide")
    assert "settle.band: expected a percentage of the step (2 %) or a value (5 mm), found 'wide'" in message
    tank.write_text(tank.read_text().replace("band: wide", "band: 5 mm"))
    watch = load_profile(str(tank)).settle
    assert watch.band == pytest.approx(0.005) and not watch.relative


def test_fast_run_prints_the_settle_verdict(tank, rtctl_cmd):
    run = subprocess.run([*rtctl_cmd, "run", "--profile", str(tank), "--fast", "--duration", "10"],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    verdict = next(line for line in run.stdout.splitlines() if line.startswith("verdict:"))
    assert re.match(r"verdict: settles in \d\.\d+ s \(±2 % of the 0\.4\d* m step to 0\.5 m\), overshoot [\d.]+ %, "
                    r"steady-state error -?[\d.e-]+ m; meets its limits$", verdict), verdict


def _plantless(tank: Path) -> Path:
    text = tank.read_text()
    start, end = text.index("plant:\n"), text.index("io:\n")
    path = tank.with_name("field-only.yaml")
    path.write_text(text[:start] + text[end:])
    return path


def test_a_profile_without_a_plant_validates(tank, rtctl_cmd):
    path = _plantless(tank)
    profile = load_profile(str(path))
    assert profile.plant is None
    run = subprocess.run([*rtctl_cmd, "validate", str(path)], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    assert "no plant: it runs on field I/O only (rtctl run --io URL)" in run.stdout


@pytest.mark.parametrize("command, what", [
    (["run", "--fast", "--duration", "1"], "rtctl run --fast"),
    (["run", "--duration", "1", "--no-rt"], "the sim backend"),
    (["hil", "test", "--link", "modbus-tcp"], "rtctl hil test"),
    (["hil", "serve", "--link", "modbus-tcp"], "rtctl hil serve"),
])
def test_a_profile_without_a_plant_refuses_what_needs_one_in_one_line(tank, rtctl_cmd, command, what):
    path = _plantless(tank)
    run = subprocess.run([*rtctl_cmd, *command[:1], *command[1:2], "--profile", str(path), *command[2:]]
                         if command[0] == "hil" else [*rtctl_cmd, command[0], "--profile", str(path), *command[1:]],
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 2, run.stdout + run.stderr
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1, run.stderr
    assert f"{what} needs a plant, and profile 'tank-level' has no plant: section" in lines[0]


def test_a_block_parameter_changes_as_a_disturbance_and_an_unknown_one_is_named(tank):
    from rtctl.scan.session import simulate

    text = tank.read_text().replace("  max_step: 2 ms\n", "  max_step: 2 ms\n  disturbances:\n"
                                    "    - {kind: parameter, target: outflow.gain, start: 3 s, amplitude: 2.0e-3}\n")
    tank.write_text(text)
    run = simulate(load_profile(str(tank)), duration=10.0)
    level = run.inputs["level"]
    before, after = level[(run.t > 2.0) & (run.t < 3.0)], level[(run.t > 3.0) & (run.t < 3.5)]
    assert abs(before.mean() - 0.5) < 0.01 and after.min() < 0.49   # the outlet doubles: the level dips
    assert abs(level[-1] - 0.5) < 0.01                              # and the PI brings it back
    tank.write_text(text.replace("target: outflow.gain", "target: outflow.gian"))
    with pytest.raises(ConfigError, match=r"expected a block-diagram parameter \(pump_ramp.rising, "):
        simulate(load_profile(str(tank)), duration=0.1)
