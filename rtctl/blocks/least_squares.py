"""Recursive least squares of one parameter: ``p = rls.update(phi, y)`` for a model ``y = p · phi``.

The estimate after scan k minimises the weighted squared error of every
pair (φ_i, y_i) seen so far, each pair weighted λ^(k-i) (λ the forgetting
factor, 1 = remember everything), plus a prior p0 of weight w0::

    S_φφ[k] = λ S_φφ[k-1] + φ[k]²          S_φy[k] = λ S_φy[k-1] + φ[k] y[k]       (*F, +F)
    p[k]    = (λ^k w0 p0 + S_φy[k]) / (λ^k w0 + S_φφ[k])                           (/F)

With one parameter this is the textbook RLS recursion (gain
K = Pφ/(λ + φ²P), p += K(y − φp), P = (P − KφP)/λ) started at P = 1/w0,
written as the two running sums a PLC programmer enters as two +F rungs and
a /F: nothing to invert, nothing that can go negative.  ``w0 = 0`` is plain
least squares (p0 until the first φ ≠ 0).  ``excitation`` is S_φφ, the
information the estimate rests on (φ's unit squared): a program judges
from it whether the estimate is trustworthy yet.

Units: φ and y in the model's units, p in y's per φ's.  No retained state:
an estimate restarts from its prior.
"""

from __future__ import annotations

from typing import ClassVar

from rtctl.blocks.block import ANY, Block, Range

_FORGETTING = Range(0.0, 1.0, low_open=True)
_WEIGHT = Range(0.0)


class LeastSquares(Block):
    """One-parameter recursive least squares with forgetting: ``p = rls.update(phi, y)``.

    Parameters
    ----------
    initial
        p0, the estimate before any data (y's unit per φ's).
    forgetting
        λ in (0, 1]: each scan multiplies the weight of the past by λ (1 = none).
    prior_weight
        w0 >= 0: the weight of p0, in φ's unit squared (0 = none).
    name
        Used in messages.
    """

    __slots__ = ("name", "initial", "forgetting", "prior_weight", "estimate", "excitation", "_sum_phi_y",
                 "_prior")
    ranges: ClassVar[dict[str, Range]] = {"initial": ANY, "forgetting": _FORGETTING, "prior_weight": _WEIGHT}

    def __init__(self, initial: float = 0.0, *, forgetting: float = 1.0, prior_weight: float = 0.0,
                 name: str = "") -> None:
        self.name = name or "RLS"
        self.initial = ANY.check(self.name, "initial", initial)
        self.forgetting = _FORGETTING.check(self.name, "forgetting", forgetting)
        self.prior_weight = _WEIGHT.check(self.name, "prior_weight", prior_weight)
        self.reset()

    def reset(self) -> None:
        """Forget every pair: the estimate is p0 again."""
        self.estimate = self.initial
        self.excitation = 0.0
        self._sum_phi_y = 0.0
        self._prior = self.prior_weight

    def update(self, phi: float, y: float) -> float:
        """One pair (φ, y); returns the estimate p."""
        lam = self.forgetting
        self.excitation = excitation = lam * self.excitation + phi * phi
        self._sum_phi_y = total = lam * self._sum_phi_y + phi * y
        self._prior = prior = lam * self._prior
        weight = prior + excitation
        if weight > 0.0:
            self.estimate = (prior * self.initial + total) / weight
        return self.estimate
