"""Filters on the scan's ``dt``: a first-order lag and a moving average.

FirstOrderLag
    ``y' = (x - y) / T``, discretised by backward Euler on the actual scan
    interval h (what a PLC programmer writes as ``y := y + (x - y)·h/(T + h)``;
    stable for every h, exact in steady state)::

        y[k] = y[k-1] + (x[k] - y[k-1]) · h / (T + h)        T = 0: y = x

    The output starts at ``initial`` (0 unless given); :meth:`reset` sets it.
    The time constant is an online parameter (s, >= 0).
MovingAverage
    The mean of the last ``samples`` inputs (fewer until that many came),
    from a preallocated ring and a running sum re-added in full once per
    round of the ring, so rounding cannot build up over a long run.

Both keep no retained state: a filter restarts from its input.
"""

from __future__ import annotations

from typing import ClassVar

from rtctl.blocks.block import TIME, Block, Range
from rtctl.errors import ConfigError


class FirstOrderLag(Block):
    """First-order lag (PT1): ``y = lag.update(x, dt)``.

    Parameters
    ----------
    time_constant
        T, s (>= 0; 0 passes the input through).
    initial
        Output before the first scan, in x's unit.
    name
        Used in messages.
    """

    __slots__ = ("name", "time_constant", "y")
    ranges: ClassVar[dict[str, Range]] = {"time_constant": TIME}

    def __init__(self, time_constant: float, *, initial: float = 0.0, name: str = "") -> None:
        self.name = name or "LAG"
        self.time_constant = TIME.check(self.name, "time_constant", time_constant)
        self.y = float(initial)

    def reset(self, value: float = 0.0) -> None:
        """Set the output (the filter's state) to ``value``."""
        self.y = float(value)

    def update(self, x: float, dt: float) -> float:
        """One scan of ``dt`` s (the scan's interval); returns the filtered value."""
        tau = self.time_constant
        if tau == 0.0:
            self.y = x
            return x
        y = self.y
        self.y = y = y + (x - y) * dt / (tau + dt)
        return y


class MovingAverage(Block):
    """Mean of the last ``samples`` inputs: ``y = average.update(x)``.

    Parameters
    ----------
    samples
        Window length, scans (>= 1; fixed: it sizes the ring).
    name
        Used in messages.
    """

    __slots__ = ("name", "samples", "y", "_ring", "_index", "_count", "_sum")

    def __init__(self, samples: int, *, name: str = "") -> None:
        self.name = name or "MOVING_AVERAGE"
        if samples != int(samples) or samples < 1:
            raise ConfigError(f"{self.name}: samples expected a whole number >= 1, found {samples!r}")
        self.samples = int(samples)
        self._ring = [0.0] * self.samples
        self.reset()

    def reset(self) -> None:
        """Forget every sample."""
        ring = self._ring
        for i in range(len(ring)):
            ring[i] = 0.0
        self._index = 0
        self._count = 0
        self._sum = 0.0
        self.y = 0.0

    def update(self, x: float) -> float:
        """One scan with sample ``x``; returns the mean of the window."""
        ring = self._ring
        i = self._index
        self._sum += x - ring[i]
        ring[i] = x
        i += 1
        if i == self.samples:
            i = 0
            total = 0.0
            for value in ring:
                total += value
            self._sum = total
        self._index = i
        count = self._count
        if count < self.samples:
            count += 1
            self._count = count
        self.y = y = self._sum / count
        return y
