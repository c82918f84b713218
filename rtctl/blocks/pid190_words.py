"""The parameter block of Omron's PID(190) instruction, C..C+8 word for word, and gains <-> words.

:class:`Pid190Words` is the instruction's C..C+8, word for word, so values
move between rtctl and a CP1H unchanged:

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

Out-of-range words are refused (:class:`~rtctl.errors.ConfigError` naming
the field).  :func:`words_from_gains` and :func:`gains_from_words` convert
between the block and (Kp, Ti, Td) in the PLC's units (MV counts per PV
count, s).  The instruction itself is :mod:`rtctl.blocks.pid190`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Literal

from rtctl.errors import ConfigError
from rtctl.profile.fields import number, option

NO_INTEGRAL = 9999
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
