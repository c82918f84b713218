"""Seed 001's two summed PD loops on gobilda-cart."""

import numpy as np
import pytest

from rtctl.control import cart_lqr, pd
from rtctl.errors import ConfigError
from rtctl.image import ProcessImage
from rtctl.machines.gobilda_cart.motor_cart_pole import MotorCartPole
from rtctl.profile.loader import load_profile
from rtctl.scan.session import simulate

SEED = dict(cart_proportional_gain=-50.0, cart_derivative_gain=-400.0,
            angle_proportional_gain=150.0, angle_derivative_gain=100.0)
READINGS = ("reference-minus-measured", "measured-minus-reference")


@pytest.fixture(scope="module")
def model():
    return MotorCartPole().linear_model()


@pytest.mark.parametrize("error", READINGS)
def test_seed_gains_are_unstable_on_the_derived_model_in_both_readings(model, error):
    A, B = model
    params = pd.Params(**SEED, error=error)
    poles = np.linalg.eigvals(A - B @ pd.equivalent_gain(params))
    assert np.max(poles.real) > 0.0
    with pytest.raises(ConfigError, match="does not stabilise"):
        pd.build(params, A, B)


@pytest.mark.parametrize("error", READINGS)
def test_scan_matches_the_equivalent_state_feedback(model, error):
    A, B = model
    params = pd.Params(**SEED, error=error, require_stable=False)
    program = pd.build(params, A, B)
    image = ProcessImage(cart_lqr.STATE_CHANNELS, ("voltage",))
    program.bind(image)
    x = np.array([0.1, -0.02, 0.03, 0.4])
    image.inputs[:] = list(x)
    program.scan(0.0, 1e-3, image)
    K = pd.equivalent_gain(params)[0]
    # u = -K (x - [r, 0, 0, 0])
    assert image.outputs[0] == pytest.approx(-float(K @ (x - [0.5, 0, 0, 0])), rel=1e-12)


def test_profile_gains_reach_the_cart_reference_within_table_i():
    profile = load_profile("gobilda-cart")
    run = simulate(profile, "pd", duration=25.0, initial={"pendulum_angle": 0.0})
    x = run.states["cart_position"]
    assert run.fault is None
    assert abs(x[-1] - 0.5) <= 0.02 and x.max() - 0.5 <= 0.1
    assert np.nonzero(np.abs(x - 0.5) > 0.025)[0][-1] * 1e-3 <= 16.0
    assert np.max(np.real(run.program.poles)) < 0.0
