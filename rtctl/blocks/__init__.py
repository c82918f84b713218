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
"""

from rtctl.blocks.bistables import RS, SR
from rtctl.blocks.block import Block, Range
from rtctl.blocks.calculus import Derivative, Integral
from rtctl.blocks.counters import CTD, CTU, CTUD
from rtctl.blocks.edges import F_TRIG, R_TRIG
from rtctl.blocks.filters import FirstOrderLag, MovingAverage
from rtctl.blocks.least_squares import LeastSquares
from rtctl.blocks.limits import Deadband, Hysteresis, Limit, LimitAlarm
from rtctl.blocks.pid import Pid
from rtctl.blocks.pid190 import Pid190, Pid190Words, gains_from_words, words_from_gains
from rtctl.blocks.program import BlockSet
from rtctl.blocks.pulse import PulseScaling
from rtctl.blocks.ramps import Ramp
from rtctl.blocks.scl import LinearScale, from_bcd, require_binary, signed_word, to_bcd
from rtctl.blocks.selection import limit, maximum, minimum, mux, select
from rtctl.blocks.timers import TOF, TON, TP
from rtctl.blocks.travel_guard import TRAVEL_GUARD, TravelGuard
from rtctl.blocks.zoning import Zoning, wrap_angle

#: CODESYS / IEC spellings of the blocks whose rtctl class name differs
HYSTERESIS, LIMIT, LIMITALARM, DEADBAND, RAMP, PID = Hysteresis, Limit, LimitAlarm, Deadband, Ramp, Pid
INTEGRAL, DERIVATIVE, SEL, MUX, MIN, MAX = Integral, Derivative, select, mux, minimum, maximum
SCL = LinearScale

__all__ = [
    "Block", "BlockSet", "CTD", "CTU", "CTUD", "DEADBAND", "DERIVATIVE", "Deadband", "Derivative", "FirstOrderLag",
    "F_TRIG", "HYSTERESIS", "Hysteresis", "INTEGRAL", "Integral", "LIMIT", "LIMITALARM", "LeastSquares", "Limit",
    "LimitAlarm", "LinearScale", "MAX", "MIN", "MUX", "MovingAverage", "PID", "Pid", "Pid190", "Pid190Words", "PulseScaling",
    "RAMP", "RS", "R_TRIG", "Ramp", "Range", "SCL", "SEL", "SR", "TOF", "TON", "TP", "TRAVEL_GUARD", "TravelGuard",
    "Zoning", "from_bcd",
    "gains_from_words", "limit", "maximum", "minimum", "mux", "require_binary", "select", "signed_word", "to_bcd",
    "words_from_gains", "wrap_angle",
]
