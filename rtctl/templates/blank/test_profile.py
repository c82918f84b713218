"""__NAME__'s program on its simulated plant, scan by scan (``pytest __NAME__``)."""

from pathlib import Path

import pytest

import rtctl.testing

PROFILE = Path(__file__).with_name("__NAME__.yaml")


def test_the_measurement_settles_at_the_setpoint():
    with rtctl.testing.session(PROFILE) as s:
        s.step_for(5.0)
        assert s.state == "active"
        assert s["y"] == pytest.approx(5.0, abs=0.1)
        assert s["u"] == pytest.approx(2.5, abs=0.1)     # the plant's gain is 2


def test_a_forced_measurement_winds_the_output_to_its_limit_and_no_further():
    with rtctl.testing.session(PROFILE) as s:
        s.step_for(2.0)
        s.force("y", 0.0)
        s.step_for(5.0)
        assert s["u"] == 10.0                            # the PI's high limit
        s.release()
        s.step_for(5.0)                                  # clamping anti-windup: it recovers at once
        assert s["y"] == pytest.approx(5.0, abs=0.1)
