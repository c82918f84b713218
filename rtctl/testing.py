"""Test a profile from pytest: step its scan on the simulated clock, force inputs, break the link.

:func:`session` builds the profile's real executor, program, input stage and
simulated plant (the same builders ``rtctl run --fast`` uses) and runs it one
scan at a time on the simulated clock, paused at the cycle boundary between
calls::

    import rtctl.testing

    def test_pump_starts_when_the_tank_runs_low():
        with rtctl.testing.session("tank/tank.yaml") as s:
            s.force("level", 0.10)           # m: hold the level sensor's reading low
            s.step_for(2.0)                  # s of scan time
            assert s["pump"] > 0.0           # the output channel, SI
            s.release("level")
            s.link_fault("timeout", scans=5) # the next 5 reads time out: the fault policy holds
            s.step(5)
            assert s.state == "active"
            run = s.trace()                  # every scan so far, numpy arrays by name
            assert run.inputs["level"].max() < 1.0

Values are read by name, in SI: ``s["level"]`` looks for an input channel,
then an output channel, then a program trace signal, then a plant state;
``s["input:level"]``, ``s["output:pump"]``, ``s["applied:pump"]`` (after
limits), ``s["trace:error"]`` and ``s["state:level"]`` say which.

A forced input overrides the channel's engineering value after scaling, in
the process image, as a PLC's force table does: the program and the data it
records see the forced value; the transport still reads the plant.  A link
fault goes through the transport contract: the read or write returns the
:class:`~rtctl.transports.base.Status` a failing field link returns (or a
read delivers NaN), and the executor's I/O fault policy (hold, safe outputs,
fault, reconnect) reacts exactly as in the field.

:func:`emulator` starts ``rtctl hil serve`` for the profile on loopback as a
process, for HIL tests that run ``rtctl run --io URL`` or ``rtctl hil test``
against it.

The executor runs in a worker thread that hands control back and forth with
the test at every pause, so exactly one of them runs at a time and a run is
as deterministic as ``rtctl run --fast``.
"""

from __future__ import annotations

import contextlib
import os
import selectors
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Any

from rtctl.errors import ConfigError, RtctlError
from rtctl.profile.schema import Disturbance, Profile
from rtctl.scaling.linear import InputStage
from rtctl.scan.clock import SimulatedClock
from rtctl.scan.lifecycle import State
from rtctl.scan.runtime import build_executor, build_program
from rtctl.scan.session import Recorder, SimulationResult
from rtctl.transports.fault_injection import FAULT_KINDS, FaultInjector
from rtctl.transports.sim import LinkImpairment, SimTransport

__all__ = ["Session", "SessionEnded", "emulator", "session"]

#: prefixes of a value's name, in the order a bare name is looked up
SOURCES = ("input", "output", "trace", "state", "applied")


class SessionEnded(RtctlError):
    """A step was asked of a session whose runtime has stopped or faulted, or that was closed."""


class _Closing(BaseException):
    """Raised in the scan thread at its pause to end the run (through the executor's own stop path)."""


class _SteppedClock(SimulatedClock):
    """The simulated clock, paused before each release until the test grants more scans."""

    def __init__(self) -> None:
        super().__init__()
        self.turn = threading.Condition()
        self.budget = 0
        #: releases passed (scans begun)
        self.released = 0
        self.paused = False
        self.closing = False

    def sleep_until_ns(self, deadline_ns: int) -> int:
        with self.turn:
            while self.budget == 0 and not self.closing:
                self.paused = True
                self.turn.notify_all()
                self.turn.wait()
            self.paused = False
            if self.closing:
                raise _Closing
            self.budget -= 1
            self.released += 1
        return super().sleep_until_ns(deadline_ns)


class _ForcingInputStage(InputStage):
    """The profile's input scaling, then the forced engineering values written over it."""

    def __init__(self, channels) -> None:
        super().__init__(channels)
        #: [index, value, scans left (-1: until released)] per forced channel
        self.forced: list[list] = []

    def apply(self, raw_inputs: list[float], inputs: list[float]) -> None:
        super().apply(raw_inputs, inputs)
        if self.forced:
            for entry in self.forced:
                inputs[entry[0]] = entry[1]
                if entry[2] > 0:
                    entry[2] -= 1
            self.forced = [entry for entry in self.forced if entry[2] != 0]


class Session:
    """A profile's runtime, paused at a cycle boundary between calls (built by :func:`session`).

    Attributes
    ----------
    profile
        The loaded profile.
    program
        The controller's program instance (its own state, parameters, trace).
    executor
        The real :class:`~rtctl.scan.executor.Executor` running it.
    plant
        The simulated plant (the transport's :class:`~rtctl.api.PlantModel`).
    period
        Scan period, s.
    """

    def __init__(self, profile: Profile, controller: str | None = None, *,
                 initial: Mapping[str, float] | None = None, disturbances: Sequence[Disturbance] = (),
                 seed: int | None = None, link: LinkImpairment | None = None) -> None:
        self.profile = profile
        self.controller = controller or profile.controller
        self._plant_link = SimTransport(profile, initial=dict(initial or {}), disturbances=tuple(disturbances),
                                        seed=seed, link=link)
        self.plant = self._plant_link.model
        self.program = build_program(profile, controller)
        self._link = FaultInjector(self._plant_link)
        self._stage = _ForcingInputStage(profile.io.inputs)
        self._clock = _SteppedClock()
        self._recorder = Recorder(self._plant_link)
        self.executor = build_executor(profile, self.program, self._link, simulated=True, clock=self._clock,
                                       input_stage=self._stage, housekeepers=(self._recorder,))
        self._plant_link.use_clock(self._clock)
        self.period = self.executor.period_s
        self._done = False
        self._closed = False
        self._error: BaseException | None = None
        self._link.open()
        self._thread = threading.Thread(target=self._run, name=f"rtctl-testing-{profile.name}", daemon=True)
        self._thread.start()
        self._wait_for_pause()
        self._raise_error()

    # -- the scan thread ---------------------------------------------------------------
    def _run(self) -> None:
        try:
            self.executor.run()
        except _Closing:
            pass
        except BaseException as exc:  # re-raised in the test's thread at its next call
            self._error = exc
        finally:
            self._link.close()
            with self._clock.turn:
                self._done = True
                self._clock.budget = 0
                self._clock.turn.notify_all()

    def _wait_for_pause(self) -> None:
        clock = self._clock
        with clock.turn:
            while not self._done and not (clock.paused and clock.budget == 0):
                clock.turn.wait()

    def _raise_error(self) -> None:
        if self._error is not None:
            error, self._error = self._error, None
            raise error

    # -- stepping ----------------------------------------------------------------------
    def step(self, scans: int = 1) -> int:
        """Run ``scans`` scan cycles; returns how many ran (fewer when the runtime faulted or stopped).

        Raises
        ------
        SessionEnded
            The runtime had already stopped or faulted, or the session is closed.
        """
        if isinstance(scans, bool) or not isinstance(scans, int) or scans < 0:
            raise ValueError(f"step: expected a whole number of scans >= 0, found {scans!r}")
        if self._done or self._closed:
            raise SessionEnded(f"profile {self.profile.name!r}: the runtime is {self.state}"
                               + (f" ({self.fault})" if self.fault else "") + "; no more scans")
        before = self._clock.released
        with self._clock.turn:
            self._clock.budget += scans
            self._clock.turn.notify_all()
        self._wait_for_pause()
        self._raise_error()
        return self._clock.released - before

    def step_for(self, seconds: float) -> int:
        """Run the scans that fit in ``seconds`` of scan time (rounded to whole periods)."""
        return self.step(max(0, round(seconds / self.period)))

    def step_until(self, condition: Callable[[Session], Any], within: float) -> float:
        """Step one scan at a time until ``condition(self)`` is true; returns the scan time it became so, s.

        Raises
        ------
        AssertionError
            It did not become true within ``within`` s of scan time, or the runtime stopped first.
        """
        for _ in range(max(1, round(within / self.period))):
            ran = self.step(1)
            if ran and condition(self):
                return self.t
            if not ran or self.state != "active":
                break
        raise AssertionError(f"condition not met within {within:g} s of scan time (at t = {self.t:.6g} s, "
                             f"state {self.state}{', ' + self.fault if self.fault else ''}; "
                             f"inputs {self.inputs}, outputs {self.outputs})")

    # -- reading ----------------------------------------------------------------------
    @property
    def t(self) -> float:
        """Time of the last scan's input sample, s since the start."""
        return self.executor.t

    @property
    def cycle(self) -> int:
        """Scans completed."""
        return self.executor.cycle

    @property
    def state(self) -> str:
        """``"active"`` (stepping), ``"fault"`` or ``"stopped"``."""
        return self.executor.state.value

    @property
    def fault(self) -> str | None:
        """The fault reason, when the runtime faulted."""
        return self.executor.fault_reason if self.executor.state is State.FAULT else None

    @property
    def inputs(self) -> dict[str, float]:
        """Input channels, SI, as the program saw them in the last scan (forced values included)."""
        return dict(zip(self.executor.image.input_names, self.executor.image.inputs))

    @property
    def outputs(self) -> dict[str, float]:
        """Output channels, SI, as the program wrote them in the last scan."""
        return dict(zip(self.executor.image.output_names, self.executor.image.outputs))

    @property
    def applied(self) -> dict[str, float]:
        """Output channels, SI, after limits: what was sent (the safe values after a fault or stop)."""
        return dict(zip(self.executor.image.output_names, self.executor.applied))

    @property
    def signals(self) -> dict[str, float]:
        """The program's trace signals of the last scan."""
        return dict(zip(self.program.trace_names, self.program.trace))

    @property
    def states(self) -> dict[str, float]:
        """The simulated plant's state, SI."""
        return dict(zip(self.plant.state_names, self._plant_link.x))

    @property
    def stats(self) -> dict:
        """The executor's scan statistics (``rtctl run --stats-json``'s figures)."""
        return self.executor.stats.summary()

    def __getitem__(self, name: str) -> float:
        source, colon, rest = name.partition(":")
        tables = {"input": self.inputs, "output": self.outputs, "trace": self.signals,
                  "state": self.states, "applied": self.applied}
        if colon and source in tables:
            if rest in tables[source]:
                return tables[source][rest]
            raise KeyError(f"no {source} {rest!r}; there are {', '.join(tables[source]) or 'none'}")
        for source in SOURCES:
            if name in tables[source]:
                return tables[source][name]
        raise KeyError(f"no input, output, trace signal or plant state {name!r}; there are "
                       + "; ".join(f"{s}: {', '.join(tables[s]) or 'none'}" for s in SOURCES))

    def trace(self) -> SimulationResult:
        """Every scan so far: ``t``, ``inputs``, ``outputs``, ``applied``, ``trace``, ``states`` by name."""
        return self._recorder.result(self.executor, self.program, self.controller, self.profile)

    # -- forcing, faults, parameters ------------------------------------------------------
    def force(self, name: str, value: float, scans: int | None = None) -> None:
        """Force input channel ``name`` to ``value`` (SI) for the next ``scans`` scans (None: until released)."""
        index = self._input_index(name, "force")
        value = float(value)
        if scans is not None and (isinstance(scans, bool) or not isinstance(scans, int) or scans < 1):
            raise ValueError(f"force {name!r}: expected a whole number of scans >= 1 or None, found {scans!r}")
        self.release(name)
        self._stage.forced.append([index, value, -1 if scans is None else scans])

    def release(self, name: str | None = None) -> None:
        """Release the force on input ``name`` (every forced input when None)."""
        index = None if name is None else self._input_index(name, "release")
        self._stage.forced = [entry for entry in self._stage.forced if index is not None and entry[0] != index]

    def _input_index(self, name: str, what: str) -> int:
        names = self.executor.image.input_names
        if name not in names:
            raise ConfigError(f"{what}: no input channel {name!r}; the profile's io.inputs are {', '.join(names)}")
        return names.index(name)

    @property
    def forced(self) -> dict[str, float]:
        """Forced inputs and their values, SI."""
        names = self.executor.image.input_names
        return {names[entry[0]]: entry[1] for entry in self._stage.forced}

    def link_fault(self, kind: str, scans: int | None = None, *, on: str = "read",
                   channels: Sequence[str] | None = None) -> None:
        """Fail the link's next ``scans`` exchanges (None: until :meth:`restore_link`).

        Parameters
        ----------
        kind
            One of :data:`FAULT_KINDS`: a :class:`~rtctl.transports.base.Status` name the read or write
            returns, or ``"nan"``: the read is OK but delivers NaN on ``channels`` (all when None).
        on
            ``"read"``, ``"write"`` or ``"both"``.
        """
        if kind not in FAULT_KINDS:
            raise ValueError(f"link_fault: expected one of {', '.join(FAULT_KINDS)}, found {kind!r}")
        if on not in ("read", "write", "both"):
            raise ValueError(f"link_fault: on= expected 'read', 'write' or 'both', found {on!r}")
        if kind == "nan" and on != "read":
            raise ValueError("link_fault: 'nan' is what a read delivers; use on='read'")
        if scans is not None and (isinstance(scans, bool) or not isinstance(scans, int) or scans < 1):
            raise ValueError(f"link_fault: expected a whole number of scans >= 1 or None, found {scans!r}")
        image = self.executor.image
        indices = (tuple(range(len(image.input_names))) if channels is None
                   else tuple(self._input_index(c, "link_fault") for c in channels))
        left = -1 if scans is None else scans
        self._link.fail(kind, left, on, indices)

    def restore_link(self) -> None:
        """End every injected link fault; a lost link reconnects at the executor's next attempt."""
        self._link.restore()

    def parameters(self) -> dict[str, float]:
        """The program's online parameters, SI."""
        return self.program.parameters()

    def set_parameters(self, **values: float) -> None:
        """Change online parameters together at this cycle boundary, through the executor's mailbox.

        Raises
        ------
        ConfigError
            The program refused one (then none of them changed).
        """
        mailbox = self.executor.mailbox
        request = mailbox.post(tuple((name, float(v)) for name, v in values.items()))
        mailbox.drain(self.executor.cycle, self.program.set_parameter, self.program.parameters)
        if request.error is not None:
            raise ConfigError(f"{self.program.kind}: {request.error}")

    # -- end ------------------------------------------------------------------------------
    def close(self) -> None:
        """Stop the runtime through its own stop path (safe outputs written once).  Idempotent."""
        if self._closed:
            return
        self._closed = True
        if not self._done:
            self.executor.stop_reason = "test session closed"
            with self._clock.turn:
                self._clock.closing = True
                self._clock.turn.notify_all()
        self._thread.join()
        self._raise_error()

    def __enter__(self) -> Session:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def session(profile: Profile | str | os.PathLike, controller: str | None = None, *,
            overrides: Mapping[str, Any] | None = None, initial: Mapping[str, float] | None = None,
            disturbances: Sequence[Disturbance] = (), seed: int | None = None,
            link: LinkImpairment | None = None) -> Session:
    """A stepping session of ``profile`` (a loaded Profile, a path to its YAML file or a profile name).

    Parameters
    ----------
    controller
        One of the profile's controllers (default: the profile's).
    overrides
        Nested mapping merged over the file before validation, e.g. ``{"plant": {"initial": {"level": 0.5}}}``.
    initial
        Initial plant state by state name, SI, over ``plant.initial``.
    disturbances
        Added to the profile's ``plant.disturbances``.
    seed
        Sensor-noise seed (default ``plant.seed``).
    link
        Latency, jitter and lost samples of the simulated link (default: an ideal link).

    Use it as a context manager: the runtime is stopped at the end of the block.
    """
    if not isinstance(profile, Profile):
        from rtctl.profile.loader import load_profile

        profile = load_profile(os.fspath(profile), dict(overrides) if overrides else None)
    elif overrides:
        raise ValueError("session: overrides apply to a profile file; pass its path, not a loaded Profile")
    return Session(profile, controller, initial=initial, disturbances=disturbances, seed=seed, link=link)


@contextlib.contextmanager
def emulator(profile: Profile | str | os.PathLike, link: str = "modbus-tcp", *, oversample: float = 1.0,
             options: Sequence[str] = (), timeout: float = 30.0) -> Iterator[str]:
    """Start ``rtctl hil serve`` for ``profile`` on 127.0.0.1 (a free port) and yield its URL.

    The emulator runs the profile's plant in real time behind the link's wire
    protocol (``modbus-tcp``, ``modbus-rtu``, ``can``, ``serial``), for
    ``rtctl run --profile P --io URL``.  ``options`` are more ``rtctl hil serve``
    arguments (fault injection: ``["--drop", "0.01"]``).  It is stopped
    (SIGTERM, then SIGKILL after 10 s) when the block ends.

    Raises
    ------
    RuntimeError
        The emulator did not print its URL within ``timeout`` s (its stderr is in the message).
    """
    path = profile.path if isinstance(profile, Profile) else os.fspath(profile)
    command = [sys.executable, "-m", "rtctl", "hil", "serve", "--profile", path, "--link", link,
               "--host", "127.0.0.1", "--port", "0", "--priority", "0", "--oversample", str(oversample),
               *options]
    with tempfile.TemporaryFile("w+", encoding="utf-8") as errors:  # a file: a full pipe would stall it
        process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=errors, text=True)
        try:
            yield _ready_url(process, timeout, errors)
        finally:
            if process.poll() is None:
                process.send_signal(signal.SIGTERM)
            try:
                process.communicate(timeout=10.0)
            except subprocess.TimeoutExpired:
                process.kill()
                process.communicate()


def _ready_url(process: subprocess.Popen, timeout: float, errors) -> str:
    """The URL of the emulator's ``READY <url>`` line."""
    selector = selectors.DefaultSelector()
    selector.register(process.stdout, selectors.EVENT_READ)
    deadline = time.monotonic() + timeout
    while selector.select(max(0.0, deadline - time.monotonic())):
        line = process.stdout.readline()
        if not line:
            break
        if line.startswith("READY "):
            return line[len("READY "):].strip()
    if process.poll() is None:
        process.kill()
    process.communicate()
    errors.seek(0)
    raise RuntimeError(f"rtctl hil serve did not print READY within {timeout:g} s (exit {process.returncode}): "
                       f"{errors.read().strip()[-2000:]}")
