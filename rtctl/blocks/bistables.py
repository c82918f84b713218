"""IEC 61131-3 bistables SR (set dominant) and RS (reset dominant); CX-Programmer's KEEP is RS-like.

IEC 61131-3 table 43::

    SR:  Q1 := S1 OR (NOT R AND Q1);       set wins when both are on
    RS:  Q1 := NOT R1 AND (S OR Q1);       reset wins when both are on

Omron's KEEP(011) (set input S, reset input R, reset priority) behaves as RS.
Q1 starts false; it is the block's retained state (``q``, 0/1), as a KEEP
bit in the holding area survives a power cycle on a PLC.
"""

from __future__ import annotations

from typing import ClassVar

from rtctl.blocks.block import SWITCH, Block, Range


class _Bistable(Block):
    __slots__ = ("name", "q")
    retained_ranges: ClassVar[dict[str, Range]] = {"q": SWITCH}

    def __init__(self, *, name: str = "") -> None:
        self.name = name or type(self).__name__
        self.q = False

    def reset(self) -> None:
        """Q1 false."""
        self.q = False

    def _restore(self, values) -> None:
        if "q" in values:
            self.q = values["q"] == 1.0


class SR(_Bistable):
    """Set-dominant latch: ``q = sr.update(set_, reset)``."""

    __slots__ = ()

    def update(self, set_: bool, reset: bool) -> bool:
        """One scan with inputs S1 and R; returns Q1."""
        if set_:
            self.q = True
        elif reset:
            self.q = False
        return self.q


class RS(_Bistable):
    """Reset-dominant latch (KEEP): ``q = rs.update(set_, reset)``."""

    __slots__ = ()

    def update(self, set_: bool, reset: bool) -> bool:
        """One scan with inputs S and R1; returns Q1."""
        if reset:
            self.q = False
        elif set_:
            self.q = True
        return self.q
