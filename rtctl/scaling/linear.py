"""Linear channel scaling, SCL-style: a raw range mapped onto an engineering range.

``to_eng`` is what an input channel does after the transport read; ``to_raw``
what an output channel does before the transport write, and what the
simulated sensor does to quantise a physical value (round and clamp to the
raw range, like an ADC or an encoder counter).
"""

from __future__ import annotations

from collections.abc import Sequence

from rtctl.errors import ConfigError
from rtctl.profile.schema import Channel, LinearScaling


class ChannelScaling:
    """Precomputed raw <-> engineering conversion of one channel.

    Parameters
    ----------
    scaling
        Raw and engineering ranges; ``None`` means identity (raw = SI value).
    name
        Channel name, for error messages.
    """

    __slots__ = ("name", "raw_low", "raw_high", "eng_low", "eng_high", "gain", "clamp", "round", "_low", "_high")

    def __init__(self, scaling: LinearScaling | None, name: str = "") -> None:
        self.name = name
        if scaling is None:
            self.raw_low, self.raw_high, self.eng_low, self.eng_high = 0.0, 1.0, 0.0, 1.0
            self.clamp = False
            self.round = False
        else:
            (self.raw_low, self.raw_high), (self.eng_low, self.eng_high) = scaling.raw, scaling.eng
            self.clamp = scaling.clamp
            self.round = scaling.round
        if self.raw_high == self.raw_low or self.eng_high == self.eng_low:
            raise ConfigError(f"channel {name!r}: scaling ranges must not be empty, got raw "
                              f"[{self.raw_low}, {self.raw_high}] eng [{self.eng_low}, {self.eng_high}]")
        #: engineering units per raw unit
        self.gain = (self.eng_high - self.eng_low) / (self.raw_high - self.raw_low)
        # the raw range in increasing order: the clamp's bounds
        self._low, self._high = sorted((self.raw_low, self.raw_high))

    def to_eng(self, raw: float) -> float:
        """Raw value -> SI, clamped to the raw range when the scaling clamps."""
        if self.clamp:
            raw = self._low if raw < self._low else self._high if raw > self._high else raw
        return self.eng_low + (raw - self.raw_low) * self.gain

    def to_raw(self, eng: float) -> float:
        """SI -> raw value, clamped to the raw range and rounded half away from zero when set."""
        raw = self.raw_low + (eng - self.eng_low) / self.gain
        if self.clamp:
            raw = self._low if raw < self._low else self._high if raw > self._high else raw
        if self.round:
            # float floor division is exact: float(int(raw + 0.5)) without its two calls (a NaN stays NaN for
            # the executor's non-finite check, +-inf turns NaN, where int() raised)
            raw = (raw + 0.5) // 1.0 if raw >= 0.0 else -((-raw + 0.5) // 1.0)
        return raw

    @property
    def resolution(self) -> float:
        """SI value of one raw step (the quantisation of an integer channel)."""
        return abs(self.gain)


class InputStage:
    """Scan step 2: raw inputs -> engineering inputs, channel by channel."""

    def __init__(self, channels: Sequence[Channel]) -> None:
        #: (image index, conversion) of each channel
        self._channels = tuple(enumerate(ChannelScaling(c.scaling, c.name).to_eng for c in channels))

    def apply(self, raw_inputs: list[float], inputs: list[float]) -> None:
        for i, to_eng in self._channels:
            inputs[i] = to_eng(raw_inputs[i])


class OutputStage:
    """Scan step 4: engineering outputs -> limits -> time-dependent limiter -> raw outputs.

    ``applied`` receives the SI value after limits (what the actuator is told).
    Every value written is inside the channel's limits: a NaN becomes the safe
    value, +-inf the limit, and the safe values themselves are clamped.
    """

    def __init__(self, channels: Sequence[Channel]) -> None:
        self.channels = tuple(channels)
        self._to_raw = tuple(ChannelScaling(c.scaling, c.name).to_raw for c in channels)
        self._low = tuple(c.limits[0] if c.limits else float("-inf") for c in channels)
        self._high = tuple(c.limits[1] if c.limits else float("inf") for c in channels)
        for c, low, high in zip(channels, self._low, self._high):
            if low > high:
                raise ConfigError(f"output channel {c.name!r}: limits [{low}, {high}] are reversed")
        self._limiters = tuple(_make_limiter(c) for c in channels)
        #: the safe values, clamped to the limits too (the loader already refuses one outside them)
        self.safe = tuple(_clamp(float(c.safe), low, high) for c, low, high in zip(channels, self._low, self._high))
        for c, value in zip(channels, self.safe):
            if value != value:
                raise ConfigError(f"output channel {c.name!r}: safe value {c.safe!r} is not a number")
        #: what apply needs of each channel, in one tuple: image index, limits, limiter, conversion, safe value
        self._stages = tuple(zip(range(len(self.channels)), self._low, self._high, self._limiters, self._to_raw,
                                 self.safe))

    def apply(self, t: float, dt: float, outputs: list[float], applied: list[float],
              raw_outputs: list[float]) -> None:
        for i, low, high, limiter, to_raw, safe in self._stages:
            value = outputs[i]
            if value != value:  # NaN (the executor faults on it first): the safe value
                value = safe
            value = low if value < low else high if value > high else value
            if limiter is not None:
                value = limiter.apply(t, dt, value)
            applied[i] = value
            raw_outputs[i] = to_raw(value)

    def safe_raw(self) -> list[float]:
        """Raw values of the profile's safe outputs (zero volts, no pulses)."""
        return [f(v) for f, v in zip(self._to_raw, self.safe)]

    def reset(self) -> None:
        for limiter in self._limiters:
            if limiter is not None:
                limiter.reset()


def _clamp(value: float, low: float, high: float) -> float:
    return low if value < low else high if value > high else value


def _make_limiter(channel: Channel):
    if channel.limiter is None:
        return None
    from rtctl.scaling.limits import OvervoltageLimiter

    return OvervoltageLimiter(channel.limiter)
