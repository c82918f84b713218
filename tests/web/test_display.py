"""Trend signals shown as the profile's ``status:`` entries say: label, display unit, reference, wrap, names."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from rtctl.profile.loader import load_profile
from rtctl.profile.schema import StatusField
from rtctl.web.display import display_of, shown
from tests.hmi.harness import PROFILE


@pytest.fixture(scope="module")
def profile():
    base = load_profile(str(PROFILE))
    return dataclasses.replace(base, status=(
        StatusField(source="input:pendulum_angle", label="θ", display_unit="deg", reference=math.pi, wrap=True),
        StatusField(source="output:voltage", label="u", display_unit="mV"),
        StatusField(source="trace:gain", names=("low", "high")),
    ))


def test_an_angle_from_upright_in_degrees_wrapped(profile):
    display = display_of("input:pendulum_angle", "input", "pendulum_angle", "rad", profile)
    assert display["label"] == "θ" and display["unit"] == "deg" and display["from_status"]
    values = shown(np.array([math.pi, 3.0, -3.1, 2 * math.pi]), display)
    expected = [0.0, math.degrees(3.0 - math.pi), math.degrees(math.remainder(-3.1 - math.pi, 2 * math.pi)), 180.0]
    assert np.allclose(np.abs(values[:3]), np.abs(expected[:3])) and np.allclose(values[:3], expected[:3])
    assert abs(values[3]) == pytest.approx(180.0)         # ±180 is the same angle


def test_units_codes_and_signals_without_an_entry(profile):
    volts = display_of("output:voltage", "output", "voltage", "V", profile)
    assert volts["unit"] == "mV" and shown(np.array([1.5]), volts)[0] == pytest.approx(1500.0)
    codes = display_of("trace:gain", "trace", "gain", "1", profile)
    assert codes["names"] == ["low", "high"] and codes["unit"] == "" and shown(np.array([1.0]), codes)[0] == 1.0
    plain = display_of("input:arm_angle", "input", "arm_angle", "rad", profile)
    assert plain == {"label": "arm_angle", "unit": "rad", "factor": 1.0, "reference": 0.0, "wrap": False,
                     "names": [], "from_status": False}
