import math

import numpy as np
import pytest

from rtctl.control import folqr
from rtctl.errors import ConfigError
from rtctl.image import ProcessImage
from rtctl.profile.loader import load_profile
from rtctl.scan.session import simulate
from rtctl.synthesis.checks import riccati_residual
from rtctl.synthesis.lqr import lqr


@pytest.fixture(scope="module")
def profile():
    return load_profile("quanser-rip")


def _program(profile, name, **overrides):
    config = profile.controller_config(name)
    params = config.params
    if overrides:
        import dataclasses
        params = dataclasses.replace(params, **overrides)
    program = {"lqr": folqr.make_lqr, "fo-lqr": folqr.make_fo_lqr, "afo-lqr": folqr.make_afo_lqr}[config.kind](
        params, profile)
    image = ProcessImage(["arm_angle", "pendulum_angle"], ["voltage"])
    program.bind(image)
    return program, image


def test_riccati_gain_satisfies_the_care(profile):
    program, _ = _program(profile, "lqr-riccati")
    A, B = folqr.linear_model(profile)
    Q = np.diag(folqr.SEED_STATE_WEIGHTS)
    R = np.array([[folqr.SEED_INPUT_WEIGHT]])
    design = lqr(A, B, Q, R)
    assert np.allclose(program.gain, design.K[0], rtol=1e-12)
    assert riccati_residual(A, B, Q, R, design.P) < 1e-9
    assert np.allclose(design.K, np.linalg.solve(R, B.T @ design.P))
    # for this structure |k_alpha| = sqrt(q_alpha / rho); the printed -6.21 does not follow from M, S
    assert abs(program.gain[0]) == pytest.approx(math.sqrt(32.8 / 1.02), rel=1e-9)
    assert abs(folqr.SEED_GAIN[0]) != pytest.approx(abs(program.gain[0]), rel=0.05)


def test_given_gain_is_the_printed_one(profile):
    program, _ = _program(profile, "lqr")
    assert program.gain == folqr.SEED_GAIN


def _orders(program, arm_error, arm_rate, pendulum_error, pendulum_rate):
    program._afo_lqr(arm_error, pendulum_error, arm_rate, pendulum_rate)
    return program.beta, program.gamma


@pytest.mark.parametrize("name", ["afo-lqr", "afo-lqr-deg"])
def test_adaptation_follows_table_ii_phase_map(profile, name):
    program, _ = _program(profile, name)
    e = math.radians(5.0)
    # phase: (sign of e, sign of e'), expected sign of the order: deviating -> PD (>= 0), converging -> PI (<= 0)
    for e_sign, rate_sign, expected in ((1, 1, 1), (1, -1, -1), (-1, -1, 1), (-1, 1, -1)):
        beta, gamma = _orders(program, e_sign * e, rate_sign * 0.3, e_sign * e, rate_sign * 0.3)
        for order in (beta, gamma):
            assert -1.0 <= order <= 1.0
            assert order * expected > 0.0
    # e' = 0: sign(0) = 0 (eq. 29), the orders are 0
    assert _orders(program, e, 0.0, e, 0.0) == (0.0, 0.0)


def test_adaptation_magnitude_depends_on_the_error_unit(profile):
    rad, _ = _program(profile, "afo-lqr")
    deg, _ = _program(profile, "afo-lqr-deg")
    e = math.radians(5.0)
    beta_rad, gamma_rad = _orders(rad, e, 1.0, e, 1.0)
    beta_deg, gamma_deg = _orders(deg, e, 1.0, e, 1.0)
    assert beta_rad == pytest.approx(math.tanh(0.082 * e ** 3))
    assert gamma_deg == pytest.approx(math.tanh(0.215 * 5.0 ** 3))
    assert beta_rad < 1e-3 and gamma_rad < 1e-3 and beta_deg > 0.99 and gamma_deg > 0.99


def test_rate_dead_band_makes_small_rates_sign_zero(profile):
    program, _ = _program(profile, "afo-lqr-deg", rate_dead_band=0.5)
    assert _orders(program, 0.1, 0.4, 0.1, -0.4) == (0.0, 0.0)
    beta, gamma = _orders(program, 0.1, 0.6, 0.1, -0.6)
    assert beta > 0.0 > gamma


def test_fall_is_a_fault_with_zero_voltage(profile):
    program, image = _program(profile, "lqr", swing_up=False)
    program.start(0.0)
    image.inputs[:] = [0.0, math.pi + math.radians(40.0)]
    assert program.scan(0.0, 1e-3, image) == folqr.PENDULUM_FELL
    assert image.outputs[0] == 0.0
    assert program.trace[program.trace_names.index("mode")] == folqr.MODE_FALLEN


def test_saturation_at_18_volts(profile):
    program, image = _program(profile, "lqr", swing_up=False)
    program.start(0.0)
    image.inputs[:] = [0.0, math.pi + math.radians(25.0)]
    program.scan(0.0, 1e-3, image)
    assert abs(image.outputs[0]) == 18.0


def test_online_parameters(profile):
    program, _ = _program(profile, "fo-lqr")
    program.set_parameter("pendulum_order", 0.5)
    assert program.parameters()["pendulum_order"] == 0.5
    with pytest.raises(ConfigError):
        program.set_parameter("pendulum_order", 1.5)
    with pytest.raises(ConfigError):
        program.set_parameter("no_such", 1.0)


def _run(profile, name, duration=10.0, tilt=3.0):
    return simulate(profile, name, duration=duration, initial={"pendulum_angle": math.radians(tilt)})


@pytest.mark.parametrize("name", ["lqr", "fo-lqr", "lqr-riccati"])
def test_lqr_and_fo_lqr_balance_for_10_s(profile, name):
    result = _run(profile, name)
    assert result.fault is None
    assert result.t[-1] == pytest.approx(9.999)
    error = np.degrees(result.states["pendulum_angle"])
    assert np.max(np.abs(error[5000:])) < 0.5            # deg, after the release transient
    assert np.max(np.abs(result.applied["voltage"])) <= 18.0


def test_afo_lqr_with_seed_parameters_pinned(profile):
    """What the literal AFO-LQR (e in rad, delta 0.082/0.215) does: orders stay ~0, so D^0 = identity
    removes the rate feedback; the rod does not fall within 10 s but swings in a slow limit cycle of
    several degrees (LQR holds it within a fraction of a degree)."""
    result = _run(profile, "afo-lqr")
    lqr_result = _run(profile, "lqr")
    assert result.fault is None
    assert np.max(np.abs(result.trace["beta"])) < 0.05
    assert np.max(np.abs(result.trace["gamma"])) < 0.01
    error = np.degrees(result.states["pendulum_angle"])
    lqr_error = np.degrees(lqr_result.states["pendulum_angle"])
    assert np.sqrt(np.mean(error ** 2)) > 5 * np.sqrt(np.mean(lqr_error ** 2))
    assert np.max(np.abs(error[5000:])) > 2.0


def test_afo_lqr_with_errors_in_degrees_pinned(profile):
    """e in degrees: the orders switch across the whole [-1, 1]; it balances 10 s, worse than LQR."""
    result = _run(profile, "afo-lqr-deg")
    assert result.fault is None
    assert np.max(result.trace["beta"]) > 0.99 and np.min(result.trace["beta"]) < -0.99
    error = np.degrees(result.states["pendulum_angle"])
    assert np.max(np.abs(error[5000:])) > 1.0


def test_swing_up_from_hanging_catches_and_balances(profile):
    result = simulate(profile, "lqr", duration=8.0, initial={"pendulum_angle": math.pi - 0.01})
    assert result.fault is None
    mode = result.trace["mode"]
    assert mode[0] == folqr.MODE_SWING_UP and mode[-1] == folqr.MODE_BALANCE
    final = math.remainder(result.states["pendulum_angle"][-1], 2 * math.pi)
    assert abs(final) < math.radians(1.0)


def test_fractional_operators_step_through_missed_slots(profile):
    """A 30 ms gap reaches the operators as 30 interpolated samples, not one jump."""
    runs = {}
    for label, pattern in (("regular", [1e-3] * 60), ("gap", [1e-3] * 20 + [30e-3] + [1e-3] * 10)):
        program, image = _program(profile, "fo-lqr", swing_up=False)
        program.start(0.0)
        t = 0.0
        for dt in pattern:
            t += dt
            image.inputs[:] = [0.0, math.pi + math.radians(1.0) * math.sin(20.0 * t)]
            program.scan(t, dt, image)
        runs[label] = image.outputs[0]
    # interpolating the sine linearly across the gap leaves ~0.1 V; one 30 ms jump would give 2 V more
    assert runs["gap"] == pytest.approx(runs["regular"], abs=0.15)
