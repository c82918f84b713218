"""Control zoning of seed 000 (section III-C, Fig. 4): which region the pendulum is in.

With θ = 0 upright the **inverted region** is |θ| < 45° and the **pendulum
region** everything else.  A hysteresis band ``h`` keeps the region from
chattering on a noisy sensor at the boundary: the pendulum enters the
inverted region when |θ| < boundary - h/2 and leaves it when
|θ| > boundary + h/2 (h = 0: exactly the seed's |θ| < 45°).  The first
reading decides the region without hysteresis.

The band is a :class:`~rtctl.blocks.limits.Hysteresis` on |θ| (on below
``boundary - h/2``, off above ``boundary + h/2``).  Angles are wrapped to
(-π, π] first, so an unwrapped encoder works too.
Transitions are counted (``transitions``, ``entries`` into the inverted
region) and the time of the last one kept, for the status and statistics.
"""

from __future__ import annotations

import math

from rtctl.blocks.block import Block
from rtctl.blocks.limits import Hysteresis
from rtctl.errors import ConfigError

PENDULUM = 0
INVERTED = 1
REGION_NAMES = ("pendulum", "inverted")

_PI = math.pi
_MINUS_PI = -math.pi  # a constant: ``-_PI`` in the test below made a new float at every call
_TWO_PI = 2.0 * math.pi


def wrap_angle(theta: float) -> float:
    """``theta`` wrapped to (-π, π], rad."""
    if _MINUS_PI < theta <= _PI:
        return theta
    theta = math.fmod(theta + _PI, _TWO_PI)
    if theta <= 0.0:
        theta += _TWO_PI
    return theta - _PI


class Zoning(Block):
    """Region detector with hysteresis and transition counters.

    Parameters
    ----------
    boundary
        Half-width of the inverted region, rad (seed: 45° = π/4).
    hysteresis
        Width of the band around the boundary, rad (0 = none).
    """

    __slots__ = ("enter_below", "leave_above", "band", "region", "transitions", "entries",
                 "last_transition", "_started")

    def __init__(self, boundary: float = math.pi / 4.0, hysteresis: float = 0.0) -> None:
        if not 0.0 < boundary < math.pi:
            raise ConfigError(f"zoning: boundary must be in (0, 180) deg, got {math.degrees(boundary):g} deg")
        if not 0.0 <= hysteresis < 2.0 * min(boundary, math.pi - boundary):
            raise ConfigError(f"zoning: hysteresis {math.degrees(hysteresis):g} deg must be >= 0 and "
                              "leave both thresholds inside (0, 180) deg")
        self.enter_below = boundary - 0.5 * hysteresis
        self.leave_above = boundary + 0.5 * hysteresis
        self.band = Hysteresis(self.enter_below, self.leave_above, name="zoning")
        self.region = PENDULUM
        self.transitions = 0
        self.entries = 0
        self.last_transition = -1.0
        self._started = False

    def reset(self) -> None:
        """Forget the region and the counters (next update decides afresh)."""
        self.region = PENDULUM
        self.transitions = 0
        self.entries = 0
        self.last_transition = -1.0
        self._started = False
        self.band.q = False

    def update(self, theta: float, t: float = 0.0) -> int:
        """Region for angle ``theta`` (rad, 0 upright) at time ``t`` (s): INVERTED or PENDULUM."""
        magnitude = abs(wrap_angle(theta))
        band = self.band
        if not self._started:
            self._started = True
            band.q = magnitude < 0.5 * (self.enter_below + self.leave_above)
            self.region = INVERTED if band.q else PENDULUM
            return self.region
        region = INVERTED if band.update(magnitude) else PENDULUM
        if region == self.region:
            return region
        self.region = region
        self.transitions += 1
        if region == INVERTED:
            self.entries += 1
        self.last_transition = t
        return region


def region_summary(zoning: Zoning, region_time) -> dict[str, float]:
    """The end-of-run figures of a zoned program: transitions, entries, time per region (s), last transition (s)."""
    return {
        "region transitions": zoning.transitions,
        "entries into the inverted region": zoning.entries,
        "time in the pendulum region (s)": round(region_time[PENDULUM], 3),
        "time in the inverted region (s)": round(region_time[INVERTED], 3),
        "last transition at (s)": round(zoning.last_transition, 3),
    }
