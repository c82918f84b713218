"""Quantities with units, as written in profiles: ``"1 ms"``, ``"45 deg"``, ``"7500 Hz"``.

A bare number is taken as already in the SI unit of the field.  A string is a
number followed by a unit symbol; it is converted to SI.  Only units whose
dimension matches the field are accepted, so ``period: 45 deg`` is an error.
"""

from __future__ import annotations

import math
import re

#: dimension -> {symbol: factor to SI}
UNITS: dict[str, dict[str, float]] = {
    "s": {"s": 1.0, "ms": 1e-3, "us": 1e-6, "µs": 1e-6, "ns": 1e-9, "min": 60.0},
    "Hz": {"Hz": 1.0, "kHz": 1e3, "MHz": 1e6},
    "rad": {"rad": 1.0, "deg": math.pi / 180.0, "mrad": 1e-3, "rev": 2 * math.pi},
    "rad/s": {"rad/s": 1.0, "deg/s": math.pi / 180.0, "rpm": 2 * math.pi / 60.0},
    "m": {"m": 1.0, "mm": 1e-3, "cm": 1e-2, "um": 1e-6},
    "m/s": {"m/s": 1.0, "mm/s": 1e-3},
    "m/s^2": {"m/s^2": 1.0, "mm/s^2": 1e-3},
    "kg": {"kg": 1.0, "g": 1e-3},
    "V": {"V": 1.0, "mV": 1e-3},
    "A": {"A": 1.0, "mA": 1e-3},
    "ohm": {"ohm": 1.0, "Ω": 1.0, "mohm": 1e-3},
    "H": {"H": 1.0, "mH": 1e-3},
    "N": {"N": 1.0},
    "N*m": {"N*m": 1.0, "Nm": 1.0},
    "N*m/A": {"N*m/A": 1.0, "Nm/A": 1.0},
    "V*s/rad": {"V*s/rad": 1.0, "Vs/rad": 1.0},
    "kg*m^2": {"kg*m^2": 1.0, "kgm^2": 1.0},
    "kg/s": {"kg/s": 1.0},
    "N*m*s/rad": {"N*m*s/rad": 1.0, "Nms/rad": 1.0},
    "baud": {"baud": 1.0, "bit/s": 1.0, "kbit/s": 1e3, "Mbit/s": 1e6},
    "B": {"B": 1.0, "kB": 1e3, "MB": 1e6, "GB": 1e9, "KiB": 2.0 ** 10, "MiB": 2.0 ** 20, "GiB": 2.0 ** 30},
    "1": {"": 1.0, "%": 1e-2},
}

_ANY: dict[str, float] = {"": 1.0}
for _table in UNITS.values():
    for _symbol, _factor in _table.items():
        _ANY.setdefault(_symbol, _factor)

_QUANTITY = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(\S*)\s*$")


def parse_quantity(value: object, dimension: str) -> float:
    """Convert ``value`` (a number or ``"<number> <unit>"``) to SI for ``dimension``.

    ``dimension`` ``"any"`` accepts a unit of any dimension (for mappings such as
    initial states, whose entries differ in dimension).  A number without a unit
    is taken as SI.

    Raises
    ------
    ValueError
        With a message saying which units the dimension accepts, or for a
        value that is not finite (NaN, +-inf, or a number such as ``1e400``
        that overflows to inf).
    """
    if isinstance(value, bool):
        raise ValueError(f"a quantity in {dimension}, got a boolean")
    if isinstance(value, (int, float)):
        try:
            return _finite(float(value), value)
        except OverflowError:
            digits = int(value.bit_length() * 0.30103) + 1
            raise ValueError(f"a finite number, got an integer of about {digits} digits") from None
    if not isinstance(value, str):
        raise ValueError(f"a quantity in {dimension}, got {type(value).__name__}")
    match = _QUANTITY.match(value)
    table = UNITS.get(dimension, {})
    if match is None:
        example = next(iter(table), "ms")
        raise ValueError(f"a quantity like '10 {example}', got {value!r}")
    number, symbol = match.groups()
    if symbol == "" or dimension == "any":
        factor = _ANY.get(symbol)
        if factor is None:
            raise ValueError(f"a known unit, got {symbol!r} in {value!r}")
        return _finite(_si(number, factor), value)
    if symbol not in table:
        accepted = ", ".join(s or "(none)" for s in table)
        raise ValueError(f"a unit of {dimension} ({accepted}), got {symbol or 'no unit'!r} in {value!r}")
    return _finite(_si(number, table[symbol]), value)


def _finite(si: float, value: object) -> float:
    """``si``, or ValueError for NaN and +-inf (a literal ``.nan``/``.inf``, or ``1e400`` overflowing)."""
    if not math.isfinite(si):
        raise ValueError(f"a finite number, got {value!r}")
    return si


def _si(number: str, factor: float) -> float:
    """number x factor, rounded to 15 significant digits so '100 us' is exactly 1e-4."""
    return float(f"{float(number) * factor:.15g}")


def format_quantity(value: float, dimension: str) -> str:
    """Format an SI value with a readable unit of its dimension (for reports)."""
    if dimension == "s":
        for symbol, factor in (("s", 1.0), ("ms", 1e-3), ("us", 1e-6)):
            if abs(value) >= factor or symbol == "us":
                return f"{value / factor:.6g} {symbol}"
    if dimension == "rad":
        return f"{math.degrees(value):.6g} deg"
    return f"{value:.6g} {dimension}"


def unit_factor(symbol: str, dimension: str) -> float:
    """SI value of one ``symbol`` of ``dimension`` (``unit_factor("mm", "m")`` = 0.001); ``""`` is SI.

    ``dimension`` ``"any"`` accepts a symbol of any dimension.  Raises
    ValueError naming the symbols the dimension has.
    """
    if symbol == "":
        return 1.0
    table = _ANY if dimension == "any" else UNITS.get(dimension, {})
    if symbol not in table:
        raise ValueError(f"a unit of {dimension} ({', '.join(s for s in table if s) or 'none'}), got {symbol!r}")
    return table[symbol]
