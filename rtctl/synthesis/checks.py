"""Checks on design results: a Riccati or pole-placement result is used only once it is one.

Solvers fail differently on different platforms and BLAS kernels.  For a
problem with no stabilising solution (an uncontrollable mode at s = 0, say),
scipy's ``solve_continuous_are`` raises "Failed to find a finite solution"
with one OpenBLAS kernel and returns a meaningless matrix with another (older
x86 kernels, the Raspberry Pi's Cortex-A72).  rtctl therefore never relies on
how a solver fails.  It checks three things, the same way everywhere:

1. **The problem** (:func:`check_problem`): the matrices are finite, Q is
   symmetric positive semidefinite and R symmetric positive definite, (A, B) is
   stabilisable and no mode of A on the stability boundary is unobservable
   through Q (both by the PBH rank test).  Under these conditions a unique
   stabilising solution exists, and when they fail none does.
2. **The solution** (:func:`check_riccati`): P is finite, symmetric and
   positive semidefinite, and the equation's residual is small relative to the
   problem's scale (the sum of the norms of its terms).
3. **The closed loop**: every pole of A - B K is strictly stable.

A failed check raises :class:`~rtctl.errors.DesignError`, one line that names
the design and its weights.  :func:`check_placement` does the same for a gain
that claims to place the closed-loop characteristic polynomial.
"""

from __future__ import annotations

import numpy as np

from rtctl.errors import DesignError

#: largest accepted ‖residual‖ / (sum of the norms of the equation's terms)
RESIDUAL_TOLERANCE = 1e-8
#: relative tolerance for symmetry, semidefiniteness and the PBH rank decisions
RANK_TOLERANCE = 1e-9


def describe_weights(Q: np.ndarray, R: np.ndarray) -> str:
    """``Q = diag[...], R = ...`` as the message names the weights (4 significant digits)."""

    def matrix(M: np.ndarray) -> str:
        if M.shape == (1, 1):
            return f"{M[0, 0]:.4g}"
        if np.array_equal(M, np.diag(np.diag(M))):
            return "diag[" + ", ".join(f"{v:.4g}" for v in np.diag(M)) + "]"
        return "[" + "; ".join(", ".join(f"{v:.4g}" for v in row) for row in M) + "]"

    return f"Q = {matrix(Q)}, R = {matrix(R)}"


def _fail(name: str, Q: np.ndarray, R: np.ndarray, what: str) -> DesignError:
    return DesignError(f"{name}, {describe_weights(Q, R)}: {what}")


def _mode(value: complex, scale: float) -> str:
    """An eigenvalue as the message prints it: tiny parts shown as 0, so the text is kernel-independent."""
    re = 0.0 if abs(value.real) <= RANK_TOLERANCE * scale else value.real
    im = 0.0 if abs(value.imag) <= RANK_TOLERANCE * scale else value.imag
    return f"{re:.4g}" if im == 0.0 else f"{re:.4g}{im:+.4g}j"


def _boundary_or_unstable(value: complex, discrete: bool, scale: float) -> bool:
    if discrete:
        return abs(value) >= 1.0 - RANK_TOLERANCE
    return value.real >= -RANK_TOLERANCE * scale


def _on_boundary(value: complex, discrete: bool, scale: float) -> bool:
    if discrete:
        return abs(abs(value) - 1.0) <= RANK_TOLERANCE
    return abs(value.real) <= RANK_TOLERANCE * scale


def _rank_deficient(first: np.ndarray, second: np.ndarray, axis: int) -> bool:
    """PBH test: is ``[first, second]`` (axis 1) or ``[first; second]`` (axis 0) rank deficient?

    Each block is scaled to unit norm first (the rank does not change), so the
    decision does not depend on the units of A, B or Q.
    """
    blocks = [M / max(float(np.linalg.norm(M, 2)), 1e-300) for M in (first, second.astype(complex))]
    s = np.linalg.svd(np.concatenate(blocks, axis=axis), compute_uv=False)
    return bool(s[-1] <= RANK_TOLERANCE * s[0])


def check_problem(name: str, A, B, Q, R, *, discrete: bool = False) -> None:
    """Raise DesignError unless the LQR problem has a unique stabilising Riccati solution."""
    A, B, Q, R = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (A, B, Q, R))
    n, m = B.shape
    if A.shape != (n, n) or Q.shape != (n, n) or R.shape != (m, m):
        raise _fail(name, Q, R, f"expected A {n}x{n}, Q {n}x{n}, R {m}x{m}, found A {A.shape[0]}x{A.shape[1]}, "
                                f"Q {Q.shape[0]}x{Q.shape[1]}, R {R.shape[0]}x{R.shape[1]}")
    for label, M in (("A", A), ("B", B), ("Q", Q), ("R", R)):
        if not np.all(np.isfinite(M)):
            raise _fail(name, Q, R, f"{label} has non-finite entries")
    for label, M, strict in (("Q", Q, False), ("R", R, True)):
        size = max(float(np.max(np.abs(M))), 1e-300)
        if np.max(np.abs(M - M.T)) > RANK_TOLERANCE * size:
            raise _fail(name, Q, R, f"{label} is not symmetric")
        lowest = float(np.min(np.linalg.eigvalsh((M + M.T) / 2.0)))
        if (lowest <= 0.0) if strict else (lowest < -RANK_TOLERANCE * size):
            kind = "positive definite" if strict else "positive semidefinite"
            raise _fail(name, Q, R, f"{label} is not {kind} (eigenvalue {lowest:.4g}); no LQR weight")
    scale = max(float(np.max(np.abs(A))), 1.0)
    variable = "z" if discrete else "s"
    for value in np.linalg.eigvals(A):
        shifted = A - value * np.eye(n)
        if _boundary_or_unstable(value, discrete, scale) and _rank_deficient(shifted, B, axis=1):
            raise _fail(name, Q, R, f"(A, B) is not stabilisable: the mode at {variable} = {_mode(value, scale)} "
                                    "is uncontrollable (PBH test), so no stabilising Riccati solution exists")
        if _on_boundary(value, discrete, scale) and _rank_deficient(shifted, Q, axis=0):
            raise _fail(name, Q, R, f"the mode at {variable} = {_mode(value, scale)} on the stability boundary "
                                    "is not weighted by Q (PBH test), so no stabilising Riccati solution exists")


def riccati_residual(A, B, Q, R, P, *, discrete: bool = False) -> float:
    """‖residual‖ of the CARE (or DARE) at P over the sum of the norms of its terms (Frobenius)."""
    if discrete:
        BtPA = B.T @ P @ A
        terms = (A.T @ P @ A, -P, -BtPA.T @ np.linalg.solve(R + B.T @ P @ B, BtPA), Q)
    else:
        terms = (A.T @ P, P @ A, -P @ B @ np.linalg.solve(R, B.T @ P), Q)
    scale = sum(float(np.linalg.norm(t)) for t in terms)
    return float(np.linalg.norm(sum(terms))) / max(scale, 1e-300)


def riccati_gain(A, B, R, P, *, discrete: bool = False) -> np.ndarray:
    """K of ``u = -K x`` for the Riccati solution P: R⁻¹BᵀP, or (R + BᵀPB)⁻¹BᵀPA."""
    if discrete:
        return np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    return np.linalg.solve(R, B.T @ P)


def check_stable(name: str, Q, R, poles: np.ndarray, *, discrete: bool = False, scale: float = 1.0) -> None:
    """Raise DesignError unless every closed-loop pole is strictly stable."""
    bad = [p for p in poles if _boundary_or_unstable(complex(p), discrete, scale)]
    if bad:
        where = "on or outside the unit circle" if discrete else "with Re >= 0"
        raise _fail(name, np.atleast_2d(Q), np.atleast_2d(R),
                    f"the closed loop A - B K has poles {where}: "
                    + ", ".join(_mode(complex(p), scale) for p in bad))


def check_riccati(name: str, A, B, Q, R, P, *, discrete: bool = False) -> tuple[np.ndarray, np.ndarray, float]:
    """Check a Riccati solution P; return ``(K, closed-loop poles, relative residual)`` or raise DesignError."""
    A, B, Q, R, P = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (A, B, Q, R, P))
    if P.shape != A.shape or not np.all(np.isfinite(P)):
        raise _fail(name, Q, R, "the Riccati solution is not a finite matrix of A's size")
    size = max(float(np.max(np.abs(P))), 1e-300)
    if np.max(np.abs(P - P.T)) > RANK_TOLERANCE * size:
        raise _fail(name, Q, R, "the Riccati solution is not symmetric")
    lowest = float(np.min(np.linalg.eigvalsh((P + P.T) / 2.0)))
    if lowest < -RANK_TOLERANCE * size:
        raise _fail(name, Q, R, f"the Riccati solution is not positive semidefinite (eigenvalue {lowest:.3g})")
    residual = riccati_residual(A, B, Q, R, P, discrete=discrete)
    if not residual <= RESIDUAL_TOLERANCE:
        raise _fail(name, Q, R, f"the Riccati solution fails its check: residual {residual:.1e} of the "
                                f"equation's scale (limit {RESIDUAL_TOLERANCE:.0e})")
    K = riccati_gain(A, B, R, P, discrete=discrete)
    poles = np.sort_complex(np.linalg.eigvals(A - B @ K))   # an order that does not depend on LAPACK
    check_stable(name, Q, R, poles, discrete=discrete, scale=max(float(np.max(np.abs(A))), 1.0))
    return K, poles, residual


def check_placement(name: str, A, B, K, target: np.ndarray, tolerance: float = 1e-8) -> float:
    """Relative mismatch of det(sI - A + BK) against ``target`` (highest power first, leading 1 dropped).

    Raises DesignError when K is not finite or misses the target by more than ``tolerance``.
    """
    A, B, K = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (A, B, K))
    target = np.asarray(target, dtype=float)
    gains = "K = [" + ", ".join(f"{k:.4g}" for k in K.ravel()) + "]"
    if not np.all(np.isfinite(K)):
        raise DesignError(f"{name}, {gains}: the gain is not finite")
    achieved = np.poly(A - B @ K)[1:]
    mismatch = float(np.linalg.norm(achieved - target) / max(float(np.linalg.norm(target)), 1e-300))
    if not mismatch <= tolerance:
        raise DesignError(f"{name}, {gains}: the closed-loop characteristic polynomial misses the target by "
                          f"{mismatch:.1e} (relative, limit {tolerance:.0e})")
    return mismatch
