"""RAMP, the first-order lag, the moving average, INTEGRAL and DERIVATIVE against closed forms."""

import math

import pytest

from rtctl.blocks import Derivative, FirstOrderLag, Integral, MovingAverage, Ramp
from rtctl.errors import ConfigError


def test_ramp_rises_and_falls_at_its_own_rates_and_starts_at_the_first_target():
    ramp = Ramp(rise_rate=2.0, fall_rate=0.5)
    assert ramp.update(1.0, 0.1) == 1.0  # first target: no ramp from zero
    ys = [ramp.update(2.0, 0.1) for _ in range(6)]
    assert ys == pytest.approx([1.2, 1.4, 1.6, 1.8, 2.0, 2.0])
    ys = [ramp.update(1.9, 0.1) for _ in range(3)]
    assert ys == pytest.approx([1.95, 1.9, 1.9])
    assert ramp.update(math.nan, 0.1) == pytest.approx(1.9)  # NaN target holds
    assert ramp.update(5.0, 0.0) == pytest.approx(1.9)  # no time, no move


def test_ramp_follows_a_missed_slot_by_the_actual_dt_and_checks_its_rates():
    ramp = Ramp(1.0, initial=0.0)
    assert ramp.update(10.0, 0.03) == pytest.approx(0.03)
    with pytest.raises(ConfigError, match="rise_rate"):
        ramp.set_parameter("rise_rate", 0.0)
    ramp.set_parameter("fall_rate", math.inf)
    assert ramp.update(-1.0, 0.01) == -1.0


def test_first_order_lag_matches_the_backward_euler_closed_form_and_settles_on_the_continuous_one():
    tau, h = 0.5, 0.01
    lag = FirstOrderLag(tau)
    ys = [lag.update(1.0, h) for _ in range(300)]
    a = tau / (tau + h)
    assert ys == pytest.approx([1.0 - a ** (k + 1) for k in range(300)], rel=1e-12)
    assert ys[-1] == pytest.approx(1.0 - math.exp(-6.0), abs=1e-3)  # t = 3 s = 6 tau: the continuous lag
    assert FirstOrderLag(0.0).update(0.3, h) == 0.3


def test_moving_average_over_its_window_fewer_at_the_start_and_no_drift():
    average = MovingAverage(4)
    assert [average.update(x) for x in (4.0, 8.0, 0.0, 4.0, 8.0)] == [4.0, 6.0, 4.0, 4.0, 5.0]
    for k in range(100_003):
        average.update(0.1 * (k % 7))
    assert average.y == pytest.approx(sum(0.1 * (k % 7) for k in range(99_999, 100_003)) / 4, abs=1e-12)
    with pytest.raises(ConfigError, match="samples"):
        MovingAverage(0)


def test_integral_is_the_rectangle_sum_clamped_and_retained():
    integral = Integral(2.0, low=-1.0, high=1.0, name="flow total")
    ys = [integral.update(1.0, 0.1) for _ in range(7)]
    assert ys == pytest.approx([0.2, 0.4, 0.6, 0.8, 1.0, 1.0, 1.0])
    assert integral.update(-1.0, 0.1) == pytest.approx(0.8)  # leaves the bound at once
    assert integral.retained() == pytest.approx({"y": 0.8})
    with pytest.raises(ConfigError, match="outside the bounds"):
        integral.restore({"y": 3.0})
    with pytest.raises(ConfigError, match="low expected <= high"):
        integral.set_parameter("low", 2.0)
    integral.restore({"y": -0.5})
    assert integral.y == -0.5


def test_derivative_of_a_ramp_through_its_filter_matches_the_closed_form():
    gain, tf, h, slope = 2.0, 0.05, 0.01, 3.0
    derivative = Derivative(gain, tf)
    ys = [derivative.update(slope * k * h, h) for k in range(100)]
    a = tf / (tf + h)
    expected = [0.0] + [gain * slope * (1.0 - a ** k) for k in range(1, 100)]
    assert ys == pytest.approx(expected, rel=1e-9, abs=1e-12)
    assert ys[-1] == pytest.approx(gain * slope, rel=1e-6)
    plain = Derivative(1.0, 0.0)
    assert [plain.update(x, 0.5) for x in (0.0, 1.0, 3.0)] == [0.0, 2.0, 4.0]
    with pytest.raises(ConfigError, match="filter_time"):
        plain.set_parameter("filter_time", -1.0)
