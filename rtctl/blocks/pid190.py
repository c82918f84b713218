"""Emulation of Omron's PID(190) instruction (CS/CJ/CP series), the block seed 000 runs per region.

The parameter block is :class:`~rtctl.blocks.pid190_words.Pid190Words`
(C..C+8 word for word, its table and ranges in :mod:`rtctl.blocks.pid190_words`).

Documented behaviour that is reproduced
---------------------------------------
* PV and SV are unsigned words 0..full scale, MV is unipolar 0..full scale.
  Kp = 100 % / P: with equal input and output widths that is MV counts per PV
  count, ``Kp = 1000 / proportional_band``.
* Execution: if the sampling period is not longer than the scan time the PID
  runs every scan; otherwise it runs when the accumulated scan time reaches
  the sampling period, and the remainder is carried to the next period.
* Parameters are read on the OFF->ON edge of the input, the work area is
  initialised then (no bumpless transfer) and the PID runs once at once.
  While ON, SV is taken at every execution; P, Tik, Tdk only when
  ``constant_change_enable`` is set; everything else only on the next edge.
  While OFF the MV word is held and may be written (manual operation).
* Flags: ``mv_above`` / ``mv_below`` (the greater-than / less-than flags) when
  the MV was clamped at a limit; ``sampling_error`` (the error flag) when the
  actual time since the previous execution exceeded twice the sampling
  period — the PID still runs, as the manual says.
* Out-of-range parameter words are refused (:class:`~rtctl.errors.ConfigError`
  naming the field) before anything runs or changes.

Undocumented parts: what rtctl chose
------------------------------------
* **Positional form**: MV = MV0 + Kp·(e + I + D), MV0 = 0 or 50 % of full
  scale (C+5 bit 03); e = SV' - PV for reverse operation, PV - SV' forward.
* **Integral** by rectangles of the actual execution interval h:
  I += e·h/Ti, Ti = Tik × sampling period (or × 0.1 s).
* **Derivative on PV** (no derivative kick when SV changes or at a region
  switch): D = -s·Td·ΔPV/h, s = +1 reverse / -1 forward, optionally through a
  first-order filter of time constant ``derivative_filter``·Td (0 = none, the
  default).
* **2-PID α** as Omron's "target value filter": SV' = SV filtered by
  (1 + (1-α)·Ti·s)/(1 + Ti·s), i.e. set-point weight (1-α) on the
  proportional action for SV changes and full weight on the integral; α → 0
  removes the filter (the manual: "the filter effect decreases as α
  approaches 0").  With no integral action SV' = SV.  The filter starts at SV
  on the OFF->ON edge, so a constant SV is not filtered at all.
* **Anti-windup** by conditional integration: an integral step that would
  push an MV already beyond a limit further out is not taken.
* **Bumpless option** (off by default, as the instruction has none): on the
  edge the integral is set so that the first MV equals the MV word present in
  the output (what the other region's PID last wrote, see
  :meth:`Pid190.track`).
* The MV word is rounded half up to an integer, as the instruction writes it.

Built from rtctl's blocks: the set-value filter is a
:class:`~rtctl.blocks.filters.FirstOrderLag` of time constant Ti, the
derivative a :class:`~rtctl.blocks.calculus.Derivative` of gain -s·Td and
filter time ``derivative_filter``·Td.  Plain floats and preallocated slots:
``execute`` allocates nothing.
"""

from __future__ import annotations

import math

from rtctl.blocks.block import Block, Range
from rtctl.blocks.calculus import Derivative
from rtctl.blocks.filters import FirstOrderLag
from rtctl.blocks.pid190_words import Pid190Words, gains_from_words
from rtctl.errors import ConfigError

_floor = math.floor
#: words an operator may change online, per block (``<block>.<word>`` in a program's parameters and the HMI)
ONLINE_WORDS = ("set_value", "proportional_band", "integral_constant", "derivative_constant",
                "sampling_period", "mv_lower_limit", "mv_upper_limit")
_WORD = Range(0, 65535, whole=True)


# -- the block ----------------------------------------------------------------------
class Pid190(Block):
    """One PID(190) instance: its parameter block, work area, MV word and flags.

    Its online parameters are the words of :data:`ONLINE_WORDS`, taken as the
    instruction takes a changed block (see :meth:`write_words`); writing
    ``mv_lower_limit`` or ``mv_upper_limit`` turns MV limit control on.  It
    retains nothing: the instruction initialises its work area at every
    OFF->ON edge, so its words are all that is worth keeping.

    Parameters
    ----------
    words
        The parameter block (validated here).
    bumpless
        Start from the MV word present in the output on the OFF->ON edge
        instead of the instruction's plain initialisation.
    derivative_filter
        Time constant of the derivative filter as a fraction of Td (0 = none).
    name
        Used in error messages (e.g. 'inverted region PID').
    """

    __slots__ = ("name", "bumpless", "derivative_filter", "words", "mv", "mv_above", "mv_below",
                 "sampling_error", "executed", "executions", "active", "_pending", "_sv", "_kp", "_ti",
                 "_td", "_tau", "_late", "_sign", "_weight", "_lag_weight", "_mv0", "_low", "_high", "_full",
                 "_const_change", "_integral", "_pv_rate", "_sv_filter", "_acc", "_since", "_integral_on",
                 "_derivative_on")

    def __init__(self, words: Pid190Words, *, bumpless: bool = False, derivative_filter: float = 0.0,
                 name: str = "PID(190)") -> None:
        if derivative_filter < 0.0:
            raise ConfigError(f"{name}: derivative_filter must be >= 0, got {derivative_filter}")
        self.name = name
        self.bumpless = bumpless
        self.derivative_filter = float(derivative_filter)
        self.words = words.validate(name)
        self.mv = 0.0
        self.mv_above = False
        self.mv_below = False
        self.sampling_error = False
        self.executed = False
        self.executions = 0
        #: True while the input is ON
        self.active = False
        self._pending = False
        self._integral = 0.0
        #: the derivative on PV, -s·Td·dPV/dt through a lag of derivative_filter·Td (Td, filter set at each load)
        self._pv_rate = Derivative(0.0, 0.0, name=f"{name} derivative")
        self._derivative_on = False
        #: the 2-PID set-value filter's lag, time constant Ti
        self._sv_filter = FirstOrderLag(0.0, name=f"{name} set-value filter")
        self._acc = 0.0
        self._since = 0.0
        self._load_all(self.words)

    # -- parameters ----------------------------------------------------------------
    ranges = {word: _WORD for word in ONLINE_WORDS}

    def parameters(self) -> dict[str, float]:
        words = self.words
        return {word: float(getattr(words, word)) for word in ONLINE_WORDS}

    def check_parameter(self, name: str, value: float) -> float:
        self._changed_words(name, value)
        return float(value)

    def set_parameter(self, name: str, value: float) -> None:
        self.write_words(self._changed_words(name, value))

    def _changed_words(self, name: str, value: float) -> Pid190Words:
        """The parameter block with one online word changed, validated (ConfigError naming the word)."""
        if name not in ONLINE_WORDS:
            raise ConfigError(f"{self.name}: no online parameter {name!r}; it has {sorted(ONLINE_WORDS)}")
        if not math.isfinite(value) or value != int(value):
            raise ConfigError(f"{self.name}: {name} is a PID(190) word, expected a whole number, found {value}")
        changes = {name: int(value)}
        if name in ("mv_lower_limit", "mv_upper_limit"):
            changes["mv_limit_control"] = True
        return self.words.replace(**changes).validate(self.name)

    def write_words(self, words: Pid190Words) -> None:
        """Write a new parameter block; it takes effect as the instruction would (see module doc).

        Raises ConfigError, and changes nothing, if a word is out of range.
        """
        self.words = words.validate(self.name)
        self._pending = True

    def track(self, mv: float) -> None:
        """Write the MV word while the input is OFF (manual MV; the bumpless start takes it up)."""
        self.mv = mv

    def _load_all(self, w: Pid190Words) -> None:
        self._full = float(w.full_scale)
        self._tau = w.sampling_period_s
        #: an execution this late (s, twice the sampling period) sets the sampling error flag
        self._late = 2.0 * self._tau
        self._sign = 1.0 if w.operation == "reverse" else -1.0
        #: the weights of the set value and of its lag in the 2-PID target: 1 - alpha, and 1 minus that (1)
        self._weight = 1.0 - w.alpha_value
        self._lag_weight = 1.0 - self._weight
        self._mv0 = 0.5 * self._full if w.zero_deviation_mv == "50%" else 0.0
        if w.mv_limit_control:
            self._low, self._high = float(w.mv_lower_limit), float(w.mv_upper_limit)
        else:
            self._low, self._high = 0.0, self._full
        self._const_change = w.constant_change_enable
        self._load_running(w, constants=True)
        self._pending = False

    def _load_running(self, w: Pid190Words, constants: bool) -> None:
        self._sv = float(w.set_value)
        if constants:
            kp, ti, td = gains_from_words(w)
            self._kp, self._ti, self._td = kp, ti, td
            self._integral_on = ti != math.inf
            self._sv_filter.time_constant = ti if self._integral_on else 0.0
            if td > 0.0 and not self._derivative_on:
                self._pv_rate.reset()  # switched on: rates from the next sample on
            self._derivative_on = td > 0.0
            self._pv_rate.gain = -self._sign * td
            self._pv_rate.filter_time = self.derivative_filter * td

    # -- the scan ---------------------------------------------------------------------
    def execute(self, on: bool, pv: float, dt: float) -> float:
        """Run the instruction for one scan; returns the MV word (counts).

        Parameters
        ----------
        on
            The execution condition (input) of the instruction this scan.
        pv
            PV word, counts (clamped to 0..full scale).
        dt
            Time since the previous scan, s.
        """
        self.executed = False
        if not on:
            self.active = False
            return self.mv
        full = self._full
        if pv < 0.0:
            pv = 0.0
        elif pv > full:
            pv = full
        if not self.active:
            self.active = True
            self._start(pv)
            h = 0.0
        else:
            since = self._since + dt
            tau = self._tau
            if tau <= dt:
                self._acc = 0.0
            else:
                acc = self._acc + dt
                if acc < tau * (1.0 - 1e-9):
                    self._acc, self._since = acc, since
                    return self.mv
                acc -= tau
                self._acc = 0.0 if acc < 0.0 else acc
            h = since
            self._since = 0.0
            self.sampling_error = h > self._late
            if self._pending:
                self._load_running(self.words, self._const_change)
                self._pending = False
        # one execution, h s after the previous one (0 at the OFF->ON edge)
        sv = self._sv
        if self._integral_on:
            lag = self._sv_filter.y
            if h > 0.0 and lag != sv:  # settled on SV, the lag stays there exactly: no update to run
                lag = self._sv_filter.update(sv, h)
            target = self._weight * sv + self._lag_weight * lag
            error = self._sign * (target - pv)
            step = error * h / self._ti if h > 0.0 else 0.0
        else:
            error = self._sign * (sv - pv)
            step = 0.0
        derivative = self._pv_rate.update(pv, h) if self._derivative_on else self._pv_rate.y
        kp = self._kp
        u = self._mv0 + kp * (error + self._integral + step + derivative)
        high = self._high
        low = self._low
        above = u > high
        below = u < low
        if (above and step > 0.0) or (below and step < 0.0):
            u -= kp * step
        else:
            self._integral += step
        self.mv_above = above
        self.mv_below = below
        if u > high:
            u = high
        elif u < low:
            u = low
        self.mv = mv = float(_floor(u + 0.5))
        self.executed = True
        self.executions += 1
        return mv

    def _start(self, pv: float) -> None:
        self._load_all(self.words)
        self._acc = 0.0
        self._since = 0.0
        self._pv_rate.reset()
        self._pv_rate.update(pv, 0.0)  # the first sample: no rate yet
        self._sv_filter.reset(self._sv)
        self.sampling_error = False
        if self.bumpless:
            error = self._sign * (self._sv - pv)
            self._integral = (self.mv - self._mv0) / self._kp - error
        else:
            self._integral = 0.0

    # -- inspection ----------------------------------------------------------------------
    @property
    def gains(self) -> tuple[float, float, float]:
        """Active (Kp, Ti, Td): counts/count, s, s."""
        return self._kp, self._ti, self._td

    @property
    def integral(self) -> float:
        """Integral term, PV counts (MV contribution = Kp × this)."""
        return self._integral

    @property
    def derivative(self) -> float:
        """Derivative term, PV counts (MV contribution = Kp × this)."""
        return self._pv_rate.y
