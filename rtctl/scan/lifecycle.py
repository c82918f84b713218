"""Lifecycle states of the runtime and the parameter mailbox.

``CONFIGURED`` → ``ACTIVE`` → ``STOPPED`` or ``FAULT``.  Outputs are written only
while ``ACTIVE``; entering ``STOPPED`` or ``FAULT`` writes the safe outputs once.
"""

from __future__ import annotations

import enum
import threading
from collections import deque
from collections.abc import Callable, Mapping

from rtctl.errors import ConfigError


class State(enum.Enum):
    CONFIGURED = "configured"
    ACTIVE = "active"
    STOPPED = "stopped"
    FAULT = "fault"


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

    __slots__ = ("changes", "done", "error", "cycle")

    def __init__(self, changes: tuple[tuple[str, float], ...]) -> None:
        self.changes = changes
        self.done = threading.Event()
        self.error: str | None = None
        self.cycle = -1

    def wait(self, timeout: float | None = None) -> bool:
        """Block (off the scan thread) until applied or refused; True when applied."""
        self.done.wait(timeout)
        return self.done.is_set() and self.error is None


#: one parameter's largest change per write: (max_step in SI, the register that states it, its unit)
MaxStep = tuple[float, str, str]


class Mailbox:
    """Thread-safe queue of parameter changes; the executor drains it in housekeeping.

    ``max_steps`` (parameter -> :data:`MaxStep`, from the profile's HMI map)
    refuses a group in which a parameter would move further than its
    ``max_step`` from its present value: a set point is changed in steps the
    machine can follow, whichever client wrote it (HMI, dashboard, test).
    """

    def __init__(self, max_steps: Mapping[str, MaxStep] | None = None) -> None:
        self.max_steps = dict(max_steps or {})
        self._queue: deque[ParameterChange] = deque()
        #: groups applied (the scan's only note that a new parameter set exists) and refused
        self.applied = 0
        self.refused = 0
        #: called with each applied group, off the scan thread, by whoever posted it (:meth:`report`)
        self.listeners: list[Callable[[ParameterChange], None]] = []

    def post(self, changes: tuple[tuple[str, float], ...]) -> ParameterChange:
        request = ParameterChange(tuple(changes))
        self._queue.append(request)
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
        return bool(self._queue)

    def drain(self, cycle: int, set_parameter: Callable[[str, float], None],
              current: Callable[[], dict[str, float]]) -> None:
        """Apply every waiting group atomically: on a refusal, restore what it had changed."""
        while self._queue:
            request = self._queue.popleft()
            before = current()
            done: list[str] = []
            try:
                for name, value in request.changes:
                    if name not in before:
                        raise ConfigError(f"no online parameter {name!r}")
                    self._check_step(name, value, before[name])
                    set_parameter(name, value)
                    done.append(name)
            except (ConfigError, ValueError) as exc:
                for name in reversed(done):
                    set_parameter(name, before[name])
                request.error = str(exc)
                self.refused += 1
            else:
                self.applied += 1
            request.cycle = cycle
            request.done.set()

    def _check_step(self, name: str, value: float, present: float) -> None:
        """ConfigError when ``value`` is further from ``present`` than the parameter's max_step."""
        limit = self.max_steps.get(name)
        if limit is not None and not abs(value - present) <= limit[0]:
            max_step, register, unit = limit
            unit = "" if unit == "1" else f" {unit}"
            raise ConfigError(f"{register}: a step of {value - present:+g}{unit} (from {present:g} to {value:g}) is "
                              f"larger than its max_step {max_step:g}{unit}; write it in smaller steps")
