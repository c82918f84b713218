"""IEC 61131-3 timers TON, TOF and TP on the scan's time.

A timer is called once per scan with its input and the scan time ``t`` the
executor passes to ``Program.scan(t, dt, image)`` (s since start; the
simulated clock's time in ``rtctl sim``), never a wall clock, so a program
times the same on the simulated clock and on the machine.  The elapsed time
is ``t`` minus the scan time at which timing started, so it does not drift
with the number of scans.

Names are the standard's: input ``IN`` (the ``update`` argument), preset
``PT`` (:attr:`preset_time`, s, online parameter >= 0), outputs ``Q``
(:attr:`q`, also returned) and ``ET`` (:attr:`et`, s).  Timing diagrams of
IEC 61131-3 (2013) table 46, sampled at the scans:

TON (on delay)
    IN rising starts timing; ET = min(t - t_start, PT); Q = IN and ET >= PT.
    IN false: Q false, ET 0.  PT = 0: Q follows IN in the same scan.
TOF (off delay)
    IN true: Q true, ET 0.  IN falling starts timing; Q stays true until
    ET >= PT, then Q false and ET holds PT until IN rises again.
TP (pulse)
    IN rising while no pulse runs: Q true for PT (not retriggerable, IN
    falling does not cut it short).  At the end of the pulse ET holds PT
    while IN stays true and returns to 0 once IN is false.

First scan: the input's memory starts false, so IN true on the very first
call is a rising edge (TON and TP start timing, TOF is on at once); IN false
on the first call leaves every timer off with ET = 0.

A time comparison allows ``TIME_TOLERANCE`` (1 ns), so a 0.3 s preset on a
10 ms scan expires at the 30th scan although 30 × 0.01 is 0.29999999999999993.
Timers keep no retained state (a timer restarts with its rung).
"""

from __future__ import annotations

from typing import ClassVar

from rtctl.blocks.block import TIME, Block, Range

#: tolerance on time comparisons, s (absorbs float drift of t = k × period)
TIME_TOLERANCE = 1e-9


class _Timer(Block):
    """What TON, TOF and TP share: PT, Q, ET and the input's memory.

    Parameters
    ----------
    preset_time
        PT, s (>= 0).
    name
        Used in messages.
    """

    __slots__ = ("name", "preset_time", "q", "et", "_in", "_start")
    ranges: ClassVar[dict[str, Range]] = {"preset_time": TIME}

    def __init__(self, preset_time: float, *, name: str = "") -> None:
        self.name = name or type(self).__name__
        self.preset_time = TIME.check(self.name, "preset_time", preset_time)
        self.reset()

    def reset(self) -> None:
        """Back to the state before the first scan: input memory false, Q false, ET 0."""
        self.q = False
        self.et = 0.0
        self._in = False
        self._start = 0.0


class TON(_Timer):
    """On-delay timer: ``q = ton.update(in_, t)``; parameters as :class:`_Timer`."""

    __slots__ = ()

    def update(self, in_: bool, t: float) -> bool:
        """One scan: input IN and scan time ``t`` (s); returns Q."""
        if in_:
            if self.q:
                return True
            if not self._in:
                self._in = True
                self._start = t
            et = t - self._start
            if et >= self.preset_time - TIME_TOLERANCE:
                self.et = self.preset_time
                self.q = True
                return True
            self.et = et
            return False
        if self._in:
            self._in = False
            self.et = 0.0
            self.q = False
        return False

    def _apply(self, name: str, value: float) -> None:
        self.preset_time = value
        self.q = False  # re-timed from the same start at the next scan: a longer PT may turn Q off again


class TOF(_Timer):
    """Off-delay timer: ``q = tof.update(in_, t)``; parameters as :class:`_Timer`."""

    __slots__ = ()

    def update(self, in_: bool, t: float) -> bool:
        """One scan: input IN and scan time ``t`` (s); returns Q."""
        if in_:
            if not self._in:
                self._in = True
                self.et = 0.0
                self.q = True
            return True
        if self.q:
            if self._in:
                self._in = False
                self._start = t
            et = t - self._start
            if et >= self.preset_time - TIME_TOLERANCE:
                self.et = self.preset_time
                self.q = False
                return False
            self.et = et
            return True
        return False


class TP(_Timer):
    """Pulse timer: ``q = tp.update(in_, t)``; PT is the pulse length (0 gives no pulse)."""

    __slots__ = ()

    def update(self, in_: bool, t: float) -> bool:
        """One scan: input IN and scan time ``t`` (s); returns Q."""
        if self.q:
            et = t - self._start
            pt = self.preset_time
            if et >= pt - TIME_TOLERANCE:
                self.et = pt
                self.q = False
            else:
                self.et = et
        elif in_ and not self._in and self.et == 0.0:
            self._start = t
            if self.preset_time > TIME_TOLERANCE:
                self.q = True
            else:
                self.et = self.preset_time
        if not in_ and not self.q:
            self.et = 0.0
        self._in = in_
        return self.q
