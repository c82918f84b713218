"""The plc-flow program: chain, faults, online words, closed loop on the simulated cart."""

import math

import numpy as np
import pytest

from rtctl.blocks.zoning import INVERTED, PENDULUM
from rtctl.errors import ConfigError
from rtctl.machines.cp1h_cart import plc_flow, plc_inputs
from rtctl.profile.loader import load_profile
from rtctl.scan.runtime import build_program, new_image
from rtctl.scan.session import simulate


@pytest.fixture(scope="module")
def profile():
    return load_profile("cp1h-cart")


def bound(profile, controller="plc-flow-seed", overrides=None):
    prof = load_profile("cp1h-cart", overrides) if overrides else profile
    program = build_program(prof, controller)
    image = new_image(prof)
    program.bind(image)
    program.start(0.0)
    return program, image


def set_angle(image, degrees, position=0.0):
    """Write the angle word as the profile's sensor would (12-bit, 000-FFF over +-180 deg)."""
    i = image.input_index("pendulum_angle")
    image.raw_inputs[i] = float(math.floor((math.radians(degrees) + math.pi) / (2 * math.pi) * 4095 + 0.5))
    image.inputs[image.input_index("cart_position")] = position


def test_registered_and_words_from_seed_gains(profile):
    program, _ = bound(profile)
    assert isinstance(program, plc_flow.PlcFlow)
    pend, inv = (pid.words for pid in program.pids)
    assert (pend.proportional_band, pend.integral_constant, pend.derivative_constant) == (100, 10, 2000)
    assert (inv.proportional_band, inv.integral_constant, inv.derivative_constant) == (333, 100, 200)
    assert inv.set_value == 2048 and pend.set_value == round(2047.5 + 46 / 360 * 4095)
    assert inv.zero_deviation_mv == "50%" and inv.operation == "forward"


def test_inverted_region_drives_the_cart_under_the_lean(profile):
    program, image = bound(profile)
    set_angle(image, 2.0)
    assert program.scan(0.0, 0.01, image) is None
    assert program.region == INVERTED
    f = image.outputs[image.output_index("pulse_frequency")]
    d = image.outputs[image.output_index("direction")]
    # word 2070 (2047.5 + 22.75 rounded) vs SV 2048: e = 22, MV = 2047.5 + 3.003 * 22 -> 2114 (P at the edge)
    assert program.pv == 2070.0
    assert program.mv == 2114.0
    assert f == math.floor((2114 - 2047.5) / 2047.5 * 7500 + 0.5)
    assert d == 0.0  # toward +x under a lean toward +x (direction 1 = -x on this drive)
    set_angle(image, -2.0)
    program.scan(0.01, 0.01, image)
    assert image.outputs[image.output_index("direction")] == 1.0


def test_region_switch_is_an_edge_and_the_pendulum_range_applies(profile):
    program, image = bound(profile)
    set_angle(image, 170.0)
    program.scan(0.0, 0.01, image)
    assert program.region == PENDULUM
    assert 4000.0 <= image.outputs[image.output_index("pulse_frequency")] <= 9500.0
    set_angle(image, 30.0)
    program.scan(0.01, 0.01, image)
    assert program.region == INVERTED and program.zoning.transitions == 1
    assert program.trace[program.trace_names.index("transitions")] == 1.0
    assert program.status()["region"] == "inverted"


def test_bumpless_option_keeps_the_pulse_frequency_at_the_switch(profile):
    over = {"controllers": {"plc-flow-seed": {"params": {"bumpless": True}}}}
    jumps = {}
    for name, ov in (("plain", None), ("bumpless", over)):
        program, image = bound(profile, overrides=ov)
        set_angle(image, 47.0)  # pendulum region, near its SV: about 4300 Hz
        program.scan(0.0, 0.01, image)
        before = program.frequency, program.direction
        set_angle(image, 44.0)
        program.scan(0.01, 0.01, image)
        jumps[name] = (before, (program.frequency, program.direction))
    (f0, d0), (f1, d1) = jumps["bumpless"]
    assert d1 == d0 and abs(f1 - f0) <= 4.0
    (f0, d0), (f1, d1) = jumps["plain"]
    assert (d1 != d0) or abs(f1 - f0) > 100.0


def test_travel_limit_fault_stops_pulses(profile):
    program, image = bound(profile)
    set_angle(image, 2.0, position=0.245)
    assert program.scan(0.0, 0.01, image) == plc_inputs.TRAVEL_LIMIT
    assert image.outputs[image.output_index("pulse_frequency")] == 0.0
    set_angle(image, 2.0, position=0.0)
    assert program.scan(0.01, 0.01, image) == plc_inputs.TRAVEL_LIMIT  # latched
    program2, image2 = bound(profile)
    set_angle(image2, 2.0)
    image2.inputs[image2.input_index("end_stop")] = 1.0
    assert program2.scan(0.0, 0.01, image2) == plc_inputs.TRAVEL_LIMIT


def test_angle_out_of_range_fault(profile):
    program, image = bound(profile)
    image.raw_inputs[image.input_index("pendulum_angle")] = 4200.0
    assert program.scan(0.0, 0.01, image) == plc_inputs.ANGLE_OUT_OF_RANGE
    assert image.outputs[image.output_index("pulse_frequency")] == 0.0


def test_frozen_angle_while_the_speed_changes_is_a_fault(profile):
    program, image = bound(profile)
    set_angle(image, 40.0)  # the integral ramps the MV (about 50 Hz per scan) while the word stays put
    faults = [program.scan(0.01 * k, 0.01, image) for k in range(60)]
    assert plc_inputs.ANGLE_FROZEN in faults
    assert image.outputs[image.output_index("pulse_frequency")] == 0.0
    steady, image = bound(profile)
    set_angle(image, 0.0)  # balanced: constant speed, unchanged word, no fault
    assert all(steady.scan(0.01 * k, 0.01, image) is None for k in range(200))


def test_pid_word_out_of_range_at_build_names_the_field():
    over = {"controllers": {"plc-flow-seed": {"params": {"inverted": {"derivative_time": "90 s"}}}}}
    prof = load_profile("cp1h-cart", over)
    with pytest.raises(ConfigError, match="derivative_constant"):
        build_program(prof, "plc-flow-seed")
    over = {"controllers": {"plc-flow-seed": {"params": {"angle_scaling_bcd": True}}}}
    with pytest.raises(ConfigError, match="BCD"):
        build_program(load_profile("cp1h-cart", over), "plc-flow-seed")


def test_online_words(profile):
    program, image = bound(profile)
    params = program.parameters()
    assert params["inverted.proportional_band"] == 333.0
    program.set_parameter("inverted.proportional_band", 250)
    assert program.pids[INVERTED].words.proportional_band == 250
    with pytest.raises(ConfigError, match="integral_constant"):
        program.set_parameter("inverted.integral_constant", 9000)
    with pytest.raises(ConfigError, match="no online parameter"):
        program.set_parameter("inverted.gain", 1)
    with pytest.raises(ConfigError, match="whole number"):
        program.set_parameter("pendulum.set_value", 1.5)
    assert program.pids[INVERTED].words.integral_constant == 100


def test_seed_inverted_gains_do_not_hold_it(profile):
    """Kp = 3 counts/count is 0.29 m/s per rad with the inferred gear: the pendulum falls (reported, not hidden)."""
    result = simulate(profile, controller="plc-flow-seed", duration=3.0, initial={"pendulum_angle": math.radians(2.0)})
    assert np.any(result.trace["region"] == PENDULUM)
