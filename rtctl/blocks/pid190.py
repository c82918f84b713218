"""Emulation of Omron's PID(190) instruction (CS/CJ/CP series), the block seed 000 runs per region.

The parameter block (:class:`Pid190Words`) is the instruction's C..C+8, word
for word, so values move between rtctl and a CP1H unchanged:

====  =========================  ==========================================================
word  field                      range
====  =========================  ==========================================================
C     ``set_value`` SV           0 .. 2**bits - 1 (binary)
C+1   ``proportional_band`` P    1 .. 9999 (0.1 % .. 999.9 %, 0.1 % units)
C+2   ``integral_constant`` Tik  1 .. 8191, or 9999 = no integral action
C+3   ``derivative_constant`` Tdk  0 .. 8191, 0 = no derivative action
C+4   ``sampling_period``        1 .. 9999 (10 ms .. 99.99 s, 10 ms units)
C+5   bit 00 ``operation``       0 reverse (MV rises when PV < SV), 1 forward
      bit 01 ``constant_change_enable``  P, Tik, Tdk also taken while the input is ON
      bit 03 ``zero_deviation_mv``       MV at zero deviation: 0 % or 50 % of full scale
      bits 04-15 ``alpha``       2-PID α: 000 hex = 0.65, 100..163 hex = 0.00 .. 0.99
C+6   bits 00-03 / 08-11 ``bits``  output / input range 8 .. 16 bits (code bits - 8, equal)
      bits 04-07 ``time_unit``   1: Tik, Tdk in sampling-period multiples; 9: in 100 ms units
      bit 12 ``mv_limit_control``  clamp MV to C+7 .. C+8
C+7   ``mv_lower_limit``         0 .. full scale
C+8   ``mv_upper_limit``         0 .. full scale, >= lower
====  =========================  ==========================================================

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

import dataclasses
import math
from dataclasses import dataclass
from typing import Literal

from rtctl.blocks.block import Block, Range
from rtctl.blocks.calculus import Derivative
from rtctl.blocks.filters import FirstOrderLag
from rtctl.errors import ConfigError
from rtctl.profile.fields import number, option

_floor = math.floor
NO_INTEGRAL = 9999
#: words an operator may change online, per block (``<block>.<word>`` in a program's parameters and the HMI)
ONLINE_WORDS = ("set_value", "proportional_band", "integral_constant", "derivative_constant",
                "sampling_period", "mv_lower_limit", "mv_upper_limit")
_WORD = Range(0, 65535, whole=True)
#: C+5 bits 04-15 code for the default α = 0.65
ALPHA_DEFAULT_CODE = 0x000
_TIME_UNIT_CODES = {"sampling-period": 1, "100ms": 9}
_TIME_UNIT_NAMES = {code: name for name, code in _TIME_UNIT_CODES.items()}


@dataclass(frozen=True)
class Pid190Words:
    """The PID(190) parameter block C..C+8 (see the module table)."""

    set_value: int = number(0, minimum=0, maximum=65535, doc="C: SV, binary, 0..full scale")
    proportional_band: int = number(1000, doc="C+1: P in 0.1 % units, 1..9999 (1000 = 100 %, Kp = 1)")
    integral_constant: int = number(NO_INTEGRAL, doc="C+2: Tik 1..8191, 9999 = no integral")
    derivative_constant: int = number(0, doc="C+3: Tdk 0..8191, 0 = no derivative")
    sampling_period: int = number(1, doc="C+4: sampling period in 10 ms units, 1..9999")
    operation: Literal["reverse", "forward"] = option("reverse", doc="C+5 bit 00")
    constant_change_enable: bool = option(False, doc="C+5 bit 01: take P, Tik, Tdk while ON")
    zero_deviation_mv: Literal["0%", "50%"] = option("0%", doc="C+5 bit 03: MV at zero deviation")
    alpha: int = number(ALPHA_DEFAULT_CODE, doc="C+5 bits 04-15: 000 hex = 0.65, 100..163 hex = 0.00..0.99")
    bits: int = number(12, doc="C+6: input and output range, 8..16 bits")
    time_unit: Literal["sampling-period", "100ms"] = option("sampling-period", doc="C+6 bits 04-07")
    mv_limit_control: bool = option(False, doc="C+6 bit 12: clamp MV to C+7..C+8")
    mv_lower_limit: int = number(0, doc="C+7: MV lower limit, 0..full scale")
    mv_upper_limit: int = number(0, doc="C+8: MV upper limit, 0..full scale")

    # -- derived -----------------------------------------------------------------
    @property
    def full_scale(self) -> int:
        """2**bits - 1, counts."""
        return (1 << self.bits) - 1

    @property
    def alpha_value(self) -> float:
        """The 2-PID α the code stands for."""
        return 0.65 if self.alpha == ALPHA_DEFAULT_CODE else (self.alpha - 0x100) / 100.0

    @property
    def sampling_period_s(self) -> float:
        """Sampling period, s."""
        return self.sampling_period * 0.01

    @property
    def constant_unit_s(self) -> float:
        """Seconds per unit of Tik and Tdk."""
        return self.sampling_period_s if self.time_unit == "sampling-period" else 0.1

    def validate(self, name: str = "PID(190)") -> Pid190Words:
        """Check every word against the instruction's ranges; raise ConfigError naming the field."""

        def bad(field: str, expected: str) -> ConfigError:
            return ConfigError(f"{name}: {field} = {getattr(self, field)!r} is out of range; "
                               f"PID(190) accepts {expected}")

        if not isinstance(self.bits, int) or not 8 <= self.bits <= 16:
            raise bad("bits", "an input/output range of 8..16 bits")
        full = self.full_scale
        if not 0 <= self.set_value <= full:
            raise bad("set_value", f"0..{full} for {self.bits}-bit data")
        if not 1 <= self.proportional_band <= 9999:
            raise bad("proportional_band", "1..9999 (0.1 %..999.9 %)")
        if not (1 <= self.integral_constant <= 8191 or self.integral_constant == NO_INTEGRAL):
            raise bad("integral_constant", "1..8191, or 9999 for no integral action")
        if not 0 <= self.derivative_constant <= 8191:
            raise bad("derivative_constant", "0..8191 (0 = no derivative action)")
        if not 1 <= self.sampling_period <= 9999:
            raise bad("sampling_period", "1..9999 (10 ms units, 0.01..99.99 s)")
        if self.operation not in ("reverse", "forward"):
            raise bad("operation", "'reverse' or 'forward'")
        if self.zero_deviation_mv not in ("0%", "50%"):
            raise bad("zero_deviation_mv", "'0%' or '50%'")
        if not (self.alpha == ALPHA_DEFAULT_CODE or 0x100 <= self.alpha <= 0x163):
            raise bad("alpha", "000 hex (α = 0.65) or 100..163 hex (α = 0.00..0.99)")
        if self.time_unit not in _TIME_UNIT_CODES:
            raise bad("time_unit", "'sampling-period' (code 1) or '100ms' (code 9)")
        if self.mv_limit_control:
            if not 0 <= self.mv_lower_limit <= full:
                raise bad("mv_lower_limit", f"0..{full}")
            if not self.mv_lower_limit <= self.mv_upper_limit <= full:
                raise bad("mv_upper_limit", f"mv_lower_limit ({self.mv_lower_limit})..{full}")
        return self

    def replace(self, **changes) -> Pid190Words:
        """A copy with some words changed (validate it before use)."""
        return dataclasses.replace(self, **changes)

    # -- the raw block, as typed into CX-Programmer ------------------------------
    def words(self) -> list[int]:
        """C..C+8 as nine 16-bit words."""
        c5 = ((1 if self.operation == "forward" else 0)
              | (2 if self.constant_change_enable else 0)
              | (8 if self.zero_deviation_mv == "50%" else 0)
              | (self.alpha << 4))
        code = self.bits - 8
        c6 = code | (_TIME_UNIT_CODES[self.time_unit] << 4) | (code << 8) | (
            0x1000 if self.mv_limit_control else 0)
        return [self.set_value, self.proportional_band, self.integral_constant,
                self.derivative_constant, self.sampling_period, c5, c6,
                self.mv_lower_limit, self.mv_upper_limit]

    @classmethod
    def from_words(cls, block: list[int], name: str = "PID(190)") -> Pid190Words:
        """Decode C..C+8 (nine words); raises ConfigError for an invalid block."""
        if len(block) != 9:
            raise ConfigError(f"{name}: a parameter block is 9 words (C..C+8), got {len(block)}")
        c5, c6 = block[5], block[6]
        out_code, unit_code, in_code = c6 & 0xF, (c6 >> 4) & 0xF, (c6 >> 8) & 0xF
        if out_code != in_code:
            raise ConfigError(f"{name}: C+6 input range code {in_code} != output range code {out_code}; "
                              "PID(190) uses the same width for both")
        if unit_code not in _TIME_UNIT_NAMES:
            raise ConfigError(f"{name}: C+6 bits 04-07 = {unit_code}; expected 1 or 9 (time_unit)")
        return cls(set_value=block[0], proportional_band=block[1], integral_constant=block[2],
                   derivative_constant=block[3], sampling_period=block[4],
                   operation="forward" if c5 & 1 else "reverse",
                   constant_change_enable=bool(c5 & 2),
                   zero_deviation_mv="50%" if c5 & 8 else "0%",
                   alpha=(c5 >> 4) & 0xFFF, bits=in_code + 8,
                   time_unit=_TIME_UNIT_NAMES[unit_code],
                   mv_limit_control=bool(c6 & 0x1000),
                   mv_lower_limit=block[7], mv_upper_limit=block[8]).validate(name)


# -- (Kp, Ti, Td) <-> words --------------------------------------------------------
def words_from_gains(kp: float, ti: float | None, td: float, *, sampling_period: float = 0.01,
                     time_unit: str = "sampling-period", name: str = "PID(190)",
                     **other) -> Pid190Words:
    """Parameter block for gains in the PLC's own units.

    Parameters
    ----------
    kp
        Proportional gain, MV counts per PV count (dimensionless); P = 1000/Kp.
    ti
        Integral time, s; None or inf = no integral action (Tik = 9999).
    td
        Derivative time, s; 0 = none.
    sampling_period
        s, a multiple of 10 ms.
    time_unit
        Unit of Tik/Tdk: 'sampling-period' or '100ms'.
    other
        Further fields of :class:`Pid190Words` (set_value, operation, bits ...).

    Raises
    ------
    ConfigError
        When a word falls outside the instruction's range; the message names
        the field and the gain it came from.
    """
    if not kp > 0.0:
        raise ConfigError(f"{name}: proportional gain Kp = {kp} must be > 0 (P = 1000/Kp)")
    period_word = _round_half_up(sampling_period / 0.01)
    if abs(period_word * 0.01 - sampling_period) > 1e-9 * max(1.0, sampling_period):
        raise ConfigError(f"{name}: sampling_period {sampling_period} s is not a multiple of 10 ms")
    unit = period_word * 0.01 if time_unit == "sampling-period" else 0.1
    band = _round_half_up(1000.0 / kp)
    if not 1 <= band <= 9999:
        raise ConfigError(f"{name}: proportional_band = {band} (from Kp = {kp:g}) is outside 1..9999; "
                          "PID(190) covers Kp = 0.1..1000")
    if ti is None or math.isinf(ti):
        tik = NO_INTEGRAL
    else:
        tik = _round_half_up(ti / unit)
        if not 1 <= tik <= 8191:
            raise ConfigError(f"{name}: integral_constant Tik = {tik} (from Ti = {ti:g} s in units of "
                              f"{unit:g} s) is outside 1..8191")
    tdk = _round_half_up(td / unit)
    if not 0 <= tdk <= 8191:
        raise ConfigError(f"{name}: derivative_constant Tdk = {tdk} (from Td = {td:g} s in units of "
                          f"{unit:g} s) is outside 0..8191")
    return Pid190Words(proportional_band=band, integral_constant=tik, derivative_constant=tdk,
                       sampling_period=period_word, time_unit=time_unit, **other).validate(name)


def gains_from_words(words: Pid190Words) -> tuple[float, float, float]:
    """(Kp, Ti, Td) of a block: Kp in MV counts per PV count, Ti and Td in s (Ti = inf: no integral)."""
    unit = words.constant_unit_s
    ti = math.inf if words.integral_constant == NO_INTEGRAL else words.integral_constant * unit
    return 1000.0 / words.proportional_band, ti, words.derivative_constant * unit


def _round_half_up(x: float) -> int:
    return int(math.floor(x + 0.5))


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
                 "_td", "_tau", "_sign", "_weight", "_mv0", "_low", "_high", "_full", "_const_change",
                 "_integral", "_pv_rate", "_sv_filter", "_acc", "_since", "_integral_on", "_derivative_on")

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
        self._sign = 1.0 if w.operation == "reverse" else -1.0
        self._weight = 1.0 - w.alpha_value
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
            self.sampling_error = h > 2.0 * tau
            if self._pending:
                self._load_running(self.words, self._const_change)
                self._pending = False
        # one execution, h s after the previous one (0 at the OFF->ON edge)
        sv = self._sv
        if self._integral_on:
            lag = self._sv_filter.y
            if h > 0.0 and lag != sv:  # settled on SV, the lag stays there exactly: no update to run
                lag = self._sv_filter.update(sv, h)
            weight = self._weight
            target = weight * sv + (1.0 - weight) * lag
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
