"""HYSTERESIS, LIMIT, LIMITALARM, DEADBAND: outputs, NaN, and bounds checked as a pair."""

import math

import pytest

from rtctl.blocks import Deadband, Hysteresis, Limit, LimitAlarm
from rtctl.errors import ConfigError


def test_hysteresis_switches_on_below_low_off_above_high_and_holds_between():
    band = Hysteresis(19.0, 21.0, name="heater")
    assert [band.update(x) for x in (20.0, 18.9, 20.0, 21.0, 21.1, 20.0, math.nan, 18.0)] == [
        False, True, True, True, False, False, False, True]
    assert band.retained() == {"q": 1.0}


def test_limit_clamps_keeps_nan_and_refuses_inverted_bounds_before_changing():
    clamp = Limit(-12.0, 12.0, name="voltage")
    assert [clamp.update(x) for x in (-20.0, 3.0, 20.0)] == [-12.0, 3.0, 12.0]
    assert math.isnan(clamp.update(math.nan))
    with pytest.raises(ConfigError, match="voltage: minimum expected <= maximum, found minimum = 13 > maximum = 12"):
        clamp.set_parameter("minimum", 13.0)
    assert clamp.parameters() == {"minimum": -12.0, "maximum": 12.0}
    clamp.set_parameter("maximum", math.inf)
    assert clamp.update(1e9) == 1e9
    with pytest.raises(ConfigError, match="inverted|expected <="):
        Limit(1.0, 0.0)


def test_limitalarm_flags_each_side_and_a_nan_on_both():
    alarm = LimitAlarm(0.0, 10.0)
    assert alarm.update(5.0) and not alarm.o and not alarm.u
    assert not alarm.update(11.0) and alarm.o and not alarm.u
    assert not alarm.update(-1.0) and alarm.u and not alarm.o
    assert not alarm.update(math.nan) and alarm.o and alarm.u
    with pytest.raises(ConfigError, match="low expected <= high"):
        alarm.set_parameter("high", -5.0)
    assert alarm.high == 10.0


def test_deadband_is_continuous_and_refuses_a_negative_width():
    band = Deadband(0.5)
    assert [band.update(x) for x in (-2.0, -0.5, 0.2, 0.5, 1.5)] == [-1.5, 0.0, 0.0, 0.0, 1.0]
    assert math.isnan(band.update(math.nan))
    with pytest.raises(ConfigError, match="width expected a number 0 <= x"):
        band.set_parameter("width", -0.1)
