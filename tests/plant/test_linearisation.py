"""Linearisations about upright: seed 002 eqs. (5)-(9), seed 000 eq. (20), seed 001 derived."""

from __future__ import annotations

import numpy as np
import pytest

from rtctl.machines.cp1h_cart.servo_cart_pole import ServoCartPole
from rtctl.machines.gobilda_cart.motor_cart_pole import MotorCartPole
from rtctl.machines.quanser_rip.rotary_pendulum import RotaryPendulum
from rtctl.synthesis.linearise import jacobian
from rtctl.synthesis.lqr import closed_loop_poles, controllability_rank

UPRIGHT = [0.0, 0.0, 0.0, 0.0]


def _close(actual, expected, rtol=1e-6):
    """Entry-wise relative agreement; exact zeros must be zero to rounding of the largest entry."""
    actual, expected = np.asarray(actual, float), np.asarray(expected, float)
    atol = 1e-9 * np.max(np.abs(expected))
    np.testing.assert_allclose(actual, expected, rtol=rtol, atol=atol)


# ---------------------------------------------------------------- seed 002

def _seed002_matrices(Mp=0.027):
    """Eq. (9) with a1..a4, b1, b2 as printed, Table I values."""
    Rm, Kt, Km, Je, r, lp, Jp, g = 3.30, 0.028, 0.028, 1.23e-4, 0.083, 0.153, 1.1e-4, 9.81
    W = Je * Jp + Mp * r ** 2 * Jp + Mp * lp ** 2 * Je
    a1 = r * Mp ** 2 * lp ** 2 * g / W
    a2 = -Kt * Km * (Jp + Mp * lp ** 2) / (W * Rm)
    a3 = Mp * lp * g * (Je + Mp * r ** 2) / W
    a4 = -r * Mp * lp * Kt * Km / (W * Rm)
    b1 = Kt * (Jp + Mp * lp ** 2) / (W * Rm)
    b2 = r * Mp * lp * Kt / (W * Rm)
    A = np.array([[0, 0, 1, 0], [0, 0, 0, 1], [0, a1, a2, 0], [0, a3, a4, 0]], float)
    B = np.array([[0], [0], [b1], [b2]], float)
    return A, B


def test_rotary_linear_model_is_seed002_eq9():
    A, B = RotaryPendulum().linear_model()
    A_seed, B_seed = _seed002_matrices()
    _close(A, A_seed)
    _close(B, B_seed)
    # the printed signs: a1, a3, b1, b2 > 0; a2, a4 < 0
    assert A[2, 1] > 0 and A[3, 1] > 0 and A[2, 2] < 0 and A[3, 2] < 0
    assert B[2, 0] > 0 and B[3, 0] > 0


def test_rotary_nonlinear_jacobian_is_seed002_eq9():
    A, B = jacobian(RotaryPendulum(), UPRIGHT, [0.0])
    A_seed, B_seed = _seed002_matrices()
    _close(A, A_seed)
    _close(B, B_seed)


def test_rotary_linearisation_follows_a_pendulum_mass_change():
    model = RotaryPendulum()
    model.set_parameter("pendulum_mass", 0.027 + 0.1)  # seed 002 experiment 5
    A_seed, B_seed = _seed002_matrices(Mp=0.127)
    _close(model.linear_model()[0], A_seed)
    _close(jacobian(model, UPRIGHT, [0.0])[0], A_seed)
    _close(jacobian(model, UPRIGHT, [0.0])[1], B_seed)


def test_rotary_damping_enters_linear_model_like_the_jacobian():
    model = RotaryPendulum(RotaryPendulum.Params(arm_damping=2e-4, pendulum_damping=5e-5))
    A, B = model.linear_model()
    Aj, Bj = jacobian(model, UPRIGHT, [0.0])
    _close(A, Aj)
    _close(B, Bj)


# ---------------------------------------------------------------- seed 000

def test_servo_force_linearisation_is_seed000_eq20_for_a_point_mass():
    M, m, l, gamma, g = 0.450, 0.156, 0.125, 0.1, 9.81
    model = ServoCartPole(ServoCartPole.Params(pendulum_inertia=0.0, pendulum_com_distance=l))
    A, B = model.force_linear_model()
    # eqs. (18)-(19) in the state order x, θ, ẋ, θ̇
    A20 = np.array([[0, 0, 1, 0],
                    [0, 0, 0, 1],
                    [0, -m * g / M, -gamma / M, 0],
                    [0, (M + m) * g / (M * l), gamma / (M * l), 0]], float)
    B20 = np.array([[0], [0], [1 / M], [-1 / (M * l)]], float)
    np.testing.assert_allclose(A, A20, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(B, B20, rtol=1e-12, atol=1e-12)
    # and the nonlinear eqs. (17a)-(17b) agree with it
    force_plant = _ForceInput(model)
    Aj, Bj = jacobian(force_plant, UPRIGHT, [0.0])
    _close(Aj, A20)
    _close(Bj, B20)


class _ForceInput:
    """The servo cart's mechanics with the cart force (N) as the one input."""

    def __init__(self, model):
        self.model = model

    def derivatives(self, t, x, u):
        return self.model.cart_pole_derivatives(x, u[0])


def test_servo_force_linearisation_with_rod_inertia_matches_jacobian():
    model = ServoCartPole(ServoCartPole.Params(pivot_damping=1e-3))
    A, B = model.force_linear_model()
    Aj, Bj = jacobian(_ForceInput(model), UPRIGHT, [0.0])
    _close(A, Aj)
    _close(B, Bj)


def test_servo_pulse_linearisation_matches_jacobian_of_the_drive_model():
    model = ServoCartPole()
    A, B = model.linear_model()
    Aj, Bj = jacobian(model, UPRIGHT, [0.0, 0.0])
    _close(A, Aj)
    _close(B[:, 0], Bj[:, 0])
    np.testing.assert_array_equal(Bj[:, 1], 0.0)  # direction bit does nothing at zero frequency
    assert controllability_rank(A, B) == 4
    # the drive makes the cart a first-order follower: ẍ ≈ (v_cmd − ẋ) / τ
    p = model.params
    assert B[2, 0] * p.drive_time_constant == pytest.approx(
        p.travel_per_rev / p.pulses_per_rev * (p.cart_mass + model.effective_pendulum_mass)
        * model.force_linear_model()[1][2, 0], rel=1e-12)


def test_servo_direction_bit_reverses_the_commanded_speed():
    model = ServoCartPole()
    forward = model.derivatives(0.0, UPRIGHT, [1000.0, 0.0])
    backward = model.derivatives(0.0, UPRIGHT, [1000.0, 1.0])
    assert forward[2] > 0
    np.testing.assert_allclose(backward, [-v for v in forward], atol=1e-15)


# ---------------------------------------------------------------- seed 001

def test_motor_cart_linear_model_matches_jacobian_and_is_controllable():
    model = MotorCartPole()
    A, B = model.linear_model()
    Aj, Bj = jacobian(model, UPRIGHT, [0.0])
    _close(A, Aj)
    _close(B, Bj)
    assert controllability_rank(A, B) == 4
    poles = np.sort(np.linalg.eigvals(A).real)
    # one unstable pole (the pendulum), one integrator (cart position)
    assert np.sum(poles > 1e-9) == 1
    assert np.min(np.abs(poles)) < 1e-9


def test_motor_cart_entries_in_closed_form():
    M, m, l, Kv, Kt, Ir, Nr, Rw, rm, g = 0.5, 0.3, 0.3, 0.0186, 0.0135, 7e-6, 26.9, 1.3, 0.006, 9.81
    Mp = M + Ir * Nr ** 2 / rm ** 2
    c = Kt * Kv * Nr ** 2 / (Rw * rm ** 2)
    b = Kt * Nr / (Rw * rm)
    A, B = MotorCartPole().linear_model()
    assert A[2, 1] == pytest.approx(m * g / Mp, rel=1e-12)
    assert A[2, 2] == pytest.approx(-c / Mp, rel=1e-12)
    assert A[3, 1] == pytest.approx(g * (Mp + m) / (l * Mp), rel=1e-12)
    assert A[3, 2] == pytest.approx(-c / (l * Mp), rel=1e-12)
    assert B[2, 0] == pytest.approx(b / Mp, rel=1e-12)
    assert B[3, 0] == pytest.approx(b / (l * Mp), rel=1e-12)


def _printed_appendix():
    """Seed 001 eqs. (32)-(39) read literally (r_r = r_m, N_T = N_r, I_T = I_r), Table III values."""
    M, m, l, Kv, Kt, Ir, Nr, Rw, rr, g = 0.5, 0.3, 0.3, 0.0186, 0.0135, 7e-6, 26.9, 1.3, 0.006, 9.81
    den = Ir * m * Nr ** 2 * rr ** 2 + M
    A = np.zeros((4, 4))
    A[0, 2] = A[1, 3] = 1.0
    A[2, 1] = (Rw * g * m - Rw * l * m) / (Rw * den)
    A[2, 2] = -Kt * Kv * Nr ** 2 * m / (Rw * den)
    A[3, 1] = (Ir * Rw * l * m * Nr ** 2 * rr ** 2 + M * Rw * g + Rw * g * m - Rw * l * m) / (Rw * l * den)
    A[3, 2] = -(Kt * Kv * Nr ** 2 * m + Kt * Kv * M * Nr ** 2) / (Rw * l * den)
    B = np.array([[0.0], [0.0], [Kt * Nr * m / (Rw * den)], [(Kt * M * Nr + Kt * Nr * m) / (Rw * l * den)]])
    return A, B


def test_motor_cart_differs_from_the_garbled_appendix_as_documented():
    A, B = MotorCartPole().linear_model()
    Ap, Bp = _printed_appendix()
    # the values in the module docstring's table
    np.testing.assert_allclose([Ap[2, 1], Ap[2, 2], Ap[3, 1], Ap[3, 2], Bp[2, 0], Bp[3, 0]],
                               [5.706, -0.08386, 51.72, -0.7454, 0.1676, 1.490], rtol=1e-3)
    np.testing.assert_allclose([A[2, 1], A[2, 2], A[3, 1], A[3, 2], B[2, 0], B[3, 0]],
                               [0.02084, -27.50, 32.77, -91.65, 0.3297, 1.099], rtol=1e-3)
    # the printed denominator drops the 140.7 kg of reflected rotor inertia eq. (30) adds
    assert MotorCartPole().reflected_inertia == pytest.approx(140.70, rel=1e-4)
    assert Ap[2, 2] / A[2, 2] < 0.01


def test_seed001_printed_gain_on_the_derived_model():
    """Eq. (19)'s K_LQR stabilises the literal appendix model but not the derived one (u = −K x)."""
    K = np.array([[-31.6228, 113.3629, -240.1784, 33.5693]])
    A, B = MotorCartPole().linear_model()
    Ap, Bp = _printed_appendix()
    assert np.all(closed_loop_poles(Ap, Bp, K).real < 0)
    assert np.any(closed_loop_poles(A, B, K).real > 0)
    assert np.any(closed_loop_poles(A, B, -K).real > 0)
