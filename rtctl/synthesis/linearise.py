"""Numerical linearisation of a plant model by central differences.

Used by the tests to check each model's analytic ``linear_model()`` and by
design code that needs the Jacobian about another operating point.  Not for
the scan path.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rtctl.plant.model import PlantModel

#: relative step; the central-difference error is O(h^2), rounding O(eps / h)
RELATIVE_STEP = 1e-5


def jacobian(model: PlantModel, x0: Sequence[float], u0: Sequence[float],
             t: float = 0.0, step: float = RELATIVE_STEP) -> tuple[np.ndarray, np.ndarray]:
    """Jacobians ``A = df/dx`` and ``B = df/du`` of ``model.derivatives`` at ``(x0, u0)``.

    Parameters
    ----------
    model
        The plant; only ``derivatives(t, x, u)`` is called (no end stops).
    x0, u0
        Operating point, in the model's state and input order (SI).
    t
        Time passed to ``derivatives``, s.
    step
        Perturbation of each coordinate, relative to ``max(1, |value|)``.

    Returns
    -------
    A : (n, n) ndarray
        State Jacobian, in ``model.state_names`` order.
    B : (n, m) ndarray
        Input Jacobian, one column per entry of ``model.input_names``.
    """
    x0 = [float(v) for v in x0]
    u0 = [float(v) for v in u0]
    n, m = len(x0), len(u0)
    A = np.empty((n, n))
    B = np.empty((n, m))
    for j in range(n):
        h = step * max(1.0, abs(x0[j]))
        xp, xm = list(x0), list(x0)
        xp[j] += h
        xm[j] -= h
        A[:, j] = (np.asarray(model.derivatives(t, xp, u0)) - np.asarray(model.derivatives(t, xm, u0))) / (2 * h)
    for j in range(m):
        h = step * max(1.0, abs(u0[j]))
        up, um = list(u0), list(u0)
        up[j] += h
        um[j] -= h
        B[:, j] = (np.asarray(model.derivatives(t, x0, up)) - np.asarray(model.derivatives(t, x0, um))) / (2 * h)
    return A, B
