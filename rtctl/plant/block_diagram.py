"""The generic ``block-diagram`` plant: gains, lags, integrators, dead times, limits and sums wired by name.

The YAML form and its checks are in :mod:`rtctl.plant.block_diagram_params`.
Lags and integrators are continuous states, integrated by the same RK4 as
every plant.  A rate limiter's state and a dead time's input history are
sampled after every integration step (``plant.max_step`` at most): a rate
limiter moves by at most ``rising * h`` (``falling * h``) per step of ``h`` s, a
dead time replays its input, linearly interpolated between steps, ``delay`` s
later (until then ``initial``, or without one the input's value at the start, as
if it had held it forever).  A tank, level in m, filled by a pump through
a valve that opens with a lag, drained through an outlet::

    plant:
      model: block-diagram
      params:
        inputs: [pump]
        outputs: [level]
        blocks:
          - {name: valve, type: lag, input: pump, params: {time_constant: 0.5 s}}
          - {name: inflow, type: gain, input: valve, params: {gain: 2.0e-4}}   # m^3/s per V
          - {name: outflow, type: gain, input: level, params: {gain: 1.0e-4}}  # m^3/s per m
          - {name: net, type: sum, inputs: [inflow, -outflow]}
          - {name: level, type: integrator, input: net, params: {gain: 1.0, low: 0, high: 1.2}}  # 1/m^2 area
"""

from __future__ import annotations

import dataclasses
from collections import deque
from collections.abc import Sequence

import numpy as np

from rtctl.errors import ConfigError, FieldError
from rtctl.plant.block_diagram_params import WITH_STATE, Params, evaluation_order
from rtctl.plant.model import PlantModel

_GAIN, _SATURATION, _SUM = 0, 1, 2
_LAG, _INTEGRATOR, _RATE = 0, 1, 2


class BlockDiagram(PlantModel):
    """``block-diagram``: a plant built from blocks wired by signal name."""

    model = "block-diagram"
    Params = Params

    def __init__(self, params: Params) -> None:
        self._compile(params, {})
        self._now = 0.0

    def _compile(self, params: Params, histories: dict[int, deque]) -> None:
        """The plain-float tables the signal evaluation runs on; ``histories`` keeps dead times' records."""
        self.params = params
        blocks = params.blocks
        signals = list(params.inputs) + [b.name for b in blocks]
        index = {name: i for i, name in enumerate(signals)}
        self.signal_names = tuple(signals)
        self.input_names = tuple(params.inputs)
        self.output_names = tuple(params.outputs)
        stateful = [b for b in blocks if b.type in WITH_STATE]
        self.state_names = tuple(b.name for b in stateful)
        self._values = [0.0] * len(signals)
        self._outputs = tuple(index[name] for name in params.outputs)
        # (kind, signal, input signal, gain, low, high) per state, in state order
        self._states = tuple(({"lag": _LAG, "integrator": _INTEGRATOR, "rate_limit": _RATE}[b.type], index[b.name],
                              index[b.input], b.params.get("gain", 1.0),
                              b.params.get("low", -b.params.get("falling", 0.0)),
                              b.params.get("high", b.params.get("rising", 0.0)),
                              1.0 / b.params["time_constant"] if b.type == "lag" else 0.0)
                             for b in stateful)
        # (kind, signal, ((input, sign), ...), gain, low, high) in evaluation order
        self._algebraic = tuple(
            ({"gain": _GAIN, "saturation": _SATURATION, "sum": _SUM}[blocks[i].type], index[blocks[i].name],
             tuple((index[s], sign) for s, sign in blocks[i].sources), blocks[i].params.get("gain", 1.0),
             blocks[i].params.get("low", 0.0), blocks[i].params.get("high", 0.0))
            for i in evaluation_order(params))
        # (signal, input signal, delay, initial, history of (t, value))
        self._delays = tuple((index[b.name], index[b.input], b.params["delay"], b.params["initial"],
                              histories.get(index[b.name], deque()))
                             for b in blocks if b.type == "dead_time")
        self.sampled = bool(self._delays) or any(s[0] == _RATE for s in self._states)

    # -- parameters (model-change disturbances) ------------------------------------------
    @property
    def parameter_names(self) -> tuple[str, ...]:
        """``BLOCK.PARAMETER`` of every block parameter, e.g. ``outflow.gain``."""
        return tuple(f"{b.name}.{key}" for b in self.params.blocks for key in b.params)

    def _block(self, name: str) -> tuple[int, str]:
        block, _, key = name.partition(".")
        for i, b in enumerate(self.params.blocks):
            if b.name == block and key in b.params:
                return i, key
        raise KeyError(f"block-diagram plant has no parameter {name!r}; it has {', '.join(self.parameter_names)}")

    def parameter(self, name: str) -> float:
        """Current value of ``BLOCK.PARAMETER`` (SI)."""
        i, key = self._block(name)
        return self.params.blocks[i].params[key]

    def check_parameter(self, name: str, value: float) -> float:
        """``value`` if block parameter ``BLOCK.PARAMETER`` takes it, else ConfigError; KeyError for no such name."""
        i, key = self._block(name)
        return self._changed(i, key, value).blocks[i].params[key]

    def _changed(self, i: int, key: str, value: float) -> Params:
        block = self.params.blocks[i]
        try:
            changed = dataclasses.replace(block, params={**block.params, key: float(value)})
        except FieldError as exc:
            raise ConfigError(f"plant parameter {block.name}.{key}: expected {exc.expected}, found {value}") from None
        return dataclasses.replace(self.params, blocks=self.params.blocks[:i] + (changed,) + self.params.blocks[i + 1:])

    def set_parameter(self, name: str, value: float) -> None:
        """Change ``BLOCK.PARAMETER`` to ``value`` (SI) during a run; states and dead-time records carry on."""
        i, key = self._block(name)
        self._compile(self._changed(i, key, value), {d[0]: d[4] for d in self._delays})

    # -- signals ------------------------------------------------------------------------
    def evaluate(self, t: float, x: Sequence[float], u: Sequence[float]) -> list[float]:
        """Every signal at time ``t`` (s) for state ``x`` and input ``u``, in :attr:`signal_names` order.

        Returns the model's own buffer, overwritten by the next call.
        """
        values = self._values
        for i, value in enumerate(u):
            values[i] = value
        for k, state in enumerate(self._states):
            values[state[1]] = x[k]
        for signal, source, delay, initial, history in self._delays:
            if not history and initial != initial:  # no initial: the input's first value, held before t = 0
                history.append((t, self._first_value(t, x, u, signal, source)))
            values[signal] = _replay(history, t - delay, initial)
        for kind, signal, sources, gain, low, high in self._algebraic:
            if kind == _SUM:
                total = 0.0
                for source, sign in sources:
                    total += sign * values[source]
                values[signal] = total
            elif kind == _GAIN:
                values[signal] = gain * values[sources[0][0]]
            else:
                value = values[sources[0][0]]
                values[signal] = low if value < low else high if value > high else value
        return values

    def _first_value(self, t: float, x: Sequence[float], u: Sequence[float], signal: int, source: int) -> float:
        """The dead time's input at ``t``, its own output taken as 0 (exact unless it feeds itself without a state)."""
        delays, self._delays = self._delays, ()
        values = self._values
        for other, *_ in delays:
            values[other] = 0.0
        try:
            return self.evaluate(t, x, u)[source]
        finally:
            self._delays = delays

    def derivatives(self, t: float, x: Sequence[float], u: Sequence[float]) -> list[float]:
        values = self.evaluate(t, x, u)
        dx = [0.0] * len(x)
        for k, (kind, _, source, gain, low, high, rate) in enumerate(self._states):
            if kind == _LAG:
                dx[k] = (gain * values[source] - x[k]) * rate
            elif kind == _INTEGRATOR:   # its limits hold in constrain(), after each step
                dx[k] = gain * values[source]
        return dx

    def constrain(self, x: list[float]) -> list[float]:
        """Integrators stay within their limits (a step that would leave them ends on the limit)."""
        for k, (kind, _, _, _, low, high, _) in enumerate(self._states):
            if kind == _INTEGRATOR:
                x[k] = low if x[k] < low else high if x[k] > high else x[k]
        return x

    def after_step(self, t0: float, t1: float, x: list[float], u: Sequence[float]) -> list[float]:
        """Move the rate limiters and record the dead times' inputs at ``t1`` (a restart clears them)."""
        if t0 < self._now - 1e-12:
            for delay in self._delays:
                delay[4].clear()
        self._now = t1
        values = self.evaluate(t1, x, u)
        h = t1 - t0
        for k, (kind, _, source, _, low, high, _) in enumerate(self._states):
            if kind == _RATE:
                change = values[source] - x[k]
                x[k] += high * h if change > high * h else low * h if change < low * h else change
        if self._delays:
            values = self.evaluate(t1, x, u)
            for _, source, delay, initial, history in self._delays:
                if not history:
                    history.append((t0, initial if initial == initial else values[source]))
                history.append((t1, values[source]))
                while len(history) > 2 and history[1][0] <= t1 - delay:
                    history.popleft()
        return x

    def measure(self, x: Sequence[float], u: Sequence[float]) -> list[float]:
        values = self.evaluate(self._now, x, u)
        return [values[i] for i in self._outputs]

    def linear_model(self) -> tuple[np.ndarray, np.ndarray]:
        """(A, B) about the zero state and input, for design; refused with a dead time or a rate limiter."""
        from rtctl.plant.linearise import jacobian

        sampled = [b.name for b in self.params.blocks if b.type in ("dead_time", "rate_limit")]
        if sampled:
            raise ConfigError(f"block-diagram plant: no finite linear model with the dead time or rate limit "
                              f"of {', '.join(sampled)}; design on a model without them")
        return jacobian(self, [0.0] * len(self.state_names), [0.0] * len(self.input_names))


def _replay(history: deque, t: float, initial: float) -> float:
    """The recorded signal at ``t`` (s), linearly interpolated; before it ``initial`` (NaN: its first value)."""
    if not history:
        return initial
    if t < history[0][0]:
        return initial if initial == initial else history[0][1]
    previous = history[0]
    for sample in history:
        if sample[0] >= t:
            span = sample[0] - previous[0]
            if span <= 0.0:
                return sample[1]
            return previous[1] + (sample[1] - previous[1]) * (t - previous[0]) / span
        previous = sample
    return previous[1]
