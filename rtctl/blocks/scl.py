"""SCL-style two-point linear scaling, as the Omron scaling instructions do it.

SCL(194) (CS/CJ/CP instruction reference) maps a source word S onto a result
R along the line through two points (As, Ar) and (Bs, Br)::

    R = Br - (Br - Ar) / (Bs - As) * (Bs - S)

The result is rounded to the nearest integer and clamped to the result range
(0000..9999 for SCL(194)); a negative slope gives reverse scaling; As = Bs is
an error.  SCL(194) writes **BCD** (1234 is stored as 0x1234), so its result
must not be fed to PID(190), which takes binary: :class:`LinearScale` built
with ``bcd=True`` says so (``binary`` is False) and
:func:`require_binary` refuses it at build time.

rtctl's programs use the same arithmetic with binary results and a result
range of their choosing (PID(190) wants 0..2**bits - 1).  Ties round half up
(``floor(y + 0.5)``), which is what "rounded to the nearest integer" means for
the unsigned results these instructions produce; for negative results the
same rule is applied to the magnitude (half away from zero).

Plain floats, no allocation per call: safe in the scan.
"""

from __future__ import annotations

import math

from rtctl.blocks.block import Block
from rtctl.errors import ConfigError

#: rounding threshold: half a count, less a hair so that an exact .5 computed in
#: binary floating point (2047.4999999999998) rounds up as the PLC's exact arithmetic does
_HALF = 0.5 + 1e-9
_floor = math.floor
#: SCL(194)'s result range (unsigned BCD, four digits)
BCD_RANGE = (0.0, 9999.0)


class LinearScale(Block):
    """Two-point linear scaling with optional rounding and clamping.

    Parameters
    ----------
    source_a, result_a, source_b, result_b
        The two points (As, Ar) and (Bs, Br), in source and result units.
    result_range
        (low, high) the result is clamped to; None = no clamping.
    rounding
        Round the result to the nearest integer (half away from zero).
    bcd
        The SCL(194) variant: the result range is 0..9999 and
        :meth:`word` returns the BCD-coded word; ``binary`` is False.
    name
        What the scaling is for, used in error messages.
    """

    __slots__ = ("source_a", "result_a", "slope", "low", "high", "rounding", "bcd", "name")

    def __init__(self, source_a: float, result_a: float, source_b: float, result_b: float, *,
                 result_range: tuple[float, float] | None = None, rounding: bool = True,
                 bcd: bool = False, name: str = "scaling") -> None:
        if source_a == source_b:
            raise ConfigError(f"{name}: the two source points are equal ({source_a}); "
                              "SCL needs As != Bs")
        if bcd:
            low, high = BCD_RANGE if result_range is None else result_range
            if low < BCD_RANGE[0] or high > BCD_RANGE[1]:
                raise ConfigError(f"{name}: a BCD result range must lie in 0..9999, got {result_range}")
        elif result_range is None:
            low, high = -math.inf, math.inf
        else:
            low, high = result_range
        if low > high:
            raise ConfigError(f"{name}: result range low {low} > high {high}")
        self.source_a = float(source_a)
        self.result_a = float(result_a)
        self.slope = (float(result_b) - float(result_a)) / (float(source_b) - float(source_a))
        self.low = float(low)
        self.high = float(high)
        self.rounding = rounding
        self.bcd = bcd
        self.name = name

    @property
    def binary(self) -> bool:
        """True when the result is plain binary (what PID(190) accepts)."""
        return not self.bcd

    def update(self, source: float) -> float:
        """Scale one value: linear map, then rounding, then clamping (also ``scale(source)``)."""
        y = self.result_a + (source - self.source_a) * self.slope
        if self.rounding:
            y = float(_floor(y + _HALF)) if y >= 0.0 else -float(_floor(-y + _HALF))
        if y < self.low:
            return self.low
        if y > self.high:
            return self.high
        return y

    __call__ = update

    def word(self, source: float) -> int:
        """The result word as the PLC stores it: binary, or BCD-coded for the SCL(194) variant."""
        value = int(self(source))
        return to_bcd(value) if self.bcd else value

    def inverse(self, *, rounding: bool = False, result_range: tuple[float, float] | None = None,
                name: str | None = None) -> LinearScale:
        """The scaling the other way (result -> source) through the same two points."""
        result_b = self.result_a + self.slope
        return LinearScale(self.result_a, self.source_a, result_b, self.source_a + 1.0,
                           result_range=result_range, rounding=rounding,
                           name=name or f"{self.name} (inverse)")


def to_bcd(value: int) -> int:
    """Four-digit BCD coding of 0..9999: 1234 -> 0x1234."""
    if not 0 <= value <= 9999:
        raise ValueError(f"BCD needs 0..9999, got {value}")
    return int(str(value), 16)


def from_bcd(word: int) -> int:
    """Decode a four-digit BCD word: 0x1234 -> 1234; raises ValueError for a non-BCD nibble."""
    text = f"{word:04X}"
    if not text.isdigit():
        raise ValueError(f"word 0x{word:04X} is not BCD")
    return int(text)


#: 2**(bits - 1) for each word width ``bits`` 1..64, worked out once (the scan reads a word every cycle)
_SIGN_BIT = (math.nan,) + tuple(float(1 << (bits - 1)) for bits in range(1, 65))


def signed_word(word: float, bits: int = 16) -> float:
    """Two's-complement reading of an unsigned ``bits``-wide word (0xF448 -> -3000 for 16 bits), bits 1..64.

    Values already negative, or below 2**(bits-1), are returned unchanged, so
    a transport that delivers signed numbers passes straight through.
    """
    half = _SIGN_BIT[bits]
    if word >= half:
        return word - 2.0 * half
    return word


def require_binary(scale: LinearScale, consumer: str = "PID(190)") -> None:
    """Raise ConfigError if ``scale`` is the BCD (SCL(194)) variant: PID(190) takes binary."""
    if scale.bcd:
        raise ConfigError(f"{scale.name}: SCL(194) writes BCD and {consumer} takes binary; "
                          "use the binary scaling (bcd: false) for the PID's input")
