"""rtctl's checks on Riccati and pole-placement results, fed known-bad problems and solutions.

These tests never depend on how a solver fails (that differs by BLAS kernel:
scipy raises on one and returns a meaningless matrix on another); they give
the checker the bad result directly.
"""

import numpy as np
import pytest
import scipy.linalg

from rtctl.errors import ConfigError, DesignError
from rtctl.machines.cp1h_cart import design_model as seed000
from rtctl.profile.loader import load_profile
from rtctl.synthesis import checks
from rtctl.synthesis.lqr import dlqr, lqr

# a controllable cart-pole-like system
A = np.array([[0.0, 1.0, 0.0, 0.0], [0.0, -1.0, -3.0, 0.0], [0.0, 0.0, 0.0, 1.0], [0.0, 2.0, 40.0, 0.0]])
B = np.array([[0.0], [1.0], [0.0], [-2.0]])
Q = np.diag([1.0, 0.0, 10.0, 0.0])
R = np.array([[0.5]])


@pytest.fixture(scope="module")
def cp1h_error_model():
    return seed000.error_model(seed000.coefficients(load_profile("cp1h-cart")))


def test_a_good_solution_passes_every_check():
    design = lqr(A, B, Q, R)
    assert design.residual < 1e-12 and np.all(design.poles.real < 0)
    K, poles, residual = checks.check_riccati("x", A, B, Q, R, scipy.linalg.solve_continuous_are(A, B, Q, R))
    assert K == pytest.approx(design.K)


def test_the_uncontrollable_mode_at_zero_is_refused_before_any_solver_runs(cp1h_error_model):
    A5, B5 = cp1h_error_model
    with pytest.raises(DesignError) as info:
        checks.check_problem("full 5-state LQR", A5, B5, np.diag([1.0, 1, 100, 100, 1]), [[1.0]])
    assert str(info.value) == ("full 5-state LQR, Q = diag[1, 1, 100, 100, 1], R = 1: (A, B) is not stabilisable: "
                               "the mode at s = 0 is uncontrollable (PBH test), so no stabilising Riccati "
                               "solution exists")
    assert isinstance(info.value, ConfigError) and info.value.exit_code == 2


def test_the_meaningless_gain_some_kernels_return_fails_the_residual_check(cp1h_error_model):
    # what solve_continuous_are returns for this problem on Cortex-A72 / old x86 kernels: a P whose
    # residual is of the order of the equation itself (here: the subspace solution padded, and identity)
    A5, B5 = cp1h_error_model
    Q5, R5 = np.diag([1.0, 1, 100, 100, 1]), np.array([[1.0]])
    sub = seed000.riccati_controllable(A5, B5, Q5, R5)
    T = scipy.linalg.null_space(sub["w"][None, :])
    reduced = lqr(T.T @ A5 @ T, T.T @ B5, T.T @ Q5 @ T, R5)
    for P in (T @ reduced.P @ T.T, np.eye(5)):
        with pytest.raises(DesignError, match=r"full 5-state LQR, Q = diag\[1, 1, 100, 100, 1\], R = 1: the Riccati "
                                              r"solution fails its check: residual .* of the equation's scale"):
            checks.check_riccati("full 5-state LQR", A5, B5, Q5, R5, P)


@pytest.mark.parametrize("P, what", [
    (np.full((4, 4), np.nan), "not a finite matrix"),
    (np.triu(np.ones((4, 4))), "not symmetric"),
    (-np.eye(4), "not positive semidefinite"),
])
def test_malformed_solutions_are_refused(P, what):
    with pytest.raises(DesignError, match=what):
        checks.check_riccati("x", A, B, Q, R, P)


def test_an_exact_but_destabilising_solution_is_refused():
    # dx/dt = x + u, q = 0: P = 0 solves the CARE exactly and is PSD, but leaves the pole at s = +1
    with pytest.raises(DesignError, match=r"closed loop A - B K has poles with Re >= 0: 1"):
        checks.check_riccati("scalar", [[1.0]], [[1.0]], [[0.0]], [[1.0]], [[0.0]])
    # the same in discrete time: x[k+1] = 2 x + u, P = 0
    with pytest.raises(DesignError, match="on or outside the unit circle: 2"):
        checks.check_riccati("scalar", [[2.0]], [[1.0]], [[0.0]], [[1.0]], [[0.0]], discrete=True)


@pytest.mark.parametrize("Qw, Rw, what", [
    (np.diag([1.0, -1.0, 1.0, 1.0]), [[1.0]], "Q is not positive semidefinite"),
    (np.diag([1.0, 1.0, 1.0, 1.0]), [[0.0]], "R is not positive definite"),
    (np.diag([1.0, 1.0, np.inf, 1.0]), [[1.0]], "Q has non-finite entries"),
    (np.eye(3), [[1.0]], "expected A 4x4, Q 4x4"),
])
def test_weights_that_are_no_lqr_weights_are_refused(Qw, Rw, what):
    with pytest.raises(DesignError, match=what):
        lqr(A, B, Qw, Rw, name="test design")


def test_an_unweighted_mode_on_the_boundary_is_refused():
    # an undamped oscillator that Q does not see: the Hamiltonian has imaginary eigenvalues
    Ao = np.array([[0.0, 1.0], [-4.0, 0.0]])
    with pytest.raises(DesignError, match=r"mode at s = 0\+2j on the stability boundary is not weighted by Q"):
        lqr(Ao, [[0.0], [1.0]], np.zeros((2, 2)), [[1.0]], name="oscillator")


def test_discrete_lqr_is_checked_too():
    Ad = scipy.linalg.expm(A * 0.01)
    design = dlqr(Ad, Ad @ B * 0.01, Q, R)
    assert np.all(np.abs(design.poles) < 1) and design.residual < 1e-10
    with pytest.raises(DesignError, match=r"mode at z = 1 is uncontrollable"):
        dlqr(np.eye(2), [[1.0], [0.0]], np.eye(2), [[1.0]], name="two integrators, one actuated")


def test_pole_placement_is_checked(cp1h_error_model):
    A5, B5 = cp1h_error_model
    target = seed000.desired_polynomial(0.5, 4.0)[1:]
    K = seed000.algebraic_method(A5, B5, 0.1, 0.5, 4.0, seed000.SEED_P)["K"]
    assert checks.check_placement("placement", A5, B5, K[None, :], target) < 1e-8
    with pytest.raises(DesignError, match=r"placement, K = \[.*\]: the closed-loop characteristic polynomial misses"):
        checks.check_placement("placement", A5, B5, 1.01 * K[None, :], target)
    with pytest.raises(DesignError, match="not finite"):
        checks.check_placement("placement", A5, B5, np.full((1, 5), np.nan), target)
