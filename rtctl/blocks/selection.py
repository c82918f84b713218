"""IEC 61131-3 selection functions SEL, MUX, LIMIT, MIN and MAX, with a NaN rule.

These are functions, not function blocks (no state, no parameters), written
where Python's own are not enough: ``min(nan, 1.0)`` is nan but
``min(1.0, nan)`` is 1.0, so Python's result depends on the argument order
when a sensor delivers NaN.  Here a NaN in any input the function reads
comes out as NaN, whatever the order, so a fault check downstream sees it;
and each is a plain comparison, faster than the built-ins in the scan.

=================================  ==============================================
rtctl                              IEC 61131-3 (Omron)
=================================  ==============================================
``select(g, in0, in1)``            SEL(G, IN0, IN1): IN1 if G else IN0 (Omron SEL)
``mux(k, inputs)``                 MUX(K, IN0, ...): inputs[K], K clamped to the
                                   ends (the standard calls K out of range an
                                   error; a scan cannot raise, so it clamps)
``limit(mn, x, mx)``               LIMIT(MN, IN, MX) (Omron LIMT)
``minimum(a, b)``, ``maximum``     MIN, MAX of two (Omron MIN/MAX take a table)
=================================  ==============================================
"""

from __future__ import annotations

from collections.abc import Sequence

_NAN = float("nan")


def select(g: bool, in0: float, in1: float) -> float:
    """SEL: ``in1`` when ``g`` is true, else ``in0``."""
    return in1 if g else in0


def mux(k: int, inputs: Sequence[float]) -> float:
    """MUX: ``inputs[k]``, ``k`` clamped to 0 .. len(inputs) - 1."""
    last = len(inputs) - 1
    return inputs[0 if k < 0 else last if k > last else k]


def limit(mn: float, x: float, mx: float) -> float:
    """LIMIT: ``x`` clamped to [mn, mx]; NaN in ``x`` stays NaN."""
    if x > mx:
        return mx
    if x < mn:
        return mn
    return x


def minimum(a: float, b: float) -> float:
    """MIN of two; NaN if either is NaN (whatever the order)."""
    if a < b:
        return a
    if b <= a:
        return b
    return _NAN


def maximum(a: float, b: float) -> float:
    """MAX of two; NaN if either is NaN (whatever the order)."""
    if a > b:
        return a
    if b >= a:
        return b
    return _NAN
