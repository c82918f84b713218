"""The program contract: what the scan executor runs in its program step.

A program is built before the loop (design, Riccati, filter coefficients all
happen in its factory), bound once to the process image, then scanned every
cycle.  ``scan`` reads ``image.inputs`` and writes ``image.outputs``, both in SI
units, and returns ``None`` when healthy or a fault reason (a module-level
string constant, never formatted in the loop) to put the runtime in its fault
state with safe outputs.
"""

from __future__ import annotations

import abc
from typing import ClassVar

from rtctl.image import ProcessImage


class Program(abc.ABC):
    """A user program: one call of ``scan`` per cycle."""

    #: registry name, e.g. ``"plc-flow"``, ``"lqr"``
    kind: ClassVar[str] = "abstract"
    #: one line for ``rtctl profiles`` and the live status
    summary: ClassVar[str] = ""
    #: names of internal signals the program exposes each cycle (region, orders, MV ...)
    trace_names: ClassVar[tuple[str, ...]] = ()
    #: their values, a preallocated list the program overwrites in ``scan``
    trace: list[float]

    def __init__(self) -> None:
        self.trace = [0.0] * len(self.trace_names)

    @abc.abstractmethod
    def bind(self, image: ProcessImage) -> None:
        """Resolve channel names to indices; raises ConfigError for a missing channel."""

    def start(self, t: float) -> None:
        """Called once on configured -> active, at scan time ``t`` (s)."""

    @abc.abstractmethod
    def scan(self, t: float, dt: float, image: ProcessImage) -> str | None:
        """Run one cycle.

        Parameters
        ----------
        t
            Time of this cycle's input sample, s since start.
        dt
            Actual time since the previous cycle's sample, s (the nominal
            period on the simulated clock; larger after a missed slot).
        image
            The process image; read ``inputs``, write ``outputs`` (SI).

        Returns
        -------
        None when healthy, else the fault reason.
        """

    def travel_axes(self) -> tuple[str, ...]:
        """The position input channels of the profile's ``travel`` axes this program guards; default none.

        A ``travel`` axis acts only through a program that guards it (a
        :class:`~rtctl.blocks.travel_guard.TravelGuard` built from it), so
        building a program that leaves an axis of its profile unguarded is
        refused, unless that controller's ``unguarded_travel`` lists it.
        """
        return ()

    def parameters(self) -> dict[str, float]:
        """Parameters an operator may change online, by name, current values in SI."""
        return {}

    def set_parameter(self, name: str, value: float) -> None:
        """Apply one online change; called by the executor at a cycle boundary only.

        Raises ConfigError (before anything changes) for an unknown name or a value
        the block refuses.
        """
        from rtctl.errors import ConfigError

        raise ConfigError(f"{self.kind}: no online parameter {name!r}; it has {sorted(self.parameters())}")

    def retained_state(self) -> dict[str, float]:
        """Block states worth keeping across a restart (a counter's CV, a PID's integral ...), by name.

        A profile's ``retain.names`` may name them beside the parameters; read
        off the scan thread at an online change, and after the last cycle at
        the stop.
        """
        return {}

    def restore_state(self, values: dict[str, float]) -> None:
        """Set block states from a retain file, right after :meth:`start`, before the first scan.

        Raises ConfigError (before anything changes) for a name
        :meth:`retained_state` does not have.
        """
        from rtctl.errors import ConfigError

        unknown = sorted(set(values) - set(self.retained_state()))
        if unknown:
            raise ConfigError(f"{self.kind}: no retained state {', '.join(map(repr, unknown))}; "
                              f"it has {sorted(self.retained_state())}")

    def status(self) -> dict[str, float | str]:
        """Key signals for the live status (read off the scan thread; may allocate)."""
        return {}

    def run_summary(self) -> dict[str, float | str]:
        """The program's own statistics for the end-of-run table (region time, solver counts …)."""
        return {}
