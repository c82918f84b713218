"""IEC 61131-3 counters CTU, CTD and CTUD (CX-Programmer's CNT is a CTD, CNTR a CTUD).

The count inputs CU and CD count on their rising edge (declared ``R_EDGE`` in
the standard, memory starting false, so an input already on at the first
scan counts once).  IEC 61131-3 table 45, for an INT counter (limits
``cv_min`` .. ``cv_max`` = -32768 .. 32767 unless given)::

    CTU:   IF R THEN CV := 0 ELSIF CU↑ AND CV < PVmax THEN CV := CV + 1;   Q := CV >= PV
    CTD:   IF LD THEN CV := PV ELSIF CD↑ AND CV > PVmin THEN CV := CV - 1; Q := CV <= 0
    CTUD:  IF R THEN CV := 0 ELSIF LD THEN CV := PV
           ELSIF NOT (CU↑ AND CD↑) THEN
               IF CU↑ AND CV < PVmax THEN CV := CV + 1
               ELSIF CD↑ AND CV > PVmin THEN CV := CV - 1
           QU := CV >= PV;  QD := CV <= 0

PV is the online parameter :attr:`preset_value` (a whole number in the
counter's range); CV (:attr:`cv`) is the retained state, as a PLC keeps a
counter's present value over a power cycle.  Outputs are attributes (``q``,
``qu``, ``qd``, ``cv``); ``update`` returns Q (CTUD: QU).
"""

from __future__ import annotations

from rtctl.blocks.block import Block, Range
from rtctl.errors import ConfigError

#: the standard's INT counter range
INT_MIN, INT_MAX = -32768, 32767


class _Counter(Block):
    """What the counters share: PV, CV, the count inputs' memories.

    Parameters
    ----------
    preset_value
        PV, counts (CTD and CTUD: loaded into CV by LD).
    cv_min, cv_max
        The counter's range (INT: -32768..32767).
    name
        Used in messages.
    """

    __slots__ = ("name", "preset_value", "cv", "cv_min", "cv_max", "ranges", "retained_ranges", "_cu", "_cd")

    def __init__(self, preset_value: int, *, cv_min: int = INT_MIN, cv_max: int = INT_MAX, name: str = "") -> None:
        self.name = name or type(self).__name__
        if not cv_min < 0 < cv_max or cv_min != int(cv_min) or cv_max != int(cv_max):
            raise ConfigError(f"{self.name}: counter range expected whole numbers cv_min < 0 < cv_max, "
                              f"found {cv_min}..{cv_max}")
        self.cv_min, self.cv_max = int(cv_min), int(cv_max)
        span = Range(self.cv_min, self.cv_max, whole=True)
        self.ranges = {"preset_value": span}
        self.retained_ranges = {"cv": span}
        self.preset_value = int(span.check(self.name, "preset_value", preset_value))
        self.cv = 0
        self._cu = False
        self._cd = False

    def _apply(self, name: str, value: float) -> None:
        self.preset_value = int(value)
        self._outputs()

    def _restore(self, values) -> None:
        if "cv" in values:
            self.cv = int(values["cv"])
            self._outputs()

    def _outputs(self) -> None:
        """Set the outputs from CV and PV (they change only with one of them)."""


class CTU(_Counter):
    """Up counter: ``q = ctu.update(cu, r)``; parameters as :class:`_Counter`."""

    __slots__ = ("q",)

    def __init__(self, preset_value: int, **kwargs) -> None:
        super().__init__(preset_value, **kwargs)
        self.q = self.preset_value <= 0

    def update(self, cu: bool, r: bool = False) -> bool:
        """One scan with count input CU and reset R; returns Q (CV >= PV)."""
        if cu:
            if not self._cu:
                self._cu = True
                if not r and self.cv < self.cv_max:
                    self.cv += 1
                    self.q = self.cv >= self.preset_value
        elif self._cu:
            self._cu = False
        if r and self.cv:
            self.cv = 0
            self.q = self.preset_value <= 0
        return self.q

    def _outputs(self) -> None:
        self.q = self.cv >= self.preset_value


class CTD(_Counter):
    """Down counter: ``q = ctd.update(cd, ld)``; parameters as :class:`_Counter`."""

    __slots__ = ("q",)

    def __init__(self, preset_value: int, **kwargs) -> None:
        super().__init__(preset_value, **kwargs)
        self.q = True

    def update(self, cd: bool, ld: bool = False) -> bool:
        """One scan with count input CD and load LD; returns Q (CV <= 0)."""
        if cd:
            if not self._cd:
                self._cd = True
                if not ld and self.cv > self.cv_min:
                    self.cv -= 1
                    self.q = self.cv <= 0
        elif self._cd:
            self._cd = False
        if ld:
            self.cv = self.preset_value
            self.q = self.cv <= 0
        return self.q

    def _outputs(self) -> None:
        self.q = self.cv <= 0


class CTUD(_Counter):
    """Up-down counter: ``qu = ctud.update(cu, cd, r, ld)``; parameters as :class:`_Counter`."""

    __slots__ = ("_qu",)

    def __init__(self, preset_value: int, **kwargs) -> None:
        super().__init__(preset_value, **kwargs)
        self._qu = self.cv >= self.preset_value

    def update(self, cu: bool, cd: bool, r: bool = False, ld: bool = False) -> bool:
        """One scan with inputs CU, CD, R, LD; returns QU (CV >= PV); QD (CV <= 0) is :attr:`qd`.

        Written as nested branches on CU then on the memories, so that a scan reads and writes each
        memory at most once (the worst case, an edge every scan, is the one a benchmark times).
        """
        if r or ld:
            return self._reset_or_load(cu, cd, r)
        if cu:
            if not self._cu:                      # CU rising
                self._cu = True
                if cd:
                    if not self._cd:              # CD rose too: no count
                        self._cd = True
                        return self._qu
                elif self._cd:
                    self._cd = False
                cv = self.cv
                if cv < self.cv_max:
                    self.cv = cv = cv + 1
                    self._qu = qu = cv >= self.preset_value
                    return qu
                return self._qu
        elif self._cu:
            self._cu = False
        if cd:                                    # no CU edge: only CD can count
            if self._cd:
                return self._qu
            self._cd = True                       # CD rising: count down
            cv = self.cv
            if cv > self.cv_min:
                self.cv = cv = cv - 1
                self._qu = qu = cv >= self.preset_value
                return qu
            return self._qu
        if self._cd:
            self._cd = False
        return self._qu

    def _reset_or_load(self, cu: bool, cd: bool, r: bool) -> bool:
        """R (CV := 0) or else LD (CV := PV); the count inputs' edges are taken, not counted."""
        self._cu, self._cd = cu, cd
        self.cv = 0 if r else self.preset_value
        self._qu = qu = self.cv >= self.preset_value
        return qu

    def _outputs(self) -> None:
        self._qu = self.cv >= self.preset_value

    @property
    def qu(self) -> bool:
        """QU: CV >= PV."""
        return self._qu

    @property
    def qd(self) -> bool:
        """QD: CV <= 0."""
        return self.cv <= 0
