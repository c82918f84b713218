"""The generic ``transfer-function`` plant: one rational transfer function per input-output path.

Each path is ``numerator / denominator`` in descending powers of s (proper:
the numerator's degree at most the denominator's).  Each output is the sum of
its paths.  A path of order n is realised in controllable canonical form with
the denominator made monic, ``s^n + a1 s^(n-1) + ... + an``::

    dx1/dt = x2, ..., dx(n-1)/dt = xn,   dxn/dt = -an x1 - ... - a1 xn + u
    y = (bn - an b0) x1 + ... + (b1 - a1 b0) xn + b0 u

its states named ``NAME.x1`` ... ``NAME.xn`` after the path (``NAME`` defaults to
``INPUT_to_OUTPUT``); x1 is the path's output divided by the low-frequency
numerator, so for a numerator without zeros ``x1 = y / bn`` and ``xk`` its
(k-1)-th derivative.  The whole plant is the block-diagonal state space of its
paths and runs as :class:`~rtctl.plant.state_space.StateSpace`::

    plant:
      model: transfer-function
      params:
        inputs: [voltage]
        outputs: [speed]
        paths:
          - {input: voltage, output: speed, numerator: [20], denominator: [0.5, 1]}
"""

from __future__ import annotations

from dataclasses import dataclass

from rtctl.errors import FieldError
from rtctl.plant.state_space import Params as StateSpaceParams
from rtctl.plant.state_space import StateSpace, check_names
from rtctl.profile.fields import option


@dataclass(frozen=True, kw_only=True)
class Path:
    """One input-output transfer function, coefficients in descending powers of s."""

    input: str = option(doc="an input of the plant")
    output: str = option(doc="a measured signal of the plant")
    numerator: tuple[float, ...] = option(doc="numerator coefficients, highest power of s first")
    denominator: tuple[float, ...] = option(doc="denominator coefficients, highest power of s first")
    name: str | None = option(None, doc="names the path's states NAME.x1 ...; default INPUT_to_OUTPUT")

    @property
    def label(self) -> str:
        return self.name or f"{self.input}_to_{self.output}"


def _strip(coefficients: tuple[float, ...]) -> tuple[float, ...]:
    index = next((i for i, c in enumerate(coefficients) if c != 0.0), len(coefficients))
    return tuple(float(c) for c in coefficients[index:])


@dataclass(frozen=True, kw_only=True)
class Params:
    """Inputs, measured signals and the paths between them."""

    inputs: tuple[str, ...] = option(doc="input names (what io.outputs drive)")
    outputs: tuple[str, ...] = option(doc="measured signal names (what io.inputs read)")
    paths: tuple[Path, ...] = option(doc="one transfer function per input-output pair; an output sums its paths")

    def __post_init__(self) -> None:
        check_names("inputs", self.inputs, "input")
        check_names("outputs", self.outputs, "measured signal")
        labels: list[str] = []
        for i, path in enumerate(self.paths):
            if path.input not in self.inputs:
                raise FieldError(("paths", i, "input"), f"one of the inputs ({', '.join(self.inputs)})",
                                 path.input)
            if path.output not in self.outputs:
                raise FieldError(("paths", i, "output"), f"one of the outputs ({', '.join(self.outputs)})",
                                 path.output)
            if path.label in labels:
                raise FieldError(("paths", i), "each path once (or a distinct name)", f"<a second {path.label!r}>")
            labels.append(path.label)
            denominator, numerator = _strip(path.denominator), _strip(path.numerator)
            if not denominator:
                raise FieldError(("paths", i, "denominator"), "a nonzero denominator", "<all zeros>")
            if len(numerator) > len(denominator):
                raise FieldError(("paths", i, "numerator"),
                                 f"a proper transfer function (numerator degree <= {len(denominator) - 1})",
                                 f"<degree {len(numerator) - 1}>")
        for output in self.outputs:
            if not any(path.output == output for path in self.paths):
                raise FieldError(("outputs",), "outputs that a path drives", f"<no path to {output!r}>")


def realise(params: Params) -> StateSpaceParams:
    """The block-diagonal controllable canonical realisation of every path."""
    states: list[str] = []
    blocks: list[tuple[list[list[float]], list[float], float, int, int]] = []
    for path in params.paths:
        den, num = _strip(path.denominator), _strip(path.numerator)
        n = len(den) - 1
        a = [c / den[0] for c in den[1:]]
        b = [0.0] * (n + 1 - len(num)) + [c / den[0] for c in num]
        matrix = [[1.0 if j == i + 1 else 0.0 for j in range(n)] for i in range(n - 1)]
        if n:
            matrix.append([-a[n - 1 - j] for j in range(n)])
        row = [b[n - j] - a[n - 1 - j] * b[0] for j in range(n)]
        blocks.append((matrix, row, b[0], params.inputs.index(path.input), params.outputs.index(path.output)))
        states += [f"{path.label}.x{k + 1}" for k in range(n)]
    total = len(states)
    A = [[0.0] * total for _ in range(total)]
    B = [[0.0] * len(params.inputs) for _ in range(total)]
    C = [[0.0] * total for _ in params.outputs]
    D = [[0.0] * len(params.inputs) for _ in params.outputs]
    offset = 0
    for matrix, row, feedthrough, i, o in blocks:
        n = len(matrix)
        for r in range(n):
            A[offset + r][offset:offset + n] = matrix[r]
        if n:
            B[offset + n - 1][i] = 1.0
        for j in range(n):
            C[o][offset + j] += row[j]
        D[o][i] += feedthrough
        offset += n
    return StateSpaceParams(states=tuple(states), inputs=params.inputs, outputs=params.outputs,
                            a=tuple(map(tuple, A)), b=tuple(map(tuple, B)), c=tuple(map(tuple, C)),
                            d=tuple(map(tuple, D)))


class TransferFunction(StateSpace):
    """``transfer-function``: numerator and denominator per input-output path, as a state space."""

    model = "transfer-function"
    Params = Params

    def __init__(self, params: Params) -> None:
        super().__init__(realise(params))
        self.transfer = params
