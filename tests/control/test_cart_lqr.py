"""Seed 001 LQR with pre-compensator on gobilda-cart."""

import numpy as np
import pytest

from rtctl.control import cart_lqr
from rtctl.errors import ConfigError
from rtctl.image import ProcessImage
from rtctl.machines.gobilda_cart.motor_cart_pole import MotorCartPole
from rtctl.profile.loader import load_profile
from rtctl.scan.session import simulate

SEED_K = (-31.6228, 113.3629, -240.1784, 33.5693)
FROM_REST = {"cart_position": 0.0, "pendulum_angle": 0.0, "cart_velocity": 0.0, "pendulum_rate": 0.0}


@pytest.fixture(scope="module")
def model():
    return MotorCartPole().linear_model()


def test_profile_weights_give_the_seeds_position_gain_and_a_stable_loop(model):
    A, B = model
    K, nbar, poles = cart_lqr.design(cart_lqr.Params(), A, B)
    # Q_11 / R = 1000 -> K_1 = -sqrt(1000) as the seed's eq. (19); N̄ = K_1 as eq. (20)
    assert K[0, 0] == pytest.approx(-np.sqrt(1000.0), rel=1e-9)
    assert nbar == pytest.approx(K[0, 0], rel=1e-9)
    assert np.all(poles.real < 0.0)
    np.testing.assert_allclose(K[0], [-31.6228, 370.284, -179.040, 64.5055], rtol=1e-4)


def test_precompensator_puts_the_linear_steady_state_at_the_reference(model):
    A, B = model
    K, nbar, _ = cart_lqr.design(cart_lqr.Params(), A, B)
    r = 0.5
    x_ss = -np.linalg.solve(A - B @ K, B[:, 0] * nbar * r)
    np.testing.assert_allclose(x_ss, [r, 0.0, 0.0, 0.0], atol=1e-12)


def test_seed_gain_does_not_stabilise_the_derived_model_in_either_sign(model):
    A, B = model
    for sign in (1.0, -1.0):
        params = cart_lqr.Params(gain=tuple(sign * k for k in SEED_K), require_stable=False)
        _, _, poles = cart_lqr.design(params, A, B)
        assert np.max(poles.real) > 0.0
    with pytest.raises(ConfigError, match="does not stabilise"):
        cart_lqr.design(cart_lqr.Params(gain=SEED_K), A, B)


def test_scan_is_the_control_law(model):
    A, B = model
    program = cart_lqr.build(cart_lqr.Params(), A, B)
    image = ProcessImage(cart_lqr.STATE_CHANNELS, ("voltage",))
    program.bind(image)
    x = [0.1, -0.02, 0.03, 0.4]
    image.inputs[:] = x
    assert program.scan(0.0, 1e-3, image) is None
    K, nbar, _ = cart_lqr.design(cart_lqr.Params(), A, B)
    assert image.outputs[0] == pytest.approx(nbar * 0.5 - float(K[0] @ x), rel=1e-12)
    program.set_parameter("cart_reference", 0.2)
    program.scan(0.001, 1e-3, image)
    assert image.outputs[0] == pytest.approx(nbar * 0.2 - float(K[0] @ x), rel=1e-12)


def test_closed_loop_reaches_the_cart_reference_within_table_i():
    run = simulate(load_profile("gobilda-cart"), "lqr", duration=25.0, initial=FROM_REST)
    x, theta = run.states["cart_position"], run.states["pendulum_angle"]
    assert run.fault is None
    assert abs(x[-1] - 0.5) <= 0.02                     # Table I e_ss
    assert x.max() - 0.5 <= 0.1                          # Table I OS
    assert np.abs(theta).max() < 0.1
    settled = np.nonzero(np.abs(x - 0.5) > 0.025)[0][-1] * 1e-3
    assert settled <= 16.0                               # Table I t_settle


def test_seed_gain_in_closed_loop_lets_the_pendulum_fall():
    profile = load_profile("gobilda-cart", overrides={"controllers": {"lqr": {"params": {
        "gain": list(SEED_K), "require_stable": False}}}})
    run = simulate(profile, "lqr", duration=2.0, initial=FROM_REST)
    assert np.abs(run.states["pendulum_angle"]).max() > 0.5


def test_design_report_states_the_stability_findings():
    from rtctl.machines.gobilda_cart import design as seed001

    data = seed001.report(load_profile("gobilda-cart"))
    assert data["controllability_rank"] == 4
    assert not data["seed_gain"]["u = -K x"]["stable"] and not data["seed_gain"]["u = +K x"]["stable"]
    assert not any(entry["stable"] for entry in data["seed_pd"].values())
    assert all(data["controllers"][name]["stable"] for name in ("lqr", "pd"))
    text = seed001.format_report(data)
    assert "UNSTABLE" in text and "N̄ = -31.6228" in text
