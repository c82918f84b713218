"""The YAML form of the ``block-diagram`` plant and its load-time checks.

A block plant is a list of blocks wired by signal name, as LinuxCNC's
simulation HAL files build a spindle from blocks.  A signal is a plant input
or a block's name (its output).  Each block is ``{name, type, input | inputs,
params}``:

============ ================ =========================================== =====================
type         input(s)         params (SI; a unit may be written, "2 s")   output
============ ================ =========================================== =====================
gain         input            gain (default 1)                            gain * in
lag          input            time_constant (s, > 0), gain (default 1)    T dy/dt = gain*in - y
integrator   input            gain (default 1), low, high (optional)      dy/dt = gain*in, held in [low, high]
dead_time    input            delay (s, > 0), initial (optional)          in(t - delay); before: initial, or in(0)
saturation   input            low, high                                   in clamped to [low, high]
rate_limit   input            rising, falling (per s, > 0)                follows in, slope within the limits
sum          inputs           --                                          sum of the inputs; "-name" subtracts
============ ================ =========================================== =====================

``lag``, ``integrator`` and ``rate_limit`` hold a state named after the block
(``plant.initial`` sets it); ``dead_time`` holds its input's history.  A loop
may close through any of these four; a loop of gains, saturations and sums
only is an algebraic loop and is refused at load, naming its blocks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

from rtctl.errors import FieldError
from rtctl.plant.state_space import check_names
from rtctl.profile.fields import option
from rtctl.units import parse_quantity

BlockType = Literal["gain", "lag", "integrator", "dead_time", "saturation", "rate_limit", "sum"]
#: type -> {parameter: (dimension, default or None = required)}
PARAMETERS: dict[str, dict[str, tuple[str, float | None]]] = {
    "gain": {"gain": ("any", 1.0)},
    "lag": {"time_constant": ("s", None), "gain": ("any", 1.0)},
    "integrator": {"gain": ("any", 1.0), "low": ("any", float("-inf")), "high": ("any", float("inf"))},
    "dead_time": {"delay": ("s", None), "initial": ("any", math.nan)},
    "saturation": {"low": ("any", None), "high": ("any", None)},
    "rate_limit": {"rising": ("any", None), "falling": ("any", None)},
    "sum": {},
}
#: blocks whose output at t depends on the past only: a loop may close through them
STATEFUL = ("lag", "integrator", "rate_limit", "dead_time")
#: of those, the blocks that hold a plant state
WITH_STATE = ("lag", "integrator", "rate_limit")
_POSITIVE = ("time_constant", "delay", "rising", "falling")


@dataclass(frozen=True, kw_only=True)
class Block:
    """One block; ``name`` is the signal it drives."""

    name: str = option(doc="the block's output signal (and state) name")
    type: BlockType = option(doc="gain, lag, integrator, dead_time, saturation, rate_limit or sum")
    input: str | None = option(None, doc="the signal it reads (every type but sum)")
    inputs: tuple[str, ...] = option((), doc="sum: the signals it adds; '-name' subtracts")
    params: dict[str, Any] | None = option(None, doc="the type's parameters (see the table)")

    def __post_init__(self) -> None:
        allowed = PARAMETERS[self.type]
        # a non-finite default as read back from a built block (dataclasses.replace) stands for "not given"
        given = {k: v for k, v in (self.params or {}).items()
                 if not (isinstance(v, float) and not math.isfinite(v) and k in allowed
                         and (v == allowed[k][1] or v != v and allowed[k][1] != allowed[k][1]))}
        values: dict[str, float] = {}
        for key in given:
            if key not in allowed:
                known = ", ".join(allowed) or "none"
                raise FieldError(("params", key), f"a parameter of a {self.type} block ({known})",
                                 f"<unknown {key!r}>")
        for key, (dimension, default) in allowed.items():
            if key not in given:
                if default is None:
                    raise FieldError(("params", key), f"a value for {key!r} (a {self.type} block needs it)",
                                     "<nothing>")
                values[key] = default
                continue
            try:
                values[key] = parse_quantity(given[key], dimension)
            except ValueError as exc:
                raise FieldError(("params", key), str(exc).split(", got ")[0], given[key]) from None
            if key in _POSITIVE and not values[key] > 0.0:
                raise FieldError(("params", key), "a value > 0", given[key])
        if values.get("low", 0.0) > values.get("high", 0.0):
            raise FieldError(("params", "high"), f"high >= low {values['low']:g}", values["high"])
        object.__setattr__(self, "params", values)
        if self.type == "sum":
            if self.input is not None or not self.inputs:
                raise FieldError(("inputs",), "a sum block's list of inputs (inputs: [a, -b])",
                                 "<input:>" if self.input is not None else "<nothing>")
        elif self.input is None or self.inputs:
            raise FieldError(("input",), f"one input signal of the {self.type} block (input: NAME)",
                             "<inputs:>" if self.inputs else "<nothing>")

    @property
    def sources(self) -> tuple[tuple[str, float], ...]:
        """(signal, sign) of every input."""
        if self.type != "sum":
            return ((self.input, 1.0),)
        return tuple((s[1:].strip(), -1.0) if s.startswith("-") else (s.removeprefix("+").strip(), 1.0)
                     for s in self.inputs)


@dataclass(frozen=True, kw_only=True)
class Params:
    """Plant inputs, the measured signals and the blocks between them."""

    inputs: tuple[str, ...] = option(doc="input names (what io.outputs drive)")
    outputs: tuple[str, ...] = option(doc="measured signals: inputs or block names (what io.inputs read)")
    blocks: tuple[Block, ...] = option(doc="the blocks, wired by signal name")

    def __post_init__(self) -> None:
        check_names("inputs", self.inputs, "input")
        check_names("outputs", self.outputs, "measured signal")
        signals = list(self.inputs)
        for i, block in enumerate(self.blocks):
            if not block.name.strip() or block.name in signals:
                raise FieldError(("blocks", i, "name"), "a name no input or other block has",
                                 block.name)
            signals.append(block.name)
        for i, block in enumerate(self.blocks):
            for j, (source, _) in enumerate(block.sources):
                if source not in signals:
                    key = ("blocks", i, "inputs", j) if block.type == "sum" else ("blocks", i, "input")
                    raise FieldError(key, f"a signal ({', '.join(signals)})", source)
        for i, name in enumerate(self.outputs):
            if name not in signals:
                raise FieldError(("outputs", i), f"a signal ({', '.join(signals)})", name)
        evaluation_order(self)


def evaluation_order(params: Params) -> list[int]:
    """Indices of the feedthrough blocks (gain, saturation, sum) in an order that evaluates each after its inputs.

    Raises
    ------
    FieldError
        For an algebraic loop, naming its blocks in loop order.
    """
    blocks = {b.name: i for i, b in enumerate(params.blocks) if b.type not in STATEFUL}
    order: list[int] = []
    mark: dict[str, int] = {}   # 1: on the current path, 2: done

    def visit(name: str, path: list[str]) -> None:
        if mark.get(name) == 2:
            return
        if mark.get(name) == 1:
            loop = path[path.index(name):] + [name]
            raise FieldError(("blocks",), "no algebraic loop (close a loop through a lag, integrator, rate_limit "
                             "or dead_time block)", f"<the loop {' <- '.join(loop)} (each reads the next)>")
        mark[name] = 1
        for source, _ in params.blocks[blocks[name]].sources:
            if source in blocks:
                visit(source, path + [name])
        mark[name] = 2
        order.append(blocks[name])

    for name in blocks:
        visit(name, [])
    return order
