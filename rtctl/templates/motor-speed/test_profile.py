"""__NAME__'s program on its simulated motor, scan by scan (``pytest __NAME__``)."""

import math
from pathlib import Path

import pytest

import rtctl.testing
from rtctl.api import ConfigError

PROFILE = Path(__file__).with_name("__NAME__.yaml")
RPM = 2 * math.pi / 60      # rad/s per rpm


def test_the_speed_settles_at_the_setpoint():
    with rtctl.testing.session(PROFILE) as s:
        s.step_for(1.0)
        assert s.state == "active"
        assert s["speed"] == pytest.approx(1000 * RPM, rel=0.02)
        run = s.trace()
    assert run.inputs["speed"].max() < 1.1 * 1000 * RPM          # overshoot under 10 %


def test_a_load_step_is_rejected():
    with rtctl.testing.session(PROFILE) as s:
        s.step_for(1.0)
        s.plant.set_parameter("load_torque", 0.05)                # N*m, five times the nominal load
        s.step_for(0.02)
        assert s["speed"] < 0.97 * 1000 * RPM                     # it dips ...
        s.step_for(1.0)
        assert s["speed"] == pytest.approx(1000 * RPM, rel=0.02)  # ... and the integral brings it back


def test_a_blocked_shaft_trips_the_stall_alarm_after_its_delay():
    with rtctl.testing.session(PROFILE) as s:
        s.step_for(0.5)
        s.force("speed", 0.0)            # the encoder sees no motion: a blocked shaft
        s.step_for(0.9)
        assert s.state == "active" and abs(s["voltage"]) == 24.0
        s.step_for(0.5)
        assert s.state == "fault" and s.fault.startswith("motor stalled")
        assert s.applied["voltage"] == 0.0


def test_the_gain_changes_online_within_its_range():
    with rtctl.testing.session(PROFILE) as s:
        s.step(10)
        s.set_parameters(**{"speed.gain": 0.08})
        assert s.parameters()["speed.gain"] == 0.08
        with pytest.raises(ConfigError, match="speed.*gain"):
            s.set_parameters(**{"speed.gain": -1.0})
        assert s.parameters()["speed.gain"] == 0.08
