"""Discretisation of a continuous linear model for a controller sampled at a fixed period."""

from __future__ import annotations

import numpy as np


def zero_order_hold(A: np.ndarray, B: np.ndarray, period: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold ``(Ad, Bd)`` of ``dx/dt = A x + B u`` sampled every ``period`` s.

    By the matrix exponential of ``[[A, B], [0, 0]] period`` (Van Loan), so
    a singular ``A`` (an integrator, a cart's position) needs no inverse.
    """
    import scipy.linalg

    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    E = scipy.linalg.expm(M * period)
    return E[:n, :n], E[:n, n:]
