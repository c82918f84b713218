"""INTEGRAL and DERIVATIVE on the scan's ``dt`` (CODESYS Util INTEGRAL / DERIVATIVE, Omron's PIDAT parts).

Integral
    ``y = k ∫ x dt`` by rectangles of the actual scan interval h,
    ``y[k] = y[k-1] + gain · x[k] · h``, held within ``[low, high]`` (a
    clamped integrator: at a bound it stops, so it recovers at once when x
    changes sign).  The sum is the retained state (``y``): a totaliser
    (litres pumped, metres travelled) survives a restart.
Derivative
    ``y = gain · s / (1 + T s) · x`` (the derivative through a first-order
    filter of time constant T = ``filter_time``), backward Euler on h::

        y[k] = (T · y[k-1] + gain · (x[k] - x[k-1])) / (T + h)

    T = 0 is the plain backward difference.  The first call has no previous
    sample and gives 0; so does a scan with h = 0.
"""

from __future__ import annotations

import math
from typing import ClassVar

from rtctl.blocks.block import ANY, TIME, Block, Range
from rtctl.errors import ConfigError

_BOUND = Range(infinite=True)


class Integral(Block):
    """Clamped integrator: ``y = integral.update(x, dt)``.

    Parameters
    ----------
    gain
        k, 1/s (the output is k·∫x dt, in x's unit times s times k).
    low, high
        Bounds of the output (low <= high; ±inf for none).
    initial
        Output before the first scan.
    name
        Used in messages.
    """

    __slots__ = ("name", "gain", "low", "high", "y")
    ranges: ClassVar[dict[str, Range]] = {"gain": ANY, "low": _BOUND, "high": _BOUND}
    retained_ranges: ClassVar[dict[str, Range]] = {"y": ANY}

    def __init__(self, gain: float = 1.0, *, low: float = -math.inf, high: float = math.inf,
                 initial: float = 0.0, name: str = "") -> None:
        self.name = name or "INTEGRAL"
        self.gain = ANY.check(self.name, "gain", gain)
        self.low = _BOUND.check(self.name, "low", low)
        self.high = _BOUND.check(self.name, "high", high)
        if not self.low <= self.high:
            raise ConfigError(f"{self.name}: low expected <= high, found low = {low:g} > high = {high:g}")
        self.y = 0.0
        self.reset(initial)

    def _cross_check(self, name: str, value: float) -> None:
        low = value if name == "low" else self.low
        high = value if name == "high" else self.high
        if not low <= high:
            raise ConfigError(f"{self.name}: low expected <= high, found low = {low:g} > high = {high:g}")

    def check_restore(self, values):
        checked = super().check_restore(values)
        if "y" in checked and not self.low <= checked["y"] <= self.high:
            raise ConfigError(f"{self.name}: retained y = {checked['y']:g} is outside the bounds "
                              f"{self.low:g}..{self.high:g}")
        return checked

    def reset(self, value: float = 0.0) -> None:
        """Set the sum to ``value`` (clamped to the bounds)."""
        self.y = min(max(float(value), self.low), self.high)

    def update(self, x: float, dt: float) -> float:
        """One scan of ``dt`` s; returns the sum."""
        y = self.y + self.gain * x * dt
        if y > self.high:
            y = self.high
        elif y < self.low:
            y = self.low
        self.y = y
        return y


class Derivative(Block):
    """Filtered derivative: ``y = derivative.update(x, dt)``.

    Parameters
    ----------
    gain
        Derivative gain, s (y = gain · dx/dt in steady ramps).
    filter_time
        T, s (>= 0; 0 = plain difference).
    name
        Used in messages.
    """

    __slots__ = ("name", "gain", "filter_time", "y", "_last", "_started")
    ranges: ClassVar[dict[str, Range]] = {"gain": ANY, "filter_time": TIME}

    def __init__(self, gain: float = 1.0, filter_time: float = 0.0, *, name: str = "") -> None:
        self.name = name or "DERIVATIVE"
        self.gain = ANY.check(self.name, "gain", gain)
        self.filter_time = TIME.check(self.name, "filter_time", filter_time)
        self.reset()

    def reset(self) -> None:
        """Forget the previous sample; the output is 0 until two samples came."""
        self.y = 0.0
        self._last = 0.0
        self._started = False

    def update(self, x: float, dt: float) -> float:
        """One scan with sample ``x`` after ``dt`` s; returns the filtered derivative."""
        if self._started:
            tf = self.filter_time
            if tf + dt > 0.0:
                self.y = (tf * self.y + self.gain * (x - self._last)) / (tf + dt)
        else:
            self._started = True
        self._last = x
        return self.y
