"""The three machine profiles: every seed value written out, and a plain LQR that balances from 3 deg."""

from __future__ import annotations

import dataclasses
import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from rtctl import plugins
from rtctl.profile.loader import load_profile
from rtctl.synthesis.lqr import lqr

PROFILES = Path(__file__).resolve().parents[2] / "firmware_profiles"
MACHINES = {"cp1h-cart": "servo-cart-pole", "quanser-rip": "rotary-pendulum", "gobilda-cart": "motor-cart-pole"}
#: each profile's plain LQR state feedback (cp1h-cart's is a reference for comparison, not its default)
REFERENCE_LQR = {"cp1h-cart": "lqr-reference", "quanser-rip": "stand-in", "gobilda-cart": "stand-in"}


@pytest.mark.parametrize("name, model", MACHINES.items())
def test_profile_writes_every_plant_parameter_and_matches_the_model_defaults(name, model):
    raw = yaml.safe_load((PROFILES / f"{name}.yaml").read_text())
    params_type = plugins.params_type("plant", model)
    assert raw["plant"]["model"] == model
    assert set(raw["plant"]["params"]) == {f.name for f in dataclasses.fields(params_type)}
    profile = load_profile(name)
    loaded, defaults = profile.plant.params, params_type()
    for field in dataclasses.fields(params_type):
        assert getattr(loaded, field.name) == pytest.approx(getattr(defaults, field.name), rel=1e-12), field.name


@pytest.mark.parametrize("name, model", MACHINES.items())
def test_reference_lqr_is_stable_on_the_linear_model(name, model):
    profile = load_profile(name)
    params = profile.controller_config(REFERENCE_LQR[name]).params
    plant = plugins.resolve("plant", model)(profile.plant.params)
    A, B = plant.linear_model()
    design = lqr(A, B, np.diag(params.Q), [[params.R]])
    assert np.all(design.poles.real < 0)
    assert design.residual < 1e-8


def test_quanser_stand_in_uses_seed002_weights():
    params = load_profile("quanser-rip").controller_config("stand-in").params
    assert list(params.Q) == [32.8, 52.2, 6.1, 2.5] and params.R == 1.02
    assert params.references[1] == pytest.approx(math.pi)


@pytest.mark.parametrize("name", list(MACHINES))
def test_reference_lqr_balances_from_3_deg_within_the_actuator_limits(name):
    if name == "gobilda-cart" and importlib.util.find_spec("rtctl.scaling.limits") is None:
        pytest.skip("the overvoltage limiter (rtctl.scaling.limits) is not on this branch yet")
    from rtctl.scan.session import simulate

    profile = load_profile(name)
    if name == "cp1h-cart":  # starts hanging: its default swings up (tests/control/test_plc_cart.py)
        assert profile.plant.initial["pendulum_angle"] == pytest.approx(math.pi)
    else:
        assert profile.plant.initial["pendulum_angle"] == pytest.approx(math.radians(3))
    result = simulate(profile, REFERENCE_LQR[name], duration=10.0, initial={"pendulum_angle": math.radians(3)})
    assert result.fault is None
    theta = np.asarray(result.states["pendulum_angle"])
    assert abs(theta[-1]) < math.radians(0.5)
    assert np.max(np.abs(theta)) < math.radians(3.1)
    for channel in profile.io.outputs:
        applied = np.asarray(result.applied[channel.name])
        low, high = channel.limits
        assert np.all(applied >= low) and np.all(applied <= high)
    if name == "cp1h-cart":
        # never near the end stops, never at the 100 kHz ceiling
        assert np.max(np.abs(result.states["cart_position"])) < 0.05
        assert np.max(result.applied["pulse_frequency"]) < 100_000
