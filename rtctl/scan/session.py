"""Closed-loop runs on the simulated clock, recorded cycle by cycle.

:func:`simulate` drives the real executor, program and sim transport on the
simulated clock: the same cycle sequence as a real-time run, as fast as the
CPU allows, with bit-identical program inputs from run to run.  Experiments,
tests and tuning are built on it.

A recorded run holds every signal of every cycle in memory, so it is bounded:
at most :data:`MAX_RECORDED_CYCLES` cycles (``duration / scan.period``; 1000 s
at a 1 ms scan).  :func:`check_duration` refuses a longer one before it
starts, as one line.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from rtctl.control.program import Program
from rtctl.errors import ConfigError
from rtctl.profile.schema import Disturbance, Profile
from rtctl.scan.lifecycle import State
from rtctl.scan.runtime import build_executor, build_program
from rtctl.transports.sim import LinkImpairment, SimTransport


#: the most cycles one recorded run holds (each cycle: time, inputs, outputs, applied, states, trace, compute
#: time, 8 bytes each, recorded and then copied once into the result)
MAX_RECORDED_CYCLES = 1_000_000


def duration_bound(profile: Profile) -> tuple[float, str]:
    """(the longest recordable duration of ``profile``'s runs in s, what a refusal says is expected)."""
    period = profile.scan.period
    longest = MAX_RECORDED_CYCLES * period
    return longest, (f"at most {longest:g} s (a recorded run holds {MAX_RECORDED_CYCLES} cycles of the "
                     f"{period * 1e3:g} ms scan)")


def check_duration(profile: Profile, duration: float, where: str) -> None:
    """Refuse a recorded run longer than :func:`duration_bound`: one ConfigError line starting with ``where``."""
    longest, expected = duration_bound(profile)
    if duration > longest:
        raise ConfigError(f"{where}: expected {expected}, found {duration:.10g} s")


@dataclass
class SimulationResult:
    """One closed-loop run.  Arrays are indexed by cycle; names follow the profile and plant."""

    t: np.ndarray
    inputs: dict[str, np.ndarray]
    outputs: dict[str, np.ndarray]
    applied: dict[str, np.ndarray]
    states: dict[str, np.ndarray]
    trace: dict[str, np.ndarray]
    compute: np.ndarray
    fault: str | None
    stats: dict
    program: Program
    controller: str
    profile: Profile = field(repr=False)

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0]) if len(self.t) > 1 else 0.0


class Recorder:
    """Housekeeper that keeps every cycle's values as one row of doubles, without keeping Python floats.

    A row is the cycle's time, inputs, outputs, applied outputs, plant states,
    program trace and compute time (s), packed by one :class:`struct.Struct`
    call (native doubles, 8 bytes a value, bit for bit) onto one bytearray.
    That is cheaper per cycle than gathering the floats on a list and moving
    them into an ``array('d')`` in chunks (the array converts value by value,
    and the floats kept alive until then cost allocations of their own): for
    quanser-rip's 14 values, 2.3 µs per cycle against 1.6 µs packed (recorded
    minus not recorded, 25 s runs, least CPU time of 5 rounds, this 2-core VM
    under load).  Used by :func:`simulate` and by
    :mod:`rtctl.testing` (whose sessions read the run so far).  A run the
    program faulted ends with the faulting scan's row (see ``fault_inputs_read`` of
    :class:`~rtctl.scan.executor.Executor`): its inputs and plant state, the program's outputs, the safe
    outputs applied.
    """

    def __init__(self, transport: SimTransport) -> None:
        self.transport = transport
        #: the rows so far, native doubles
        self.data = bytearray()

    def start(self, executor) -> None:
        self.executor = executor
        self._applied = executor.applied
        self._pack = struct.Struct(f"{self._width(self._groups(executor, executor.program))}d").pack

    def _groups(self, executor, program: Program) -> dict[str, tuple[str, ...]]:
        """The recorded signals' names by group, in row order (after the time; the compute time ends a row)."""
        image = executor.image
        return {"inputs": image.input_names, "outputs": image.output_names, "applied": image.output_names,
                "states": self.transport.model.state_names, "trace": program.trace_names}

    @staticmethod
    def _width(groups: dict[str, tuple[str, ...]]) -> int:
        """Values in one row: the time, every group's signals, the compute time."""
        return 2 + sum(len(names) for names in groups.values())

    def on_cycle(self, n: int, t: float, image, program: Program) -> None:
        self.data += self._pack(t, *image.inputs, *image.outputs, *self._applied, *self.transport.x,
                                *program.trace, self.executor.last_program_ns * 1e-9)

    def stop(self) -> None:
        executor = self.executor
        if executor is not None and executor.fault_inputs_read:
            # the scan the program faulted in: its inputs and plant state, the safe outputs written at the stop
            self.on_cycle(executor.cycle, executor.t, executor.image, executor.program)
        # the executor holds this recorder: without this the two are a reference cycle, and a finished run's
        # executor (megabytes of timing histograms) waits for the garbage collector, which with the few Python
        # objects a run makes came late: a campaign worker grew by that much per trial
        self.executor = None

    def result(self, executor, program: Program, controller: str, profile: Profile) -> SimulationResult:
        """Every cycle recorded so far as a :class:`SimulationResult` (copies: the recorder may go on)."""
        groups = self._groups(executor, program)
        rows = np.frombuffer(self.data, dtype=float).reshape(-1, self._width(groups))
        column = 1
        found = {}
        for group, names in groups.items():
            found[group] = {name: rows[:, column + i].copy() for i, name in enumerate(names)}
            column += len(names)
        return SimulationResult(
            t=rows[:, 0].copy(), **found, compute=rows[:, column].copy(),
            fault=executor.fault_reason if executor.state is State.FAULT else None,
            stats=executor.stats.summary(),
            program=program,
            controller=controller,
            profile=profile,
        )


def simulate(profile: Profile, controller: str | None = None, duration: float = 10.0,
             initial: dict[str, float] | None = None, disturbances: Sequence[Disturbance] | None = None,
             seed: int | None = None, record: bool = True, program: Program | None = None,
             link: LinkImpairment | None = None, housekeepers: Sequence = ()) -> SimulationResult:
    """Run ``controller`` (default: the profile's) on the simulated plant for ``duration`` s.

    Parameters
    ----------
    initial
        Initial plant state by state name (SI), over ``plant.initial``.
    disturbances
        Added to the profile's ``plant.disturbances``.
    seed
        Sensor-noise seed (default ``plant.seed``).
    program
        An already-built program to run instead of building ``controller``.
    link
        Latency, jitter and lost samples of the simulated link (none: ideal).
    housekeepers
        More housekeepers for the executor (after the recorder).

    Raises ConfigError for a recorded run longer than :func:`duration_bound`.
    """
    if record:
        check_duration(profile, duration, "duration")
    transport = SimTransport(profile, initial=initial, disturbances=tuple(disturbances or ()), seed=seed,
                             link=link)
    program = program or build_program(profile, controller)
    recorder = Recorder(transport)
    executor = build_executor(profile, program, transport, simulated=True, duration_s=duration,
                              housekeepers=((recorder,) if record else ()) + tuple(housekeepers))
    transport.use_clock(executor.clock)
    with transport:
        executor.run()
    return recorder.result(executor, program, controller or profile.controller, profile)
