"""Limits on an analogue value: HYSTERESIS, LIMIT, LIMITALARM and DEADBAND.

==============  ==========================================================  ============================
block           what it does (x in, SI units)                                CODESYS Util / Omron
==============  ==========================================================  ============================
Hysteresis      q true once x < low, false once x > high, held in between    HYSTERESIS
Limit           y = x clamped to [minimum, maximum] (NaN passes as NaN)      LIMIT, Omron LIMT
LimitAlarm      o = x > high, u = x < low, il = neither                       LIMITALARM
Deadband        y = 0 within ±width, else x ∓ width (continuous)             OSCAT DEAD_BAND, Omron BAND
==============  ==========================================================  ============================

Their bounds are online parameters, checked as a pair: a change that would
put low above high is refused before anything changes.  Hysteresis keeps
``q`` as its retained state (a heater that was on stays on across a
restart inside the band).  The first call of Hysteresis inside the band
gives q false (CODESYS: OUT starts FALSE).
"""

from __future__ import annotations

import math
from typing import ClassVar

from rtctl.blocks.block import ANY, SWITCH, Block, Range
from rtctl.errors import ConfigError

_NON_NEGATIVE = Range(0.0)


class _Band(Block):
    """A pair of bounds ``low_name`` <= ``high_name`` (both online parameters)."""

    __slots__ = ()
    pair: ClassVar[tuple[str, str]] = ("low", "high")

    def _check_pair(self, low: float, high: float) -> None:
        lo, hi = self.pair
        if not low <= high:
            raise ConfigError(f"{self.label}: {lo} expected <= {hi}, found {lo} = {low:g} > {hi} = {high:g}")

    def _cross_check(self, name: str, value: float) -> None:
        lo, hi = self.pair
        low = value if name == lo else getattr(self, lo)
        high = value if name == hi else getattr(self, hi)
        self._check_pair(low, high)


class Hysteresis(_Band):
    """Two-point switch with a band: ``q = hysteresis.update(x)``.

    Parameters
    ----------
    low, high
        Switch-on and switch-off thresholds, in x's unit (low <= high).
    name
        Used in messages.
    """

    __slots__ = ("name", "low", "high", "q")
    ranges: ClassVar[dict[str, Range]] = {"low": ANY, "high": ANY}
    retained_ranges: ClassVar[dict[str, Range]] = {"q": SWITCH}

    def __init__(self, low: float, high: float, *, name: str = "") -> None:
        self.name = name or "HYSTERESIS"
        self.low = ANY.check(self.name, "low", low)
        self.high = ANY.check(self.name, "high", high)
        self._check_pair(self.low, self.high)
        self.q = False

    def update(self, x: float) -> bool:
        """One scan: q true below ``low``, false above ``high``, unchanged between (and for NaN)."""
        if x < self.low:
            self.q = True
        elif x > self.high:
            self.q = False
        return self.q

    def _restore(self, values) -> None:
        if "q" in values:
            self.q = values["q"] == 1.0


class Limit(_Band):
    """Clamp: ``y = limit.update(x)``; LIMIT(MN, IN, MX) with online bounds.

    Parameters
    ----------
    minimum, maximum
        Bounds, in x's unit (minimum <= maximum; ±inf for none).
    name
        Used in messages.
    """

    __slots__ = ("name", "minimum", "maximum", "y")
    pair = ("minimum", "maximum")
    ranges: ClassVar[dict[str, Range]] = {"minimum": Range(infinite=True), "maximum": Range(infinite=True)}

    def __init__(self, minimum: float, maximum: float, *, name: str = "") -> None:
        self.name = name or "LIMIT"
        self.minimum = self.ranges["minimum"].check(self.name, "minimum", minimum)
        self.maximum = self.ranges["maximum"].check(self.name, "maximum", maximum)
        self._check_pair(self.minimum, self.maximum)
        self.y = 0.0

    def update(self, x: float) -> float:
        """One scan: x clamped to [minimum, maximum]; NaN stays NaN (a fault downstream sees it)."""
        if x > self.maximum:
            x = self.maximum
        elif x < self.minimum:
            x = self.minimum
        self.y = x
        return x


class LimitAlarm(_Band):
    """Limit monitor: ``inside = alarm.update(x)``, with ``o`` (above high) and ``u`` (below low).

    Parameters
    ----------
    low, high
        Alarm limits, in x's unit (low <= high).
    name
        Used in messages.

    Notes
    -----
    A NaN is neither inside nor a limit violation of one side: ``il`` false,
    ``o`` and ``u`` both true, so an alarm on either side catches it.
    """

    __slots__ = ("name", "low", "high", "o", "u", "il")
    ranges: ClassVar[dict[str, Range]] = {"low": ANY, "high": ANY}

    def __init__(self, low: float, high: float, *, name: str = "") -> None:
        self.name = name or "LIMITALARM"
        self.low = ANY.check(self.name, "low", low)
        self.high = ANY.check(self.name, "high", high)
        self._check_pair(self.low, self.high)
        self.o = self.u = False
        self.il = True

    def update(self, x: float) -> bool:
        """One scan; returns IL (low <= x <= high), sets O (x > high) and U (x < low)."""
        il = self.low <= x <= self.high
        self.il = il
        if il:
            self.o = self.u = False
        else:
            self.o = not x <= self.high
            self.u = not x >= self.low
        return il


class Deadband(Block):
    """Dead band around zero: ``y = deadband.update(x)``.

    Parameters
    ----------
    width
        Half-width of the band, in x's unit (>= 0): y = 0 for |x| <= width,
        else x - width·sgn(x), so y is continuous.
    name
        Used in messages.
    """

    __slots__ = ("name", "width", "y")
    ranges: ClassVar[dict[str, Range]] = {"width": _NON_NEGATIVE}

    def __init__(self, width: float, *, name: str = "") -> None:
        self.name = name or "DEADBAND"
        self.width = _NON_NEGATIVE.check(self.name, "width", width)
        self.y = 0.0

    def update(self, x: float) -> float:
        """One scan: x with the band removed (NaN stays NaN)."""
        w = self.width
        if x > w:
            y = x - w
        elif x < -w:
            y = x + w
        elif x == x:
            y = 0.0
        else:
            y = math.nan
        self.y = y
        return y
