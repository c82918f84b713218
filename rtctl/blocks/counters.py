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
    """What the counters share: PV and CV.

    Parameters
    ----------
    preset_value
        PV, counts (CTD and CTUD: loaded into CV by LD).
    cv_min, cv_max
        The counter's range (INT: -32768..32767).
    name
        Used in messages.
    """

    __slots__ = ("name", "preset_value", "cv", "cv_min", "cv_max", "ranges", "retained_ranges")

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

    __slots__ = ("q", "_cu")

    def __init__(self, preset_value: int, **kwargs) -> None:
        super().__init__(preset_value, **kwargs)
        self.q = self.preset_value <= 0
        self._cu = False  # CU's edge memory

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

    __slots__ = ("q", "_cd")

    def __init__(self, preset_value: int, **kwargs) -> None:
        super().__init__(preset_value, **kwargs)
        self.q = True
        self._cd = False  # CD's edge memory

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

    __slots__ = ("_edges",)

    def __init__(self, preset_value: int, **kwargs) -> None:
        super().__init__(preset_value, **kwargs)
        #: both count inputs' edge memories in one int: CU's last state 2, CD's 1
        self._edges = 0

    def update(self, cu: bool, cd: bool, r: bool = False, ld: bool = False) -> bool:
        """One scan with inputs CU, CD, R, LD; returns QU (CV >= PV); QD (CV <= 0) is :attr:`qd`.

        The edge memories are one int, read once (in the branch of the present CU, CD, no local copy) and
        written once a scan, and each branch below is one (last, present) pair of it, so the worst case (an
        edge every scan, the one a benchmark times) makes one memory read, one memory write and at most
        three accesses to CV and its limit; whether CD was off is a lookup in a constant tuple (an indexed
        tuple is cheaper here than ``& 1``).  A count works out the next CV first and stores it only when
        it is within the limit (``CV + 1 <= PVmax`` is the standard's ``CV < PVmax``): no copy of CV kept
        on the stack for a chained assignment.
        """
        if r or ld:
            # R (CV := 0) or else LD (CV := PV); the count inputs' edges are taken, not counted
            self._edges = (2 if cu else 0) + (1 if cd else 0)
            self.cv = cv = 0 if r else self.preset_value
            return cv >= self.preset_value
        if cu:
            if cd:
                edges = self._edges
                self._edges = 3
                if edges == 1:                    # only CU rose: count up
                    cv = self.cv + 1
                    if cv <= self.cv_max:
                        self.cv = cv
                        return cv >= self.preset_value
                elif edges == 2:                  # only CD rose: count down
                    cv = self.cv - 1
                    if cv >= self.cv_min:
                        self.cv = cv
                        return cv >= self.preset_value
                return self.cv >= self.preset_value  # both rose (no count), neither, or CV at its limit
            if self._edges < 2:                   # CU rose: count up
                self._edges = 2
                cv = self.cv + 1
                if cv <= self.cv_max:
                    self.cv = cv
                    return cv >= self.preset_value
                return self.cv >= self.preset_value  # CV at PVmax
            self._edges = 2
            return self.cv >= self.preset_value
        if cd:
            if (True, False, True, False)[self._edges]:  # CD was off (memory 0 or 2): it rose, count down
                self._edges = 1
                cv = self.cv - 1
                if cv >= self.cv_min:
                    self.cv = cv
                    return cv >= self.preset_value
                return self.cv >= self.preset_value  # CV at PVmin
            self._edges = 1
            return self.cv >= self.preset_value
        self._edges = 0
        return self.cv >= self.preset_value

    @property
    def qu(self) -> bool:
        """QU: CV >= PV."""
        return self.cv >= self.preset_value

    @property
    def qd(self) -> bool:
        """QD: CV <= 0."""
        return self.cv <= 0
