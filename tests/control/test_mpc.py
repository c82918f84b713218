"""Seed 001's MPC: formulation, constraints over a run, fallback, bad input."""

import dataclasses

import numpy as np
import pytest

from rtctl.control import mpc
from rtctl.errors import ConfigError
from rtctl.machines.gobilda_cart.motor_cart_pole import MotorCartPole
from rtctl.profile.loader import load_profile
from rtctl.profile.schema import OvervoltageAllowance
from rtctl.scan.session import simulate
from rtctl.synthesis.discretise import zero_order_hold

FROM_REST = {"cart_position": 0.0, "pendulum_angle": 0.0, "cart_velocity": 0.0, "pendulum_rate": 0.0}
RULE = OvervoltageAllowance(continuous=12.0, peak=36.0, allowance=1.5, recovery=1.5)


@pytest.fixture(scope="module")
def model():
    return MotorCartPole().linear_model()


@pytest.fixture(scope="module")
def profile():
    return load_profile("gobilda-cart")


def test_cost_is_lqr_cost_plus_weighted_moves(model):
    """The closed-loop-paradigm identity the diagonal Hessian rests on, on a short horizon."""
    A, B = model
    params = mpc.Params(prediction_horizon=300, control_horizon=5)
    plan = mpc.design(params, A, B)
    Ad, Bd = zero_order_hold(A, B, params.sampling_period)
    import scipy.linalg
    Ts = params.sampling_period
    Q = np.diag([Ts, Ts, 0.0, 0.0])
    R = np.array([[params.input_weight * Ts]])
    P = scipy.linalg.solve_discrete_are(Ad, Bd, Q, R)
    rng = np.random.default_rng(1)
    e0 = np.array([-0.5, 0.01, 0.02, -0.1])
    v = rng.normal(size=5)
    e, cost = e0.copy(), 0.0
    for k in range(params.prediction_horizon):
        c = v[plan.block_of_step[k]]
        u = float(-(plan.gain @ e)[0]) + c
        cost += e @ Q @ e + R[0, 0] * u * u
        e = Ad @ e + Bd[:, 0] * u
    cost += e @ P @ e
    expected = e0 @ P @ e0 + 0.5 * np.sum(plan.hessian_diagonal[:-1] * v * v)
    assert cost == pytest.approx(expected, rel=1e-8)


def test_constraint_rows_predict_the_angle_and_input(model):
    A, B = model
    params = mpc.Params(prediction_horizon=300, control_horizon=5, constraint_points=10)
    plan = mpc.design(params, A, B)
    Ad, Bd = zero_order_hold(A, B, params.sampling_period)
    e0 = np.array([-0.5, 0.01, 0.0, 0.2])
    v = np.array([3.0, -2.0, 1.0, 0.5, -0.5])
    e, thetas, inputs = e0.copy(), [], []
    for k in range(params.prediction_horizon + 1):
        thetas.append(e[1])
        if k == params.prediction_horizon:
            break
        u = float(-(plan.gain @ e)[0]) + v[plan.block_of_step[k]]
        inputs.append(u)
        e = Ad @ e + Bd[:, 0] * u
    np.testing.assert_allclose(plan.angle_free @ e0 + plan.angle_rows @ v,
                               np.array(thetas)[plan.angle_steps], atol=1e-10)
    np.testing.assert_allclose(plan.input_free @ e0 + plan.input_rows @ v,
                               np.array(inputs)[plan.input_steps], atol=1e-9)


def test_full_horizon_run_meets_hard_limits_and_reaches_the_reference(profile):
    run = simulate(profile, "mpc", duration=25.0, initial=FROM_REST)
    status = run.program.status()
    command, applied = run.outputs["voltage"], run.applied["voltage"]
    x, theta = run.states["cart_position"], run.states["pendulum_angle"]
    assert run.fault is None
    assert status["fallbacks"] == 0 and status["solver_calls"] > 0
    assert np.abs(command).max() < 36.0                     # hard: never at the cap
    np.testing.assert_array_equal(command, applied)         # the saturation rule never had to cut
    assert np.abs(theta).max() <= 0.05 + status["max_slack"] + 2e-3   # soft, slack small
    assert status["max_slack"] < 0.01
    assert abs(x[-1] - 0.5) <= 0.02 and x.max() - 0.5 <= 0.1
    assert np.nonzero(np.abs(x - 0.5) > 0.025)[0][-1] * 1e-3 <= 16.0
    # above 12 V never longer than the 1.5 s allowance
    assert np.count_nonzero(np.abs(applied) > 12.0) * 1e-3 <= 1.5 + 1e-9


def test_failed_solves_fall_back_and_are_counted(profile):
    tight = load_profile("gobilda-cart", overrides={"controllers": {"mpc": {"params": {"max_iterations": 1}}}})
    run = simulate(tight, "mpc", duration=3.0, initial=FROM_REST)
    status = run.program.status()
    assert run.fault is None
    assert status["fallbacks"] > 0 and status["fallbacks"] == status["failures"] + status["timeouts"]
    assert run.trace["fallbacks"][-1] == status["fallbacks"]
    assert np.abs(run.outputs["voltage"]).max() < 36.0      # the fallback is clamped too


def test_without_limiter_the_bound_is_the_input_limit(model):
    A, B = model
    program = mpc.build(mpc.Params(input_limit=20.0), A, B, None, 1e-3)
    assert program.high_bound == program.low_bound == 20.0
    program = mpc.build(mpc.Params(), A, B, RULE, 1e-3)
    assert program.high_bound == pytest.approx(36.0 - mpc.PEAK_MARGIN) and program.low_bound == 12.0


@pytest.mark.parametrize("change, message", [
    ({"control_horizon": 20, "prediction_horizon": 10}, "control_horizon must be <="),
    ({"control_horizon": 60, "constraint_points": 400}, "estimated at"),
    ({"sampling_period": 0.002}, "must equal scan.period"),
    ({"solve_time_budget": 0.002}, "shorter than scan.period"),
    ({"input_limit": 2.0}, "no input plan"),      # cannot catch the profile's 3 deg initial tilt
])
def test_bad_set_ups_are_refused_at_build(profile, change, message):
    params = dataclasses.replace(profile.controllers["mpc"].params, **change)
    with pytest.raises(ConfigError, match=message):
        mpc.make(params, profile)


@pytest.mark.parametrize("key", ["input_limit", "angle_limit", "prediction_horizon"])
def test_empty_limits_or_horizon_are_refused_at_load(key):
    with pytest.raises(ConfigError, match=key):
        load_profile("gobilda-cart", overrides={"controllers": {"mpc": {"params": {key: 0}}}})
