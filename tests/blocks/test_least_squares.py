"""LeastSquares (one-parameter recursive least squares) against its definition: the weighted batch solution."""

import math
import random

import numpy as np
import pytest

from rtctl.blocks import LeastSquares
from rtctl.errors import ConfigError


def batch(phi, y, forgetting, prior, weight):
    """argmin_p  λ^k w0 (p - p0)² + Σ λ^(k-i) (y_i - p φ_i)²: the definition, solved in one go."""
    k = len(phi)
    w = forgetting ** np.arange(k - 1, -1, -1)
    return (forgetting ** k * weight * prior + np.sum(w * phi * y)) / (forgetting ** k * weight + np.sum(w * phi * phi))


@pytest.mark.parametrize("forgetting, weight", [(1.0, 0.0), (1.0, 5.0), (0.98, 2.0), (0.9, 0.0)])
def test_every_estimate_is_the_weighted_least_squares_of_the_pairs_so_far(forgetting, weight):
    rng = random.Random(3)
    rls = LeastSquares(4.0, forgetting=forgetting, prior_weight=weight)
    phi, y = [], []
    for _ in range(300):
        phi.append(rng.uniform(-1.0, 1.0))
        y.append(7.0 * phi[-1] + rng.gauss(0.0, 0.3))
        p = rls.update(phi[-1], y[-1])
        assert p == pytest.approx(batch(np.array(phi), np.array(y), forgetting, 4.0, weight), rel=1e-9, abs=1e-12)
    assert rls.excitation == pytest.approx(sum(forgetting ** (len(phi) - 1 - i) * v * v for i, v in enumerate(phi)))


def test_the_prior_until_the_regressor_moves_and_the_exact_parameter_from_clean_pairs():
    rls = LeastSquares(58.9)
    assert rls.estimate == 58.9 and rls.update(0.0, 3.0) == 58.9 and rls.excitation == 0.0
    for k in range(50):
        phi = math.sin(0.1 * k)
        p = rls.update(phi, 73.6 * phi)
    assert p == pytest.approx(73.6, rel=1e-12)
    rls.reset()
    assert (rls.estimate, rls.excitation) == (58.9, 0.0)


@pytest.mark.parametrize("name, value", [("forgetting", 0.0), ("forgetting", 1.5), ("prior_weight", -1.0),
                                         ("initial", math.nan)])
def test_out_of_range_parameters_are_refused_before_anything_changes(name, value):
    rls = LeastSquares(2.0, forgetting=0.99)
    with pytest.raises(ConfigError, match=f"RLS: {name} expected"):
        rls.set_parameter(name, value)
    assert rls.parameters() == {"initial": 2.0, "forgetting": 0.99, "prior_weight": 0.0}
    with pytest.raises(ConfigError, match=name):
        LeastSquares(**{name: value})
