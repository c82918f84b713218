"""The plant emulator: the profile's plant model integrated in real time.

It plays the machine for hardware-in-the-loop tests: a thread integrates the
plant (:func:`rtctl.plant.build`: a seed model, a generic plant or the user's
own) on its own absolute-deadline monotonic loop at ``oversample`` x the
controller's scan rate, and the device servers (Modbus, CAN, serial) read its encoders and
drive its actuators through :meth:`raw_inputs` and :meth:`command`.

Conversions are the profile's channel scalings, exactly as the simulated
backend applies them (:class:`rtctl.scaling.linear.ChannelScaling`): a
measured signal becomes a raw input with ``to_raw`` (rounded and clamped like
an encoder counter), a written raw output becomes the plant's physical input
with ``to_eng``.  A late tick integrates the real elapsed time (in sub-steps
no longer than ``plant.max_step``): the plant does not wait for a stalled host.

The plant is held at its initial state until cyclic exchange has begun:
:data:`RELEASE_RUN` commands in a row with the drive enabled, each within two
scan periods of the one before.  A simulated run starts its plant at the first
scan; the runtime's start-up before that (a probe read for the feasibility
check, then mlockall and a GC freeze, ~0.1 s here) would otherwise let the
pendulum fall before the controller runs.  The HIL plant's t = 0 is therefore
two scans after the runtime's first cycle.
"""

from __future__ import annotations

import random
import threading
import time
from collections.abc import Sequence
from typing import Any

from rtctl.plant import build, require
from rtctl.errors import ConfigError
from rtctl.plant.model import PlantModel, integrate
from rtctl.scaling.linear import ChannelScaling

from rtctl_hil.faults import FaultInjector, FaultPlan
from rtctl_hil.watchdog import DriveWatchdog

#: enabled commands in a row, each within two scan periods of the last, that start the plant
RELEASE_RUN = 3


class PlantEmulator:
    """Real-time plant with raw, scaled I/O for the device servers.

    Parameters
    ----------
    profile
        The machine profile (plant, io channels, scan period).
    oversample
        Integration ticks per controller scan (>= 1).
    faults
        The fault plan; the emulator itself applies ``freeze_at``.
    plant
        A plant model instance; default: the profile's model with its params.
    """

    def __init__(self, profile: Any, oversample: float = 2.0, faults: FaultPlan | None = None,
                 plant: PlantModel | None = None) -> None:
        if not oversample >= 1.0:  # NaN too
            raise ConfigError(f"emulator oversample must be >= 1 (a rate >= the controller's), got {oversample}")
        self.profile = profile
        require(profile, "the plant emulator")
        if plant is None:
            plant = build(profile)
        self.plant = plant
        self.period = profile.scan.period
        self.tick_period = profile.scan.period / oversample
        self.max_step = min(profile.plant.max_step, self.tick_period)
        #: reads and commands closer than this (s) to the last integration do not integrate again
        self.resolution = min(0.1 * self.tick_period, 1e-4)
        self.faults = FaultInjector(faults or FaultPlan())
        inputs, outputs = profile.io.inputs, profile.io.outputs
        in_scaling = [ChannelScaling(c.scaling, c.name) for c in inputs]
        in_signal = [_index(plant.output_names, c, "measured signal", plant) for c in inputs]
        out_scaling = [ChannelScaling(c.scaling, c.name) for c in outputs]
        out_signal = [_index(plant.input_names, c, "input", plant) for c in outputs]
        #: (measured signal index, to_raw, noise sd) per input channel; (plant input index, to_eng) per output
        self._in_channels = tuple(zip(in_signal, [s.to_raw for s in in_scaling], [float(c.noise) for c in inputs]))
        self._noisy = any(noise > 0.0 for _, _, noise in self._in_channels)
        self._out_channels = tuple(zip(out_signal, [s.to_eng for s in out_scaling]))
        initial = profile.plant.initial or {}
        unknown = set(initial) - set(plant.state_names)
        if unknown:
            raise ConfigError(f"plant.initial: unknown states {sorted(unknown)}; states are {plant.state_names}")
        self.x = [float(initial.get(name, 0.0)) for name in plant.state_names]
        self.u = [0.0] * len(plant.input_names)
        self._pending = list(self.u)
        #: the raw outputs of the last command, as received, and how many commands came
        self.commanded: tuple[float, ...] = ()
        self.commands = 0
        #: (t since release, raw outputs...) of every command after the release
        self.command_log: list[tuple[float, ...]] = []
        self._random = random.Random(profile.plant.seed)
        self._lock = threading.Lock()
        #: the (state, input) lists the last noise-free sample was taken of, and that sample: the lists are
        #: replaced, never changed in place, so the same two objects mean the same sample
        self._sampled: tuple[Any, Any, tuple[float, ...]] = (None, None, ())
        #: the raw outputs the held input was converted from (:meth:`command`)
        self._converted: tuple[float, ...] | None = None
        self._raw = self._sample(self.x)
        #: increments each integration tick (wraps at 2**16); frozen with the encoder
        self.counter = 0
        self.enabled = True
        #: the drive reports a fault (status word fault bit) while set
        self.drive_fault = False
        #: the drive's supervision of its master (armed by the device server with the time the runtime set)
        self.watchdog = DriveWatchdog(self._fault_reaction)
        #: times the drive went from disabled to enabled after a watchdog trip (0 unless a reset came first)
        self.enables_after_trip = 0
        self.t = 0.0
        self.ticks = 0
        self.late_ticks = 0
        self.record: list[tuple[float, ...]] = []
        self.record_every = max(1, int(round(oversample)))
        self._thread: threading.Thread | None = None
        self._ticked = threading.Event()
        self._running = False
        self._last = 0.0
        self.started = 0.0
        #: set by the first command; until then the plant is held at its initial state
        self.released = False
        self.released_at = 0.0
        #: set with ``released`` (a device process announces it: ``RELEASED`` on stdout)
        self.release_event = threading.Event()
        self._run = 0
        self._last_command = -1e9

    # -- device-server side -----------------------------------------------------
    def raw_inputs(self) -> tuple[float, ...]:
        """Raw inputs in ``io.inputs`` order (encoder counts, ...), sampled now.

        Encoders are counters: a read sees the plant at the moment of the read
        (advanced from the last tick or command), unless the encoder is frozen.
        Within :attr:`resolution` of the last advance it sees that state.
        """
        if self.faults.frozen(self.t):
            return self._raw
        with self._lock:
            self._advance(time.monotonic())
            self._raw = self._sample(self.x)
        return self._raw

    def command(self, raw_outputs: Sequence[float]) -> None:
        """Apply raw outputs in ``io.outputs`` order to the plant's inputs (held until the next).

        The plant is first advanced to this instant with the old input, so the
        new one takes effect exactly when it arrives, not at the next tick.
        """
        self.commanded = commanded = tuple(raw_outputs)
        self.commands += 1
        if self.released:
            self.command_log.append((self.now(), *commanded))
        if commanded == self._converted and self.u is self._pending:
            u = self._pending   # the same outputs again, the input they set still held: nothing to convert
        else:
            u = list(self.u)
            for value, (index, to_eng) in zip(commanded, self._out_channels):
                u[index] = to_eng(value)
            self._converted = commanded
        with self._lock:
            now = time.monotonic()
            if not self.released:
                cyclic = now - self._last_command <= 2.0 * self.period
                self._run = (self._run + 1 if cyclic else 1) if self.enabled else 0
                self._last_command = now
                if self._run >= RELEASE_RUN:
                    self.released_at = self._last = now
                    self.released = True
                    self.release_event.set()
            self._advance(now)
            self._pending = u
            if self.enabled:
                self.u = u

    @property
    def faulted(self) -> bool:
        """The status word's fault bit: an injected drive fault, or a watchdog trip not yet reset."""
        return self.drive_fault or self.watchdog.tripped

    def set_enabled(self, enabled: bool) -> None:
        """A disabled drive applies no input (zero) until enabled again; a faulted drive stays disabled."""
        if enabled and self.faulted:
            enabled = False
        if enabled == self.enabled:
            return
        with self._lock:
            self._advance(time.monotonic())
            self.enabled = enabled
            self.u = list(self._pending) if enabled else [0.0] * len(self.u)
            if enabled and self.watchdog.trips:
                self.enables_after_trip += 1
            if not enabled and self.released and self.faults.plan.silent_at_disable:
                self.faults.silent = True  # this command's reply is the first one not sent

    def _fault_reaction(self) -> None:
        """The watchdog lapsed: outputs to zero, the drive disabled (the held command is dropped too)."""
        with self._lock:
            self._advance(time.monotonic())
            self.enabled = False
            self.u = [0.0] * len(self.u)
            self._pending = list(self.u)

    def reset_fault(self) -> None:
        """The link's fault-reset sequence arrived: clear a watchdog trip (an injected fault stays)."""
        self.watchdog.reset()

    def now(self) -> float:
        """Seconds since the first command (the fault plan's clock); 0 before it."""
        return time.monotonic() - self.released_at if self.released else 0.0

    # -- the plant loop -----------------------------------------------------------
    def _sample(self, x: list[float]) -> tuple[float, ...]:
        """The raw inputs of state ``x`` with the held input; a noise-free one is taken again only when either changed."""
        u = self.u
        if not self._noisy:
            sampled_x, sampled_u, raw = self._sampled
            if x is not sampled_x or u is not sampled_u:
                measured = self.plant.measure(x, u)
                raw = tuple([to_raw(measured[index]) for index, to_raw, _ in self._in_channels])
                self._sampled = (x, u, raw)
            return raw
        measured = self.plant.measure(x, u)
        raw = []
        for index, to_raw, noise in self._in_channels:
            value = measured[index]
            if noise > 0.0:
                value += self._random.gauss(0.0, noise)
            raw.append(to_raw(value))
        return tuple(raw)

    def _advance(self, now: float) -> None:
        """Integrate from the last instant to ``now`` (monotonic s) with the held input; lock held.

        A span shorter than :attr:`resolution` is left for the next advance (an
        RK4 step costs tens of µs): an input change lands up to that late.
        """
        span = now - self._last
        if span < self.resolution or not self.released:
            return
        self._last = now
        self.x = integrate(self.plant, self.t, self.x, self.u, span, self.max_step)
        self.t += span

    def tick(self, now: float) -> None:
        """One loop tick: advance to ``now``, take a new sample (the sample counter counts these)."""
        with self._lock:
            if now - self._last >= self.tick_period:  # reads and commands keep it current otherwise
                self._advance(now)
            self.ticks += 1
            if not self.faults.frozen(self.t):
                self._raw = self._sample(self.x)
                self.counter = (self.counter + 1) & 0xFFFF
            if self.ticks % self.record_every == 0:
                self.record.append((self.t, *self.x, *self.u))
        self._ticked.set()

    def wait_tick(self, timeout: float = 1.0) -> bool:
        """Block until the plant has advanced once more (paces a client like a scan would)."""
        self._ticked.clear()
        return self._ticked.wait(timeout)

    def start(self) -> None:
        self.started = time.monotonic()
        self._running = True
        self._thread = threading.Thread(target=self._loop, name="plant", daemon=True)
        self._thread.start()

    def _loop(self) -> None:
        tick, started = self.tick_period, self.started
        deadline = started
        while self._running:
            deadline += tick
            delay = deadline - time.monotonic()
            if delay > 0.0:
                time.sleep(delay)
            now = time.monotonic()
            if now - deadline > tick:
                self.late_ticks += 1
                deadline = now
            if self.enabled:  # a disabled drive has nothing to stop (after a clean close it stays disabled)
                self.watchdog.check(now)
            if self.released:
                self.tick(now)

    def stop(self) -> None:
        self._running = False
        if self._thread is not None:
            self._thread.join(timeout=1.0)
            self._thread = None

    def summary(self) -> dict[str, Any]:
        return {"t": self.t, "ticks": self.ticks, "enabled": self.enabled, "late_ticks": self.late_ticks, "tick": self.tick_period,
                "state": dict(zip(self.plant.state_names, self.x)), "faults": dict(self.faults.counts),
                "watchdog": {**self.watchdog.summary(), "enables_after_trip": self.enables_after_trip}}

    def save_record(self, path: str) -> None:
        """Write the true plant trajectory (t, states, inputs) and the command log as a .npz file."""
        import numpy as np

        data = np.array(self.record, dtype=float).reshape(-1, 1 + len(self.x) + len(self.u))
        columns = {"t": data[:, 0]}
        for i, name in enumerate(self.plant.state_names):
            columns[name] = data[:, 1 + i]
        for i, name in enumerate(self.plant.input_names):
            columns["u_" + name] = data[:, 1 + len(self.x) + i]
        commands = np.array(self.command_log, dtype=float).reshape(-1, 1 + len(self._out_channels))
        columns["command_t"] = commands[:, 0]
        for i, channel in enumerate(self.profile.io.outputs):
            columns["command_" + channel.name] = commands[:, 1 + i]
        np.savez(path, **columns)


def _index(names: Sequence[str], channel: Any, what: str, plant: PlantModel) -> int:
    try:
        return list(names).index(channel.source)
    except ValueError:
        raise ConfigError(f"channel {channel.name!r}: signal {channel.source!r} is not a {what} of plant "
                          f"{type(plant).__name__}; it has {list(names)}") from None
