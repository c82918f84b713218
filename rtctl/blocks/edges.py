"""IEC 61131-3 edge detectors R_TRIG and F_TRIG (CX-Programmer's DIFU and DIFD).

The standard defines them (IEC 61131-3 table 44) with a memory ``M`` that
starts FALSE::

    R_TRIG:  Q := CLK AND NOT M;      M := CLK;
    F_TRIG:  Q := NOT CLK AND NOT M;  M := NOT CLK;

so on the first call R_TRIG with CLK true gives Q true (a signal already on
at start-up is an edge), and F_TRIG with CLK false gives Q true as well (the
standard's definition, kept to the letter: a program that must not act on it
ANDs the first scan out).  No parameters, no retained state: the memory
restarts with the program.
"""

from __future__ import annotations

from rtctl.blocks.block import Block


class _Edge(Block):
    """The memory M an edge detector keeps, and its Q."""

    __slots__ = ("name", "q", "_m")

    def __init__(self, *, name: str = "") -> None:
        self.name = name or type(self).__name__
        self.reset()

    def reset(self) -> None:
        """Memory M false (as before the first scan), Q false."""
        self.q = False
        self._m = False


class R_TRIG(_Edge):
    """Rising-edge detector: ``q = r_trig.update(clk)``, true for one scan when CLK goes true."""

    __slots__ = ()

    def update(self, clk: bool) -> bool:
        """One scan with input CLK; returns Q."""
        if clk:
            q = not self._m
            self._m = True
        else:
            q = self._m = False
        self.q = q
        return q


class F_TRIG(_Edge):
    """Falling-edge detector: ``q = f_trig.update(clk)``, true for one scan when CLK goes false."""

    __slots__ = ()

    def update(self, clk: bool) -> bool:
        """One scan with input CLK; returns Q."""
        if clk:
            q = self._m = False
        else:
            q = not self._m
            self._m = True
        self.q = q
        return q
