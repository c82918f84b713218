"""Lifecycle states of the runtime and the parameter mailbox.

``CONFIGURED`` → ``ACTIVE`` → ``STOPPED`` or ``FAULT``.  Outputs are written only
while ``ACTIVE``; entering ``STOPPED`` or ``FAULT`` writes the safe outputs once.
``LOST`` is never the executor's: it is what the housekeeping process
(:mod:`rtctl.housekeeping`) records when the scan process ended without a stop.
"""

from __future__ import annotations

import enum
import threading
from collections import deque
from collections.abc import Callable, Mapping

from rtctl.blocks.ramps import Ramp
from rtctl.errors import ConfigError


class State(enum.Enum):
    CONFIGURED = "configured"
    ACTIVE = "active"
    STOPPED = "stopped"
    FAULT = "fault"
    LOST = "lost"


class CycleStatus(enum.IntEnum):
    """What one cycle sent to the drive (the log's ``status`` column).

    ``OK``: the program's outputs after limits; ``HELD``: a bad I/O cycle, the
    last outputs held; ``SAFE``: a bad I/O cycle past ``hold_cycles``, the safe
    outputs; ``STOPPED`` / ``FAULT``: the safe outputs written once on leaving
    ACTIVE (the last row of a log).
    """

    OK = 0
    HELD = 1
    SAFE = 2
    STOPPED = 3
    FAULT = 4


class ParameterChange:
    """A group of online changes applied together at one cycle boundary, or not at all."""

    __slots__ = ("changes", "done", "error", "cycle", "ramping")

    def __init__(self, changes: tuple[tuple[str, float], ...]) -> None:
        self.changes = changes
        self.done = threading.Event()
        self.error: str | None = None
        self.cycle = -1
        #: for each change ramped rather than stepped: "REGISTER: ramping from A to B at R/s" (the audit's words)
        self.ramping: list[str] = []

    def wait(self, timeout: float | None = None) -> bool:
        """Block (off the scan thread) until applied or refused; True when applied."""
        self.done.wait(timeout)
        return self.done.is_set() and self.error is None


#: one parameter's largest change per write: (max_step in SI, the register that states it, its unit,
#: True when a larger step is ramped at max_step per second rather than refused)
MaxStep = tuple[float, str, str, bool]


class Mailbox:
    """Thread-safe queue of parameter changes; the executor drains it in housekeeping.

    ``max_steps`` (parameter -> :data:`MaxStep`, from the profile's HMI map)
    refuses a group in which a parameter would move further than its
    ``max_step`` from its present value: a set point is changed in steps the
    machine can follow, whichever client wrote it (HMI, dashboard, test).
    A parameter whose register says ``on_large_step: ramp`` is not refused:
    the program sees it move from its present value to the written target
    through a :class:`~rtctl.blocks.ramps.Ramp` at ``max_step`` per second
    (the register's unit per s), one step per cycle on the cycle's ``dt``;
    its read-back (``parameters()``) is the present ramped value.  A new
    write to a ramping parameter ends its ramp and is checked from the
    present value.
    """

    def __init__(self, max_steps: Mapping[str, MaxStep] | None = None) -> None:
        self.max_steps = dict(max_steps or {})
        #: the groups posted and not yet applied, oldest first (the executor tests it, and ``ramps``, each cycle)
        self.waiting: deque[ParameterChange] = deque()
        #: parameters ramping to a written target: name -> (its Ramp, the target, SI)
        self.ramps: dict[str, tuple[Ramp, float]] = {}
        #: groups applied (the scan's only note that a new parameter set exists) and refused
        self.applied = 0
        self.refused = 0
        #: called with each applied group, off the scan thread, by whoever posted it (:meth:`report`)
        self.listeners: list[Callable[[ParameterChange], None]] = []

    def post(self, changes: tuple[tuple[str, float], ...]) -> ParameterChange:
        request = ParameterChange(tuple(changes))
        self.waiting.append(request)
        return request

    def report(self, request: ParameterChange) -> None:
        """Hand an applied group to the listeners (the retain writer), in the caller's thread.

        Called by whoever posted ``request`` (the HMI and dashboard bridges),
        off the scan thread, once it is done; a refused group is not reported.
        """
        if request.done.is_set() and request.error is None:
            for listener in self.listeners:
                listener(request)

    def pending(self) -> bool:
        """True when a group waits or a parameter is ramping (then :meth:`drain`).

        The executor tests ``waiting`` and ``ramps`` itself each cycle, without this call.
        """
        return bool(self.waiting) or bool(self.ramps)

    def drain(self, cycle: int, set_parameter: Callable[[str, float], None],
              current: Callable[[], dict[str, float]], dt: float = 0.0) -> None:
        """Step the ramps by ``dt`` (s, the cycle's), then apply every waiting group atomically.

        On a refusal, a group restores what it had changed (and starts no ramp).
        """
        for name, (ramp, target) in list(self.ramps.items()):
            value = ramp.update(target, dt)
            set_parameter(name, value)
            if value == target:
                del self.ramps[name]
        while self.waiting:
            request = self.waiting.popleft()
            before = current()
            done: list[str] = []
            ramps: dict[str, tuple[Ramp, float]] = {}
            try:
                for name, value in request.changes:
                    if name not in before:
                        raise ConfigError(f"no online parameter {name!r}")
                    self.ramps.pop(name, None)
                    # the program checks the value (set, then put back when ramped: no scan sees it)
                    set_parameter(name, value)
                    done.append(name)
                    if self._check_step(name, value, before[name]):
                        set_parameter(name, before[name])
                        ramps[name] = self._ramp(request, name, before[name], value)
            except (ConfigError, ValueError) as exc:
                for name in reversed(done):
                    set_parameter(name, before[name])
                request.error = str(exc)
                request.ramping.clear()
                self.refused += 1
            else:
                self.ramps.update(ramps)
                self.applied += 1
            request.cycle = cycle
            request.done.set()

    def _ramp(self, request: ParameterChange, name: str, present: float, target: float) -> tuple[Ramp, float]:
        """The ramp of ``name`` from ``present`` to ``target`` at max_step per second, noted in ``request``."""
        rate, register, unit, _ = self.max_steps[name]
        shown = _suffix(unit)
        request.ramping.append(f"{register}: ramping from {present:g} to {target:g}{shown} at {rate:g}{shown}/s")
        return Ramp(rate, initial=present, name=f"{register} ramp"), target

    def _check_step(self, name: str, value: float, present: float) -> bool:
        """True when ``value`` is to be ramped to; ConfigError when it is further than max_step and not ramped."""
        limit = self.max_steps.get(name)
        if limit is not None and not abs(value - present) <= limit[0]:
            if limit[3] and value == value:
                return True
            max_step, register, unit, _ = limit
            unit = _suffix(unit)
            raise ConfigError(f"{register}: a step of {value - present:+g}{unit} (from {present:g} to {value:g}) is "
                              f"larger than its max_step {max_step:g}{unit}; write it in smaller steps")
        return False


def _suffix(unit: str) -> str:
    """`` UNIT`` after a number in a message; nothing for a dimensionless ("1") value."""
    return "" if unit == "1" else f" {unit}"
