"""__NAME__'s program on its simulated tank, scan by scan (``pytest __NAME__``)."""

from pathlib import Path

import pytest

import rtctl.testing

PROFILE = Path(__file__).with_name("__NAME__.yaml")


def test_the_level_settles_at_the_setpoint():
    with rtctl.testing.session(PROFILE) as s:
        s.step_for(15.0)
        assert s.state == "active"
        assert s["level"] == pytest.approx(0.5, abs=0.01)
        assert s["high_alarm"] == 0.0


def test_a_new_setpoint_online_is_ramped_and_reached():
    with rtctl.testing.session(PROFILE) as s:
        s.step_for(10.0)
        s.set_parameters(setpoint=0.8)
        s.step_for(0.5)
        assert s["setpoint"] == pytest.approx(0.5 + 0.2 * 0.5, abs=0.01)   # setpoint_rate 0.2 m/s
        s.step_for(15.0)
        assert s["level"] == pytest.approx(0.8, abs=0.01)


def test_the_high_level_alarm_waits_for_its_delay():
    with rtctl.testing.session(PROFILE) as s:
        s.step_for(1.0)
        s.force("level", 1.05)           # m: the transmitter reads high
        s.step_for(1.9)
        assert s["high_alarm"] == 0.0
        s.step_for(0.2)
        assert s["high_alarm"] == 1.0
        s.release("level")
        s.step(1)
        assert s["high_alarm"] == 0.0


def test_an_overflow_trips_the_runtime_and_stops_the_pump():
    with rtctl.testing.session(PROFILE) as s:
        s.step_for(1.0)
        s.force("level", 1.18)
        s.step(1)
        assert s.state == "fault" and s.fault.startswith("tank overflow")
        assert s.applied["pump"] == 0.0


def test_a_silent_transmitter_holds_the_pump_then_stops_it_then_recovers():
    with rtctl.testing.session(PROFILE) as s:
        s.step_for(5.0)
        s.link_fault("timeout", scans=10)     # the level transmitter stops answering for 0.1 s
        s.step(10)
        assert s.applied["pump"] == 0.0       # past io.fault.hold_cycles: the safe output
        s.step_for(1.0)
        assert s.state == "active" and s.applied["pump"] > 0.0
