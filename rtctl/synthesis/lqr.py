"""Continuous and discrete LQR by the algebraic Riccati equation (scipy), checked.

``K = R^-1 B^T P`` with ``A^T P + P A - P B R^-1 B^T P + Q = 0`` (continuous),
``K = (R + B^T P B)^-1 B^T P A`` with
``A^T P A - P - A^T P B (R + B^T P B)^-1 B^T P A + Q = 0`` (discrete); the
control law is ``u = -K x``.  The problem is checked before scipy is called and
the solution after (:mod:`rtctl.synthesis.checks`), so a design either returns a
stabilising gain or raises one :class:`~rtctl.errors.DesignError`, whatever the
platform and BLAS kernel.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from rtctl.errors import DesignError
from rtctl.synthesis.checks import check_problem, check_riccati, describe_weights


@dataclass(frozen=True)
class LqrDesign:
    """A solved and checked LQR problem: gain, Riccati solution, closed-loop poles, relative residual."""

    K: np.ndarray
    P: np.ndarray
    poles: np.ndarray
    residual: float


def controllability_rank(A: np.ndarray, B: np.ndarray) -> int:
    """Rank of [B, AB, ..., A^(n-1) B]."""
    n = A.shape[0]
    blocks = [B]
    for _ in range(n - 1):
        blocks.append(A @ blocks[-1])
    return int(np.linalg.matrix_rank(np.hstack(blocks)))


def _solve(A, B, Q, R, name: str, discrete: bool) -> LqrDesign:
    A, B, Q, R = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (A, B, Q, R))
    check_problem(name, A, B, Q, R, discrete=discrete)
    solver = scipy.linalg.solve_discrete_are if discrete else scipy.linalg.solve_continuous_are
    try:
        P = solver(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DesignError(f"{name}, {describe_weights(Q, R)}: the Riccati solver found no solution although "
                          f"the problem has one (ill-conditioned; scipy: {exc})") from None
    K, poles, residual = check_riccati(name, A, B, Q, R, P, discrete=discrete)
    return LqrDesign(K=K, P=P, poles=poles, residual=residual)


def lqr(A, B, Q, R, name: str = "LQR") -> LqrDesign:
    """Continuous-time LQR for ``dx/dt = A x + B u``; ``name`` labels a DesignError."""
    return _solve(A, B, Q, R, name, discrete=False)


def dlqr(A, B, Q, R, name: str = "discrete LQR") -> LqrDesign:
    """Discrete-time LQR for ``x[k+1] = A x[k] + B u[k]``; poles are z-plane; ``name`` labels a DesignError."""
    return _solve(A, B, Q, R, name, discrete=True)


def closed_loop_poles(A, B, K) -> np.ndarray:
    """Eigenvalues of A - B K, sorted by real then imaginary part (LAPACK's order differs by platform)."""
    A, B, K = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (A, B, K))
    return np.sort_complex(np.linalg.eigvals(A - B @ K))
