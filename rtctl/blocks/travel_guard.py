"""Braking-distance travel guard for a linear axis with a position input: stop before the rail, not at it.

A position threshold alone (fault when |x| reaches the limit) lets an axis
arriving fast run on past the limit for the reaction time and the braking
distance.  Motion controllers put their software limits at the limit minus
the stopping distance at the present speed; this block does that on the
scan's ``dt``::

    guard = TravelGuard(limit=0.24, deceleration=50.0, reaction_time=0.015)
    if guard.update(position, dt):          # tripped (latched)
        speed_command = guard.command        # m/s: the speed at the trip, ramped to 0 at the deceleration
        if guard.stopped:
            return TRAVEL_GUARD              # then go safe (the program's fault, this module's constant)

Each scan (until it trips):

* speed ``v`` = the position's difference over the scan, ``(x - x_prev) / dt``
  (m/s), through a first-order lag of time constant ``speed_filter`` (s;
  0 = unfiltered, for an encoder whose count is fine against one scan's
  travel).  The first scan has no difference: ``v = 0``;
* where the axis would stop if braking began now:
  ``x_stop = x + v·t_r + v·|v| / (2·a)``, with ``a`` the ``deceleration``
  (m/s^2) and ``t_r`` the ``reaction_time`` plus ``speed_filter`` (s: the
  time from a position sample to the drive braking, plus the filter's lag);
* it trips when ``|x_stop|`` or ``|x|`` reaches ``limit`` (m).  Towards the
  rail this is ``|x| + v·t_r + v²/(2a) >= limit``; moving away from it the
  stopping distance does not count.  A NaN position or speed trips it.

Once tripped, :attr:`command` is the speed at the trip ramped toward 0 at
``deceleration`` (a :class:`~rtctl.blocks.ramps.Ramp`), one step per scan
from the trip scan on; :attr:`stopped` is set when it reaches 0.  The trip
latches until :meth:`reset`.  Its settings are not online parameters: a
safety limit is set in the profile, not from an HMI.
"""

from __future__ import annotations

import math

from rtctl.blocks.block import TIME, Block, Range
from rtctl.blocks.filters import FirstOrderLag
from rtctl.blocks.ramps import Ramp

#: the fault a program returns once the guard has braked the axis to a stop
TRAVEL_GUARD = "travel guard: the stopping point reached the travel limit; braked to a stop"

_LIMIT = Range(0.0, unit="m", low_open=True)
_DECELERATION = Range(0.0, unit="m/s^2", low_open=True)


class TravelGuard(Block):
    """Trip when the stopping point at the present speed reaches the travel limit; then brake to 0.

    Parameters
    ----------
    limit
        |position| the axis must stop inside, m (> 0).
    deceleration
        The braking deceleration ``a``, m/s^2 (> 0): what the drive can do.
    reaction_time
        Time from a position sample to the drive braking, s (>= 0): the scan
        period plus the drive's response.
    speed_filter
        Time constant of the first-order lag on the speed, s (>= 0; 0 = none).
    name
        Used in messages.
    """

    __slots__ = ("name", "limit", "deceleration", "reaction_time", "speed_filter", "speed", "stop_position",
                 "tripped", "trip_position", "trip_speed", "command", "stopped", "_last", "_ramp",
                 "_speed_lag", "_reach", "_half_inverse")

    def __init__(self, limit: float, deceleration: float, *, reaction_time: float = 0.0,
                 speed_filter: float = 0.0, name: str = "") -> None:
        self.name = name or "travel guard"
        self.limit = _LIMIT.check(self.name, "limit", limit)
        self.deceleration = _DECELERATION.check(self.name, "deceleration", deceleration)
        self.reaction_time = TIME.check(self.name, "reaction_time", reaction_time)
        self.speed_filter = TIME.check(self.name, "speed_filter", speed_filter)
        self._ramp = Ramp(self.deceleration, name=f"{self.name} braking ramp")
        #: the speed's lag; None unfiltered (``speed_filter`` 0: the difference is the speed, no call per scan)
        self._speed_lag = (FirstOrderLag(self.speed_filter, name=f"{self.name} speed filter")
                           if self.speed_filter > 0.0 else None)
        #: the stopping distance's two factors, s and s^2/m: v·reach + v·|v|·half_inverse
        self._reach = self.reaction_time + self.speed_filter
        self._half_inverse = 1.0 / (2.0 * self.deceleration)
        self.reset()

    def reset(self) -> None:
        """Clear the trip and the speed estimate (the next scan is a first scan)."""
        #: speed estimate, m/s; where the axis would stop braking now, m
        self.speed = 0.0
        if self._speed_lag is not None:
            self._speed_lag.reset(0.0)
        self.stop_position = 0.0
        self.tripped = False
        #: position and speed estimate at the trip, m and m/s
        self.trip_position = math.nan
        self.trip_speed = math.nan
        #: braking speed command once tripped, m/s (0 before)
        self.command = 0.0
        self.stopped = False
        self._last = math.nan

    def braking_distance(self, speed: float) -> float:
        """Distance to stop from ``speed`` (m/s): reaction plus ``v²/(2a)``, m."""
        v = abs(speed)
        return v * (self.reaction_time + self.speed_filter) + v * v / (2.0 * self.deceleration)

    def update(self, position: float, dt: float) -> bool:
        """One scan with the axis ``position`` (m); True once tripped (latched)."""
        if self.tripped:
            command = self._ramp.update(0.0, dt)
            self.command = command
            self.stopped = command == 0.0
            return True
        last = self._last
        self._last = position
        if last == last and dt > 0.0:
            v = (position - last) / dt
            lag = self._speed_lag
            if lag is not None:
                v = lag.update(v, dt)
            self.speed = v
        else:
            v = self.speed
        squared = v * v          # v·|v| below: -(v·v) is v·(-v) exactly, a NaN stays NaN
        self.stop_position = stop = (position + v * self._reach
                                     + (squared if v >= 0.0 else -squared) * self._half_inverse)
        limit = self.limit
        if -limit < stop < limit and -limit < position < limit:
            return False
        self.tripped = True
        self.trip_position = position
        self.trip_speed = v
        self._ramp.reset(v if v == v else 0.0)
        command = self._ramp.update(0.0, dt)
        self.command = command
        self.stopped = command == 0.0
        return True
