"""Runtime evaluation of the profile's plant disturbances (seed 002's experiments 2-5).

Built once before the loop from :class:`rtctl.profile.schema.Disturbance`
configs; in the loop :meth:`DisturbanceSet.input_offsets` writes the summed
offsets per plant input into a preallocated list and
:meth:`DisturbanceSet.apply_parameter_changes` makes the timed parameter
changes.  Times are s since the start of the run.

Kinds (``amplitude`` in the SI unit of the target input):

* ``pulse``: ``amplitude`` for ``width`` s from ``start``, repeated every
  ``interval`` s (0 = once), none after ``end``;
* ``step``: ``amplitude`` from ``start`` until ``end``;
* ``sine``: ``amplitude · sin(2π · frequency · (t − start))`` from ``start``
  until ``end``;
* ``parameter``: ``model.set_parameter(target, base + amplitude)`` once when
  ``t`` reaches ``start`` (``base`` is the value at that moment) and back to
  ``base`` at ``end`` if given.

Edges are half-open, ``[start, end)``, with a tolerance of :data:`EDGE_TOLERANCE`
toward earlier times, so a scan at ``t = n · period`` that lands a rounding
error before an edge still sees it.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

from rtctl.errors import ConfigError
from rtctl.plant.model import PlantModel
from rtctl.plant.parameters import check_value

if TYPE_CHECKING:
    from rtctl.profile.schema import Disturbance

#: s; edges count as reached this much early (float sums of the scan period)
EDGE_TOLERANCE = 1e-9

_PULSE, _STEP, _SINE = 0, 1, 2
_INPUT_KINDS = {"pulse": _PULSE, "step": _STEP, "sine": _SINE}


class DisturbanceSet:
    """The disturbances of one run, bound to one plant model.

    Parameters
    ----------
    disturbances
        The profile's (or an experiment's) ``Disturbance`` configs.
    model
        The plant; input targets are indices into ``model.input_names``,
        parameter targets are fields of ``model.Params``.

    Raises
    ------
    ConfigError
        For an unknown target, a pulse that can never be on, a sine of zero
        frequency, an ``end`` not after ``start`` or a parameter change that
        leaves the parameter's range.
    """

    def __init__(self, disturbances: Sequence[Disturbance], model: PlantModel) -> None:
        self.model = model
        self.input_count = len(model.input_names)
        # (kind, input index, start, end, amplitude, width, interval, angular frequency)
        self._inputs: list[tuple[int, int, float, float, float, float, float, float]] = []
        # [start, end, target, amplitude, base, stage]; stage 0 pending, 1 applied, 2 restored
        self._changes: list[list] = []
        for i, d in enumerate(disturbances):
            where = f"plant.disturbances[{i}] ({d.kind} on {d.target!r})"
            end = math.inf if d.end is None else float(d.end)
            if end <= d.start:
                raise ConfigError(f"{where}: expected end after start {d.start} s, found {d.end} s")
            if d.kind == "parameter":
                self._add_change(where, d, end)
                continue
            if d.kind not in _INPUT_KINDS:
                raise ConfigError(f"{where}: expected kind pulse, step, sine or parameter, found {d.kind!r}")
            if d.target not in model.input_names:
                raise ConfigError(f"{where}: expected a {model.model} input "
                                  f"({', '.join(model.input_names)}), found {d.target!r}")
            if d.kind == "pulse" and d.width <= 0.0:
                raise ConfigError(f"{where}: expected width > 0 s, found {d.width} s")
            if d.kind == "pulse" and 0.0 < d.interval < d.width:
                raise ConfigError(f"{where}: expected interval 0 or >= width {d.width} s, found {d.interval} s")
            if d.kind == "sine" and d.frequency <= 0.0:
                raise ConfigError(f"{where}: expected frequency > 0 Hz, found {d.frequency} Hz")
            self._inputs.append((_INPUT_KINDS[d.kind], model.input_names.index(d.target), float(d.start),
                                 end, float(d.amplitude), float(d.width), float(d.interval),
                                 2.0 * math.pi * d.frequency))
        self._next_change = min((c[0] for c in self._changes), default=math.inf)
        #: no disturbance configured: every offset is 0.0 and no parameter changes
        self.empty = not self._inputs and not self._changes

    def _add_change(self, where: str, d: Disturbance, end: float) -> None:
        try:
            base = self.model.parameter(d.target)
        except KeyError:
            names = ", ".join(getattr(self.model, "parameter_names", None)
                              or [f.name for f in dataclasses.fields(self.model.Params)])
            raise ConfigError(f"{where}: expected a {self.model.model} parameter ({names}), "
                              f"found {d.target!r}") from None
        # a plant whose parameters are not its Params fields (a block diagram's BLOCK.PARAMETER) checks its own
        check = getattr(self.model, "check_parameter", None)
        try:
            if check is not None:
                check(d.target, base + d.amplitude)
            else:
                check_value(self.model.Params, d.target, base + d.amplitude)
        except ConfigError as error:
            raise ConfigError(f"{where}: {error}") from None
        self._changes.append([float(d.start), end, d.target, float(d.amplitude), base, 0])

    @property
    def has_input_offsets(self) -> bool:
        """True when any pulse, step or sine is configured."""
        return bool(self._inputs)

    def input_offsets(self, t: float, out: list[float]) -> None:
        """Write into ``out`` (length ``len(model.input_names)``) the summed input offsets at ``t`` (s)."""
        for i in range(self.input_count):
            out[i] = 0.0
        te = t + EDGE_TOLERANCE
        for kind, index, start, end, amplitude, width, interval, omega in self._inputs:
            if te < start or te >= end:
                continue
            if kind == _STEP:
                out[index] += amplitude
            elif kind == _SINE:
                out[index] += amplitude * math.sin(omega * (t - start))
            else:
                since = te - start
                if interval > 0.0:
                    since -= interval * math.floor(since / interval)
                    if since < width:
                        out[index] += amplitude
                elif since < width:
                    out[index] += amplitude

    def apply_parameter_changes(self, t: float) -> bool:
        """Make the parameter changes due by ``t`` (s); True when a parameter changed."""
        te = t + EDGE_TOLERANCE
        if te < self._next_change:
            return False
        changed = False
        upcoming = math.inf
        for change in self._changes:
            start, end, target, amplitude, _, stage = change
            if stage == 0 and te >= start:
                change[4] = self.model.parameter(target)
                self.model.set_parameter(target, change[4] + amplitude)
                stage = change[5] = 1
                changed = True
            if stage == 1 and te >= end:
                self.model.set_parameter(target, change[4])
                stage = change[5] = 2
                changed = True
            if stage == 0:
                upcoming = min(upcoming, start)
            elif stage == 1:
                upcoming = min(upcoming, end)
        self._next_change = upcoming
        return changed

