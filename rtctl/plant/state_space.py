"""The generic ``state-space`` plant: A, B, C, D with named states, inputs and outputs.

Continuous time (``sample_period`` none)::

    dx/dt = A x + B u        y = C x + D u

integrated by the same RK4 as every plant, or discrete time with sample period T::

    x[k+1] = A x[k] + B u[k]   at t = (k+1) T, held between samples;   y = C x + D u

``u[k]`` is the input sampled at ``k T`` (the one applied from that instant on),
held to the next sample, as a sample-and-hold in front of the model does.  Every matrix is a list of
rows; ``d`` may be left out (zeros).  Shapes are checked at load::

    plant:
      model: state-space
      params:
        states: [position, velocity]
        inputs: [force]
        outputs: [position]
        a: [[0, 1], [0, -0.5]]
        b: [[0], [2]]
        c: [[1, 0]]
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from rtctl.errors import FieldError
from rtctl.plant.model import PlantModel
from rtctl.profile.fields import option, quantity

Matrix = tuple[tuple[float, ...], ...]


def check_names(key: str, names: Sequence[str], what: str) -> None:
    """Refuse an empty or repeated name in a list of plant names."""
    for i, name in enumerate(names):
        if not name.strip():
            raise FieldError((key, i), f"the name of a {what}", "<an empty name>")
        if name in names[:i]:
            raise FieldError((key, i), f"unique {what} names", f"<{name!r} twice>")


def check_shape(key: str, matrix: Matrix, rows: int, columns: int, meaning: str) -> None:
    """Refuse a matrix that is not ``rows`` x ``columns`` (``meaning`` says what they count)."""
    found_rows = len(matrix)
    widths = {len(row) for row in matrix}
    if len(widths) > 1:
        i = next(i for i, row in enumerate(matrix) if len(row) != len(matrix[0]))
        raise FieldError((key,), f"a {rows}x{columns} matrix ({meaning})",
                         f"<ragged rows: row 0 has {len(matrix[0])} values, row {i} has {len(matrix[i])}>")
    found_columns = widths.pop() if widths else columns
    if found_rows != rows or found_columns != columns:
        raise FieldError((key,), f"a {rows}x{columns} matrix ({meaning})", f"<{found_rows}x{found_columns}>")


@dataclass(frozen=True, kw_only=True)
class Params:
    """A linear plant in state-space form (SI; each matrix a list of rows)."""

    states: tuple[str, ...] = option(doc="state names (what plant.initial sets)")
    inputs: tuple[str, ...] = option(doc="input names (what io.outputs drive)")
    outputs: tuple[str, ...] = option(doc="measured signal names (what io.inputs read)")
    a: Matrix = option(doc="state matrix, states x states")
    b: Matrix = option(doc="input matrix, states x inputs")
    c: Matrix = option(doc="output matrix, outputs x states")
    d: Matrix | None = option(None, doc="feedthrough matrix, outputs x inputs; none = zeros")
    sample_period: float | None = quantity("s", None, minimum=0.0, exclusive_minimum=True,
                                           doc="none: continuous time; else the discrete model's sample period")

    def __post_init__(self) -> None:
        check_names("states", self.states, "state")
        check_names("inputs", self.inputs, "input")
        check_names("outputs", self.outputs, "measured signal")
        n, m, p = len(self.states), len(self.inputs), len(self.outputs)
        check_shape("a", self.a, n, n, f"{n} states x {n} states")
        check_shape("b", self.b, n, m, f"{n} states x {m} inputs")
        check_shape("c", self.c, p, n, f"{p} outputs x {n} states")
        if self.d is not None:
            check_shape("d", self.d, p, m, f"{p} outputs x {m} inputs")


def _affine(a: Matrix, b: Matrix) -> Callable[[Sequence[float], Sequence[float]], list[float]]:
    """``f(x, u) = A x + B u`` as one compiled list expression of its nonzero terms.

    Built once at construction from the coefficients alone (floats written with
    ``repr``, exact; indices), so a step costs what a hand-written model's does,
    not a loop over matrix rows.
    """
    rows = []
    for row_a, row_b in zip(a, b):
        terms = [f"{float(v)!r} * x[{j}]" for j, v in enumerate(row_a) if v != 0.0]
        terms += [f"{float(v)!r} * u[{j}]" for j, v in enumerate(row_b) if v != 0.0]
        rows.append(" + ".join(terms) or "0.0")
    return eval(f"lambda x, u: [{', '.join(rows)}]", {"__builtins__": {}})  # noqa: S307 (numbers only)


class StateSpace(PlantModel):
    """``state-space``: a linear plant given by its A, B, C, D matrices, continuous or discrete."""

    model = "state-space"
    Params = Params

    def __init__(self, params: Params) -> None:
        self.params = params
        self.state_names = tuple(params.states)
        self.input_names = tuple(params.inputs)
        self.output_names = tuple(params.outputs)
        d = params.d if params.d is not None else tuple((0.0,) * len(params.inputs) for _ in params.outputs)
        self._next = _affine(params.a, params.b)       # A x + B u: dx/dt, or x[k+1]
        self._output = _affine(params.c, d)            # C x + D u
        self.sample_period = params.sample_period
        self.sampled = params.sample_period is not None
        #: u[k], latched in the first integration step after the sample instant k T
        self._latched: list[float] | None = None
        self._t = 0.0
        self._zero = (0.0,) * len(self.state_names)

    def derivatives(self, t: float, x: Sequence[float], u: Sequence[float]) -> list[float]:
        if self.sampled:
            return list(self._zero)
        return self._next(x, u)

    def after_step(self, t0: float, t1: float, x: list[float], u: Sequence[float]) -> list[float]:
        """x[k+1] = A x[k] + B u[k] at every sample instant (k+1) T in (t0, t1]; u[k] latched after k T."""
        if t0 < self._t - 1e-12:   # integrated again from an earlier time: a new run
            self._latched = None
        self._t = t1
        if self._latched is None:
            self._latched = list(u)
        period = self.sample_period
        for _ in range(math.floor(t1 / period + 1e-9) - math.floor(t0 / period + 1e-9)):
            x = self._next(x, self._latched)
            self._latched = list(u)
        return x

    def measure(self, x: Sequence[float], u: Sequence[float]) -> list[float]:
        return self._output(x, u)

    def linear_model(self) -> tuple[np.ndarray, np.ndarray]:
        """The exact (A, B) for design; a discrete model's are its (Ad, Bd) at ``sample_period``."""
        n, m = len(self.state_names), len(self.input_names)
        return (np.array(self.params.a, dtype=float).reshape(n, n),
                np.array(self.params.b, dtype=float).reshape(n, m))

    def output_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """(C, D) of the measured signals."""
        p, n, m = len(self.output_names), len(self.state_names), len(self.input_names)
        d = self.params.d if self.params.d is not None else ((0.0,) * m,) * p
        return (np.array(self.params.c, dtype=float).reshape(p, n), np.array(d, dtype=float).reshape(p, m))

    def describe(self) -> dict[str, Any]:
        return {**super().describe(), "sample_period": self.sample_period}
