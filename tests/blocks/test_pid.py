"""The complete PID block against closed forms: steps, filtered D, windup, bumpless transfer, action, checks."""

import math

import pytest

from rtctl.blocks import Pid
from rtctl.errors import ConfigError

H = 0.01


def test_pi_on_a_constant_error_is_exactly_the_continuous_ramp_k_e_plus_k_e_t_over_ti():
    gain, ti, e = 2.0, 0.5, 0.3
    pid = Pid(gain=gain, integral_time=ti)
    us = [pid.update(1.0, 1.0 - e, H) for _ in range(200)]
    assert us == pytest.approx([gain * (e + e * k * H / ti) for k in range(200)], rel=1e-12)


def test_parallel_form_gives_the_same_output_as_the_equivalent_isa_form():
    isa = Pid(gain=2.0, integral_time=0.5, derivative_time=0.1, filter_time=0.02)
    parallel = Pid(form="parallel", proportional_gain=2.0, integral_gain=4.0, derivative_gain=0.2, filter_time=0.02)
    for k in range(100):
        y = math.sin(0.1 * k)
        assert isa.update(0.5, y, H) == pytest.approx(parallel.update(0.5, y, H), rel=1e-12, abs=1e-15)


def test_derivative_of_a_measurement_ramp_through_the_n_filter_matches_its_closed_form():
    gain, td, n, slope = 1.5, 0.2, 10.0, 0.4
    tf = td / n
    pid = Pid(gain=gain, derivative_time=td, derivative_filter=n, setpoint_weight=0.0)
    a = tf / (tf + H)
    for k in range(150):
        u = pid.update(0.0, slope * k * H, H)
        p = -gain * slope * k * H
        d = 0.0 if k == 0 else -gain * td * slope * (1.0 - a ** k)
        assert u == pytest.approx(p + d, rel=1e-9, abs=1e-12)
    t = 149 * H  # and the continuous filtered derivative, K·Td·a·(1 - exp(-t/Tf)), within a step's error
    assert pid.d == pytest.approx(-gain * td * slope * (1.0 - math.exp(-t / tf)), rel=0.02)


def test_p_control_of_an_integrator_follows_the_closed_loop_exponential():
    gain, r = 4.0, 1.0
    pid = Pid(gain=gain)
    y = 0.0
    for k in range(100):
        assert y == pytest.approx(r * (1.0 - (1.0 - gain * H) ** k), rel=1e-9, abs=1e-12)
        y += pid.update(r, y, H) * H
    assert y == pytest.approx(r * (1.0 - math.exp(-gain * 1.0)), abs=0.01)  # t = 1 s, continuous


def test_setpoint_weights_remove_the_proportional_and_derivative_kick_on_a_setpoint_step():
    kick = Pid(gain=1.0, derivative_time=0.1, setpoint_weight=1.0, derivative_weight=1.0)
    smooth = Pid(gain=1.0, derivative_time=0.1, setpoint_weight=0.0, derivative_weight=0.0)
    for pid in (kick, smooth):
        pid.update(0.0, 0.0, H)
    assert kick.update(1.0, 0.0, H) == pytest.approx(1.0 + 0.1 / H)  # P + D on error jump with r
    assert smooth.update(1.0, 0.0, H) == 0.0


def windup_run(anti_windup: str):
    """PI on an integrator plant, output limits ±1, setpoint step 5: (overshoot, scans saturated after y > r)."""
    pid = Pid(gain=2.0, integral_time=1.0, output_low=-1.0, output_high=1.0, anti_windup=anti_windup,
              tracking_time=0.5)
    y, peak, saturated_after = 0.0, 0.0, 0
    for _ in range(6000):
        u = pid.update(5.0, y, H)
        if y > 5.0 and pid.saturated == 1:
            saturated_after += 1
        y += u * H
        peak = max(peak, y)
    assert y == pytest.approx(5.0, abs=0.01)  # all settle eventually
    return peak - 5.0, saturated_after


def test_anti_windup_by_clamping_and_by_back_calculation_recover_at_once_without_it_overshoots():
    overshoot_none, stuck_none = windup_run("none")
    overshoot_clamp, stuck_clamp = windup_run("clamping")
    overshoot_back, stuck_back = windup_run("back-calculation")
    assert overshoot_none > 1.0 and stuck_none > 50  # the wound-up integral holds u at +1 long past r
    assert overshoot_clamp < 0.2 * overshoot_none and stuck_clamp == 0
    assert overshoot_back < 0.2 * overshoot_none and stuck_back == 0


def test_bumpless_transfer_auto_to_manual_and_back():
    pid = Pid(gain=2.0, integral_time=0.3, derivative_time=0.05, filter_time=0.01, output_low=-10, output_high=10)
    y = 0.0
    for _ in range(50):
        u = pid.update(1.0, y, H)
        y += 0.5 * u * H
    pid.set_parameter("auto", 0)
    assert pid.update(1.0, y, H) == u  # manual starts at the last auto output
    pid.set_parameter("manual_output", 3.0)
    for _ in range(20):
        u = pid.update(1.0, y, H)
        y += 0.5 * u * H
    assert u == 3.0
    pid.set_auto(True)
    assert pid.update(1.0, y, H) == pytest.approx(3.0, abs=1e-12)  # auto starts at the last manual output
    assert pid.update(1.0, y, H) != 3.0  # and controls from there


def test_reverse_and_direct_action_and_feed_forward():
    reverse = Pid(gain=2.0)
    direct = Pid(gain=2.0, action="direct")
    assert reverse.update(1.0, 0.5, H) == 1.0  # below setpoint: output up
    assert direct.update(1.0, 0.5, H) == -1.0
    assert direct.update(1.0, 1.5, H, feedforward=0.25) == 1.25


def test_online_retune_of_the_gain_does_not_kick_the_output():
    pid = Pid(gain=1.0, integral_time=1.0)
    for _ in range(10):
        u = pid.update(1.0, 0.2, H)
    before = pid.update(1.0, 0.2, 0.0)  # a zero-length scan: the output as it stands
    pid.set_parameter("gain", 3.0)
    assert pid.update(1.0, 0.2, 0.0) == pytest.approx(before, rel=1e-12)
    assert u < before + 1e-9


def test_parameters_are_checked_when_set_and_nothing_changes_when_refused():
    pid = Pid(gain=1.0, integral_time=2.0, output_low=0.0, output_high=100.0, name="level PID")
    before = pid.parameters()
    assert set(before) == {"gain", "integral_time", "derivative_time", "filter_time", "setpoint_weight",
                           "derivative_weight", "output_low", "output_high", "auto", "manual_output"}
    for name, bad, message in (("integral_time", -1.0, "integral_time expected"),
                               ("derivative_time", math.nan, "derivative_time expected"),
                               ("filter_time", -0.1, "filter_time expected"),
                               ("gain", 0.0, "gain expected"),
                               ("output_low", 150.0, "output_low expected <= output_high"),
                               ("output_high", -1.0, "output_low expected <= output_high"),
                               ("manual_output", 101.0, "manual_output expected within"),
                               ("auto", 0.5, "auto expected a whole number"),
                               ("kp", 1.0, "no online parameter 'kp'")):
        with pytest.raises(ConfigError, match=f"level PID: {message}"):
            pid.set_parameter(name, bad)
        assert pid.parameters() == before
    with pytest.raises(ConfigError, match="output_low expected <= output_high"):
        Pid(output_low=1.0, output_high=0.0, manual_output=0.5)
    with pytest.raises(ConfigError, match="integral_time"):
        Pid(integral_time=-3.0)
    pid.set_parameter("integral_time", math.inf)  # no integral action
    assert pid.parameters()["integral_time"] == math.inf


def test_integral_mode_and_manual_output_are_retained_and_restored_checked():
    pid = Pid(gain=1.0, integral_time=1.0, output_low=-5.0, output_high=5.0)
    for _ in range(30):
        pid.update(1.0, 0.0, H)
    kept = pid.retained()
    assert kept["integral"] == pytest.approx(0.3) and kept["auto"] == 1.0
    fresh = Pid(gain=1.0, integral_time=1.0, output_low=-5.0, output_high=5.0)
    fresh.restore(kept)
    assert fresh.update(1.0, 0.0, H) == pytest.approx(pid.update(1.0, 0.0, H))
    with pytest.raises(ConfigError, match="manual_output expected within"):
        fresh.restore({"integral": 0.0, "manual_output": 9.0})
    assert fresh.retained()["integral"] != 0.0  # nothing of the refused set applied


def test_a_nan_measurement_leaves_the_integral_and_derivative_state_alone():
    pid = Pid(gain=1.0, integral_time=1.0, derivative_time=0.1)
    for _ in range(5):
        pid.update(1.0, 0.0, H)
    integral = pid.integral
    assert math.isnan(pid.update(1.0, math.nan, H))
    assert pid.integral == integral and not math.isnan(pid.d)
    assert not math.isnan(pid.update(1.0, 0.0, H))


def test_limits_away_from_zero_need_no_manual_output_and_manual_starts_inside_them():
    pid = Pid(gain=1.0, output_low=4.0, output_high=20.0, auto=False)  # a 4-20 mA output
    assert pid.update(1.0, 0.0, H) == 4.0
