"""Register codecs: raw channel values <-> 16-bit Modbus register words.

A raw channel value (counts, command steps) travels as one register (16 bit)
or two registers (32 bit, ``word_order`` ``"big"``: high word first, the
Modbus convention; ``"little"``: low word first, as many drives store it).
Encoding rounds to the nearest integer and saturates to the type's range (a
command beyond the range is clamped, never wrapped into the opposite sign);
decoding is exact.

A :class:`RegisterLayout` resolves where and how each channel of a register
block is coded once, when the link is built; a scan then encodes or decodes
all the block's channels in one call, on plain lists, allocating nothing.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

from rtctl.errors import ConfigError

RegisterType = Literal["int16", "uint16", "int32", "uint32"]
WordOrder = Literal["big", "little"]

#: registers per value, lowest and highest encodable value
TYPES: dict[str, tuple[int, int, int]] = {
    "int16": (1, -0x8000, 0x7FFF),
    "uint16": (1, 0, 0xFFFF),
    "int32": (2, -0x80000000, 0x7FFFFFFF),
    "uint32": (2, 0, 0xFFFFFFFF),
}


def width(register_type: str) -> int:
    """Number of 16-bit registers a value of ``register_type`` occupies."""
    try:
        return TYPES[register_type][0]
    except KeyError:
        raise ConfigError(f"register type must be one of {', '.join(TYPES)}, got {register_type!r}") from None


def saturate(value: float, register_type: str) -> int:
    """Round ``value`` half away from zero and clamp it to the range of ``register_type``."""
    _, low, high = TYPES[register_type]
    number = int(value + 0.5) if value >= 0.0 else -int(-value + 0.5)
    return low if number < low else high if number > high else number


class RegisterLayout:
    """The raw values of a block's channels <-> the block's register words, every channel in one call.

    Each channel's place and coding (offset, type, word order) is resolved
    once, here: a scan's :meth:`decode` and :meth:`encode` only index words
    and do the arithmetic.

    Parameters
    ----------
    registers
        ``(offset in the block's words, register type, word order)`` of each
        channel, in channel order; raw values are in the channel's raw units.
    """

    def __init__(self, registers: Sequence[tuple[int, str, str]]) -> None:
        decoding, encoding = [], []
        for channel, (offset, register_type, word_order) in enumerate(registers):
            size = width(register_type)
            if size == 1:
                high, low = -1, offset
            elif word_order == "big":
                high, low = offset, offset + 1
            else:
                high, low = offset + 1, offset
            bits = 16 * size
            sign = 1 << (bits - 1) if register_type.startswith("int") else 0
            decoding.append((channel, high, low, sign, 1 << bits))
            encoding.append((register_type, high, low))
        self._decoding = tuple(decoding)
        self._encoding = tuple(encoding)
        #: the word offsets [first, end) the channels cover ((0, 0) for none)
        self.span = ((min(o for o, _, _ in registers), max(o + width(t) for o, t, _ in registers))
                     if registers else (0, 0))

    def decode(self, words: Sequence[int], raw: list[float]) -> None:
        """Fill ``raw[i]`` with channel ``i``'s value (exact, as a float) from ``words``."""
        for channel, high, low, sign, modulus in self._decoding:
            number = words[low] & 0xFFFF if high < 0 else (words[high] & 0xFFFF) << 16 | words[low] & 0xFFFF
            raw[channel] = float(number - modulus if number & sign else number)

    def encode(self, raw: Sequence[float], words: list[int]) -> None:
        """Write each channel's value from ``raw`` into ``words``, rounded and saturated (:func:`saturate`)."""
        for value, (register_type, high, low) in zip(raw, self._encoding):
            number = saturate(value, register_type) & 0xFFFFFFFF
            words[low] = number & 0xFFFF
            if high >= 0:
                words[high] = number >> 16
