"""The end-of-run verdict of a pendulum: balanced for N s, fell and caught again, stopped by a fault, never balanced.

:class:`BalanceVerdict` watches the profile's ``balance:`` channels (see
:class:`~rtctl.profile.schema.BalanceWatch`): the pendulum angle's distance
from upright (wrapped into ±180°) and, optionally, the cart position (or arm
angle).  The definitions, one sample per scan:

* **in the region**: ``|angle - upright| < region`` (wrapped; default 30°);
* **a stay**: consecutive samples in the region, from its first sample (the
  *entry*) to the first sample outside it, or to the end of the run;
* **a catch**: a stay that lasts at least :data:`DWELL` s (0.5 s: a pump swing
  that goes over the top passes through ±30° in less; a rod the loop holds
  stays), or that starts at the run's first sample (a run that starts upright
  starts caught), or that the end of the run cuts short (the run ended while
  it was up: the verdict does not guess what would have followed).  Its time
  is the stay's entry.  A stay shorter than the dwell that ended outside the
  region is a *pass*, neither a catch nor a fall;
* **a fall**: the end of a caught stay, at the first sample outside the
  region; it counts towards ``falls``;
* **balanced for N s**: continuously, from the last catch to the end of the
  run (the last sample stands for one scan period, unless a fault ended the
  run in its scan), or, when the rod fell and was not caught again, from the
  last catch to that fall.

So a run reads ``balanced for N s (caught at t s)``; or ``fell at t1 s after
balancing s1 s, caught again at t2 s, balanced for s2 s from there (1 fall
...)``; ``fell at t s after balancing N s``; ``stopped by a fault at t s
...``; or ``never balanced``.  With it: the largest |angle - upright| and
|position| of the last caught stay (to the fall or fault), and again from
:data:`SETTLE` s after its catch (a swung-up pendulum enters the region at its
edge, so the first peak is the region's width, the second what the balancing
holds).

A fault's scan counts: the executor breaks out of that scan before the
housekeepers' ``on_cycle`` (see ``fault_inputs_read`` of
:class:`~rtctl.scan.executor.Executor`), so :meth:`BalanceVerdict.stop` takes
its sample, as the data logger's last row and the recorded run's last sample
hold it.  The same update serves three callers, so they say the same thing:

* ``rtctl run``: a housekeeper of the executor, :meth:`on_cycle` per scan —
  a few comparisons on floats, ints and bools, no containers, no formatting;
* ``rtctl sim``: :meth:`BalanceVerdict.of_run` on each recorded run;
* the campaign metrics (:mod:`rtctl.campaign.metrics`):
  :meth:`BalanceVerdict.of_samples` on the true plant angle.
"""

from __future__ import annotations

import math

TWO_PI = 2.0 * math.pi
#: s a stay in the region must last to be a catch (a run's first stay and one the end cuts short excepted)
DWELL = 0.5
#: s after the catch from which the settled peaks count (as the HIL comparison judges a swing-up)
SETTLE = 2.0
#: s: scan times are sums of periods; a stay of DWELL s may come out a rounding error short
_EPSILON = 1e-9


class BalanceVerdict:
    """Accumulates the catches, the falls and the peaks of one run (O(1) per sample, no allocation).

    Parameters
    ----------
    watch
        The profile's :class:`~rtctl.profile.schema.BalanceWatch`.
    position_unit
        SI dimension of the position channel (``m`` or ``rad``), for the text.
    period
        Scan period, s: the last sample stands for one period.
    """

    def __init__(self, watch, position_unit: str = "m", period: float = 0.0) -> None:
        self.watch = watch
        self.period = period
        self.position_unit = position_unit
        self.upright = watch.upright
        self.region = watch.region
        self.executor = None
        self._angle = 0
        self._position = -1
        self.cycles = 0
        #: time of the last sample, s
        self.t = 0.0
        #: in the region now; the present stay is a catch; its entry, s
        self.inside = False
        self.caught = False
        self.entered_at = math.nan
        #: catches (confirmed), falls and passes so far
        self.catches = self.falls = self.passes = 0
        #: entry of the first and of the last catch (confirmed), s
        self.first_catch = self.last_catch = math.nan
        #: first and last fall, s; how long the stay the last fall ended lasted, s
        self.first_fall = self.fell_at = math.nan
        self.fell_after = 0.0
        #: peaks of the present stay (rad, position unit), from its entry and from SETTLE s after it
        self.peak_angle = 0.0
        self.peak_position = 0.0
        self.settled_angle = math.nan
        self.settled_position = math.nan
        #: the same four of the caught stay the last fall ended
        self.fallen_peaks = (0.0, 0.0, math.nan, math.nan)
        self.closest = math.inf
        #: the fault that ended the run, if one did (set by the caller after the run)
        self.fault: str | None = None

    @classmethod
    def for_profile(cls, profile) -> BalanceVerdict | None:
        """The verdict the profile's ``balance:`` section asks for (None without one)."""
        watch = profile.balance
        if watch is None:
            return None
        units = {c.name: c.unit for c in profile.io.inputs}
        return cls(watch, units.get(watch.position or "", "m"), profile.scan.period)

    # -- housekeeper interface (scan thread) -------------------------------------------
    def start(self, executor) -> None:
        self.executor = executor
        image = executor.image
        self._angle = image.input_index(self.watch.angle)
        self._position = image.input_index(self.watch.position) if self.watch.position else -1

    def on_cycle(self, n: int, t: float, image, program) -> None:
        inputs = image.inputs
        self.update(t, inputs[self._angle], inputs[self._position] if self._position >= 0 else 0.0)

    def stop(self) -> None:
        """Take the scan the program faulted in (no ``on_cycle`` saw it), then let go of the executor."""
        executor = self.executor
        if executor is not None and executor.fault_inputs_read:
            self.on_cycle(executor.cycle, executor.t, executor.image, executor.program)
        self.executor = None

    def update(self, t: float, angle: float, position: float) -> None:
        """One sample: angle (rad) and position (m or rad) at scan time ``t`` (s)."""
        error = math.remainder(angle - self.upright, TWO_PI)
        if error < 0.0:
            error = -error
        if position < 0.0:
            position = -position
        if error < self.closest:
            self.closest = error
        if error < self.region:
            if not self.inside:
                self.inside = True
                self.entered_at = t
                self.peak_angle = 0.0
                self.peak_position = 0.0
                self.settled_angle = math.nan
                self.settled_position = math.nan
                if self.cycles == 0:
                    self._catch()
            elif not self.caught and t - self.entered_at >= DWELL - _EPSILON:
                self._catch()
            if error > self.peak_angle:
                self.peak_angle = error
            if position > self.peak_position:
                self.peak_position = position
            if t - self.entered_at >= SETTLE - _EPSILON:
                if not error <= self.settled_angle:  # NaN (not yet settled) or a new peak
                    self.settled_angle = error
                if not position <= self.settled_position:
                    self.settled_position = position
        elif self.inside:
            self.inside = False
            if self.caught:
                self.caught = False
                self.falls += 1
                if self.falls == 1:
                    self.first_fall = t
                self.fell_at = t
                self.fell_after = t - self.entered_at
                self.fallen_peaks = (self.peak_angle, self.peak_position, self.settled_angle, self.settled_position)
            else:
                self.passes += 1
        self.t = t
        self.cycles += 1

    def _catch(self) -> None:
        self.caught = True
        self.catches += 1
        self.last_catch = self.entered_at
        if self.catches == 1:
            self.first_catch = self.entered_at

    # -- off the scan ------------------------------------------------------------------
    @classmethod
    def of_samples(cls, watch, t, angles, positions=None, fault: str | None = None, period: float = 0.0,
                   position_unit: str = "m") -> BalanceVerdict:
        """The verdict of recorded arrays: scan times ``t`` (s), ``angles`` (rad), ``positions`` (or None)."""
        verdict = cls(watch, position_unit, period)
        angles = angles.tolist() if hasattr(angles, "tolist") else list(angles)
        positions = positions.tolist() if hasattr(positions, "tolist") else positions
        for i, ti in enumerate(t.tolist() if hasattr(t, "tolist") else t):
            verdict.update(ti, angles[i], positions[i] if positions is not None else 0.0)
        verdict.fault = fault
        return verdict

    @classmethod
    def of_run(cls, profile, run) -> BalanceVerdict | None:
        """The verdict of a recorded run (a :class:`~rtctl.scan.session.SimulationResult`)."""
        verdict = cls.for_profile(profile)
        if verdict is None or verdict.watch.angle not in run.inputs:
            return None
        watch = verdict.watch
        return cls.of_samples(watch, run.t, run.inputs[watch.angle],
                              run.inputs.get(watch.position) if watch.position else None, run.fault,
                              verdict.period, verdict.position_unit)

    def result(self) -> dict[str, float | int | bool | str | None]:
        """The verdict as numbers (SI): outcome, catches, falls, time balanced, peaks of the last caught stay."""
        up = self.inside  # a caught stay, or one the end of the run cut short: a catch too
        first = self.entered_at if up and not self.catches else self.first_catch
        last = self.entered_at if up else self.last_catch
        caught = not math.isnan(first)
        if up:
            outcome = "fault" if self.fault else "balanced"
            peaks = (self.peak_angle, self.peak_position, self.settled_angle, self.settled_position)
            balanced = self.t + (0.0 if self.fault else self.period) - last
        elif caught:
            outcome, peaks, balanced = "fell", self.fallen_peaks, self.fell_after
        else:
            outcome, peaks, balanced = "never balanced", (None, None, math.nan, math.nan), 0.0
        position = self.watch.position is not None
        return {
            "outcome": outcome,
            "balanced_s": balanced,
            "first_catch_s": first if caught else None,
            "last_catch_s": last if caught else None,
            "falls": self.falls,
            "passes": self.passes,
            "first_fall_s": None if math.isnan(self.first_fall) else self.first_fall,
            "fell_at_s": None if math.isnan(self.fell_at) else self.fell_at,
            "fell_after_s": self.fell_after if self.falls else None,
            "max_angle_rad": peaks[0],
            "max_position": peaks[1] if position else None,
            "settled_angle_rad": None if math.isnan(peaks[2]) else peaks[2],
            "settled_position": (None if math.isnan(peaks[3]) else peaks[3]) if position else None,
            "position_unit": self.position_unit if position else None,
            "closest_angle_rad": self.closest if self.cycles else None,
            "region_rad": self.region,
            "dwell_s": DWELL,
            "end_s": self.t,
            "fault": self.fault,
        }

    def text(self) -> str:
        """One line, e.g. ``balanced for 57.3 s (caught at 2.71 s, |θ| < 30°); after the catch: largest |θ| ...``."""
        r = self.result()
        region = f"|θ| < {math.degrees(self.region):g}°"
        n = r["falls"]
        if r["outcome"] == "never balanced":
            nearest = r["closest_angle_rad"]
            closest = "" if nearest is None else f" (closest {math.degrees(nearest):.1f}°)"
            if self.passes:
                head = (f"never balanced: the pendulum passed through {region} {_times(self.passes)} but never "
                        f"stayed {DWELL:g} s{closest}")
            else:
                head = f"never balanced: the pendulum never came within {region}{closest}"
            return head + (f"; the fault at {self.t:.2f} s: {self.fault}" if self.fault else "")
        falls = f"{n} fall{'s' if n != 1 else ''}, first caught at {r['first_catch_s']:.2f} s"
        if n:
            fell = ("fell at " if n == 1 else f"fell {_times(n)}, the last at ") + \
                f"{r['fell_at_s']:.2f} s after balancing {r['fell_after_s']:.2f} s"
        if r["outcome"] == "balanced":
            if n:
                head = (f"{fell}, caught again at {r['last_catch_s']:.2f} s, balanced for {r['balanced_s']:.2f} s "
                        f"from there ({falls}, {region})")
                where = "after the last catch"
            else:
                head = f"balanced for {r['balanced_s']:.2f} s (caught at {r['last_catch_s']:.2f} s, {region})"
                where = "after the catch"
        elif r["outcome"] == "fault":
            before = f"; before it {fell}, {falls}" if n else ""
            head = (f"stopped by a fault at {self.t:.2f} s after balancing {r['balanced_s']:.2f} s "
                    f"(caught {'again ' if n else ''}at {r['last_catch_s']:.2f} s, {region}{before}): {self.fault}")
            where = "from the catch to the fault"
        else:
            head = f"{fell} (caught {'last ' if n > 1 else ''}at {r['last_catch_s']:.2f} s, {region}" + \
                (f", {falls})" if n > 1 else ")")
            where = "from the catch to the fall"
        peaks = self._peaks(r["max_angle_rad"], r["max_position"])
        if r["settled_angle_rad"] is not None:
            peaks += f"; from {SETTLE:g} s after it: {self._peaks(r['settled_angle_rad'], r['settled_position'])}"
        return f"{head}; {where}: {peaks}" + (f"; then the fault at {self.t:.2f} s: {self.fault}"
                                                 if self.fault and r["outcome"] == "fell" else "")

    def _peaks(self, angle: float, position: float | None) -> str:
        text = f"largest |θ| {math.degrees(angle):.2f}°"
        if position is not None:
            if self.position_unit == "rad":
                text += f", |{self.watch.position}| {math.degrees(position):.1f}°"
            else:
                text += f", |{self.watch.position}| {position * 1e3:.1f} mm"
        return text


def _times(n: int) -> str:
    return "once" if n == 1 else "twice" if n == 2 else f"{n} times"
