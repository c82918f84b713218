"""RAMP: a rate limiter with separate rising and falling rates, on the scan's ``dt``.

``y = ramp.update(target, dt)`` moves the output toward ``target`` by at most
``rise_rate · dt`` per scan while it increases and ``fall_rate · dt`` while it
decreases (units of the value per second; inf = no limit that way), the
``dt`` being the one the executor passes (the actual time since the previous
scan), so a missed slot is caught up as the drive would see it.

First scan: the output starts at ``initial`` when given, else at the first
target (no ramp from an arbitrary zero); :meth:`reset` sets it anywhere.
A NaN target holds the output (the ramp never emits NaN of its own).
CODESYS Util's RAMP_REAL (ASCEND, DESCEND per TIMEBASE), Omron's ACC/PLS2
acceleration rates.
"""

from __future__ import annotations

from typing import ClassVar

from rtctl.blocks.block import Block, Range

_RATE = Range(0.0, unit="1/s", low_open=True, infinite=True)


class Ramp(Block):
    """Rate limiter with separate up and down rates.

    Parameters
    ----------
    rise_rate, fall_rate
        Largest increase and decrease of the output per second, in the
        value's unit per s (> 0; inf = unlimited).
    initial
        Output before the first scan; None = the first target.
    name
        Used in messages.
    """

    __slots__ = ("name", "rise_rate", "fall_rate", "y", "_started")
    ranges: ClassVar[dict[str, Range]] = {"rise_rate": _RATE, "fall_rate": _RATE}

    def __init__(self, rise_rate: float, fall_rate: float | None = None, *, initial: float | None = None,
                 name: str = "") -> None:
        self.name = name or "RAMP"
        self.rise_rate = _RATE.check(self.name, "rise_rate", rise_rate)
        self.fall_rate = _RATE.check(self.name, "fall_rate", rise_rate if fall_rate is None else fall_rate)
        self.reset(initial)

    def reset(self, value: float | None = None) -> None:
        """Start the output at ``value`` (None: at the next target)."""
        self._started = value is not None
        self.y = 0.0 if value is None else float(value)

    def update(self, target: float, dt: float) -> float:
        """One scan: the output ``dt`` s (the scan's) nearer ``target``; returns it."""
        if not self._started:
            if target == target:
                self._started = True
                self.y = target
            return self.y
        y = self.y
        if not dt > 0.0:
            return y
        if target > y:
            step = self.rise_rate * dt
            y = target if target - y <= step else y + step
        elif target < y:
            step = self.fall_rate * dt
            y = target if y - target <= step else y - step
        self.y = y
        return y
