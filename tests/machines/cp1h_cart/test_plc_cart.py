"""cp1h-cart's default flow (plc-flow): swing-up rungs, two PID(190) blocks summed, pulse output."""

import math

import numpy as np
import pytest

from rtctl.blocks.zoning import INVERTED, PENDULUM
from rtctl.errors import ConfigError
from rtctl.machines.cp1h_cart import plc_cart, plc_inputs
from rtctl.machines.cp1h_cart.cart_outcomes import HANGING, hold_outcome
from rtctl.profile.loader import load_profile
from rtctl.scan.runtime import build_program, new_image
from rtctl.scan.session import simulate


@pytest.fixture(scope="module")
def profile():
    return load_profile("cp1h-cart")


@pytest.fixture(scope="module")
def from_hanging(profile):
    return simulate(profile, duration=20.0, initial=HANGING)


def test_it_is_the_default_and_its_words_come_from_the_design(profile):
    program = build_program(profile, None)
    assert isinstance(program, plc_cart.PlcSwingBalance) and profile.controller == "plc-flow"
    angle, cart = (pid.words for pid in program.pids)
    assert (angle.proportional_band, angle.integral_constant, angle.derivative_constant) == (258, 13, 0)
    assert (cart.proportional_band, cart.integral_constant) == (2044, 143)
    assert angle.bits == 16 and angle.zero_deviation_mv == "50%" and angle.set_value == 32768


def test_swings_up_from_hanging_catches_and_balances_inside_the_travel(profile, from_hanging):
    outcome = hold_outcome(from_hanging, profile.plant.params.travel_half_range)
    assert from_hanging.fault is None
    assert outcome["time"] < 10.0 and not outcome["falls"]
    assert outcome["hold_max_angle_deg"] < 5.0
    assert outcome["max_cart_mm"] < 200.0  # 80 % of the travel, swing-up included
    region = from_hanging.trace["region"]
    assert region[0] == PENDULUM and region[-1] == INVERTED
    assert np.all(from_hanging.trace["pulse_frequency"] <= 50_000.0)


def test_a_fall_hands_over_to_the_swing_up_and_it_is_caught_again(profile):
    # 40 deg and 6 rad/s outward: out of the inverted region in a few scans (a 3 rad/s push from upright is
    # recovered since the sum rung's block_span; the push table)
    result = simulate(profile, duration=12.0, initial={"pendulum_angle": 0.7, "pendulum_rate": 6.0})
    region = result.trace["region"]
    assert result.fault is None and np.any(region == PENDULUM) and region[-1] == INVERTED


def test_pulse_direction_follows_the_lean(profile):
    program = build_program(profile, None)
    image = new_image(profile)
    program.bind(image)
    program.start(0.0)
    i = image.input_index("pendulum_angle")
    for k, degrees in enumerate((2.0, 2.0)):  # leaning toward +x: drive toward +x (direction bit 0 here)
        image.raw_inputs[i] = math.floor((math.radians(degrees) + math.pi) / (2 * math.pi) * 4095 + 0.5)
        assert program.scan(0.01 * k, 0.01, image) is None
    assert program.region == INVERTED and program.speed > 0.0
    assert image.outputs[image.output_index("direction")] == 0.0
    assert image.outputs[image.output_index("pulse_frequency")] > 0.0


def _two_scans(profile, position, degrees):
    """The flow entered at the rod upright with the cart at ``position`` (m), then the rod at ``degrees``: speed, m/s."""
    program = build_program(profile, None)
    image = new_image(profile)
    program.bind(image)
    program.start(0.0)
    image.inputs[image.input_index("cart_position")] = position
    i = image.input_index("pendulum_angle")
    for k, angle in enumerate((0.0, degrees)):
        image.raw_inputs[i] = math.floor((math.radians(angle) + math.pi) / (2 * math.pi) * 4095 + 0.5)
        assert program.scan(0.01 * k, 0.01, image) is None
    assert program.region == INVERTED
    return program.speed, image.outputs[image.output_index("pulse_frequency")]


def test_two_blocks_pulling_apart_do_not_pin_each_other_and_the_sum_rung_limits_the_total(profile):
    """Sum rung with block_span 2: each PID(190) block's MV spans 2 x 2 m/s, their sum is limited to 2 m/s.

    Cart 150 mm out (the cart block asks for +1.17 m/s), rod then 30 deg toward the centre: the angle block
    asks for 2.6 m/s more toward the centre.  With both blocks on +-2 m/s (block_span 1) the angle block sat
    at 0 % (-2 m/s) and the sum sent -0.83 m/s; now it gets its way up to the drive's limit.
    """
    speed, frequency = _two_scans(profile, 0.15, -30.0)
    assert speed == pytest.approx(-2.0) and frequency == 50_000.0  # the sum rung's limit, frequency_max
    speed, _ = _two_scans(profile, 0.15, -5.0)  # inside both blocks' range: the same sum as before
    angle_kp, cart_kp = (pid.gains[0] * profile.controllers["plc-flow"].params.block_span for pid in
                         build_program(profile, None).pids)
    per_count = 50_000 * 40e-6 / 32767.5
    counts_per_rad = 65535 / (2 * math.pi)
    word = math.floor((math.radians(-5.0) + math.pi) / (2 * math.pi) * 4095 + 0.5) / 4095 * 2 * math.pi - math.pi
    step = round(word * counts_per_rad) - round(0.0)  # PV counts moved by the second scan
    assert speed == pytest.approx(angle_kp * step * per_count * (1 + 0.01 / 0.13), abs=0.02)


def test_a_frozen_angle_word_while_the_speed_changes_is_a_fault_like_the_seed_flows(profile):
    """Rung 1 is the seed flow's (plc_inputs.InputRung): a leaning word that never moves while the angle
    PID(190)'s integral ramps the pulse frequency is a frozen sensor; pulses stop at once."""
    program = build_program(profile, None)
    image = new_image(profile)
    program.bind(image)
    program.start(0.0)
    image.raw_inputs[image.input_index("pendulum_angle")] = math.floor((math.radians(3.0) + math.pi)
                                                                       / (2 * math.pi) * 4095 + 0.5)
    faults = [program.scan(0.01 * k, 0.01, image) for k in range(60)]
    assert plc_inputs.ANGLE_FROZEN in faults and faults[-1] == plc_inputs.ANGLE_FROZEN  # latched
    assert image.outputs[image.output_index("pulse_frequency")] == 0.0


def test_online_words_and_the_drive_check(profile):
    program = build_program(profile, None)
    assert program.parameters()["cart.proportional_band"] == 2044.0
    program.set_parameter("angle.proportional_band", 140)
    assert program.pids[0].words.proportional_band == 140
    with pytest.raises(ConfigError, match="no online parameter"):
        program.set_parameter("pendulum.proportional_band", 100)
    program.set_parameter("swing.accel_limit", 1.5)  # the swing-up rungs' LIMT follows
    assert (program.pump.push_limit.minimum, program.pump.push_limit.maximum) == (-1.5, 1.5)
    with pytest.raises(ConfigError, match="swing: gain expected"):
        program.set_parameter("swing.gain", -1.0)
    assert program.parameters()["swing.gain"] == 0.5
    assert program.retained_state() == {}  # PID(190) initialises its work area at each OFF->ON edge
    bad = load_profile("cp1h-cart", {"plant": {"params": {"pulses_per_rev": 10000}}})
    with pytest.raises(ConfigError, match="travel_per_pulse"):
        build_program(bad, None)
