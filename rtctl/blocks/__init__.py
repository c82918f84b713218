"""rtctl's function-block library: IEC 61131-3 standard blocks, a complete PID, Omron PID(190), SCL, pulse output, RLS.

``from rtctl.blocks import TON`` or ``from rtctl.api import blocks``.  Every
block is a small class with ``__slots__``, one instance per use, called once
per scan with ``update(...)`` (returning its main output; the others are
attributes), on the scan's ``t`` / ``dt`` and never a wall clock, allocating
nothing.  Every block has ``parameters()`` / ``set_parameter(name, value)``
(ranges checked before anything changes) and ``retained()`` /
``restore(values)`` (:mod:`rtctl.blocks.block`); a program reaches all of its
blocks by ``block.parameter`` through :class:`BlockSet`.  docs/blocks.md
lists every block with its inputs, outputs, parameters and units.

Each name is imported from its module on first use, so a program that uses
one block (``from rtctl.blocks.limits import Limit``) loads that module, not
the whole library.
"""

from __future__ import annotations

import importlib
from typing import Any

#: module of this package -> the names it exports here
_MODULES = {
    "bistables": ("RS", "SR"),
    "block": ("Block", "Range"),
    "calculus": ("Derivative", "Integral"),
    "counters": ("CTD", "CTU", "CTUD"),
    "edges": ("F_TRIG", "R_TRIG"),
    "filters": ("FirstOrderLag", "MovingAverage"),
    "least_squares": ("LeastSquares",),
    "limits": ("Deadband", "Hysteresis", "Limit", "LimitAlarm"),
    "pid": ("Pid",),
    "pid190": ("Pid190",),
    "pid190_words": ("Pid190Words", "gains_from_words", "words_from_gains"),
    "program": ("BlockSet",),
    "pulse": ("PulseScaling",),
    "ramps": ("Ramp",),
    "scl": ("LinearScale", "from_bcd", "require_binary", "signed_word", "to_bcd"),
    "selection": ("limit", "maximum", "minimum", "mux", "select"),
    "timers": ("TOF", "TON", "TP"),
    "travel_guard": ("TRAVEL_GUARD", "TravelGuard"),
    "zoning": ("Zoning", "wrap_angle"),
}
#: CODESYS / IEC spellings of the blocks whose rtctl class name differs
_ALIASES = {"HYSTERESIS": "Hysteresis", "LIMIT": "Limit", "LIMITALARM": "LimitAlarm", "DEADBAND": "Deadband",
            "RAMP": "Ramp", "PID": "Pid", "INTEGRAL": "Integral", "DERIVATIVE": "Derivative", "SEL": "select",
            "MUX": "mux", "MIN": "minimum", "MAX": "maximum", "SCL": "LinearScale"}
_HOME = {name: module for module, names in _MODULES.items() for name in names}

__all__ = sorted([*_HOME, *_ALIASES])


def __getattr__(name: str) -> Any:
    target = _ALIASES.get(name, name)
    if target not in _HOME:
        raise AttributeError(f"module 'rtctl.blocks' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"rtctl.blocks.{_HOME[target]}"), target)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
