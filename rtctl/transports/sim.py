"""The simulated plant behind the transport contract.

``read(t)`` first integrates the plant from the previous read to ``t`` with the
last written inputs held (zero-order hold, RK4 sub-steps no longer than
``plant.max_step``, disturbances evaluated per sub-step), then turns each
measured signal into what the sensor would deliver: plus Gaussian noise, then
through the input channel's scaling from SI to raw, rounded and clamped (an
ADC, an encoder counter).  ``write`` converts raw outputs back to the plant's
physical inputs through the output channels' scaling.  A profile switches
between this and a field link by ``io.backend`` alone.

A :class:`LinkImpairment` (campaigns, ``rtctl sim --campaign``) makes the
simulated link behave like a slow or lossy one: each exchange takes
``latency`` plus a uniform ``[0, jitter)`` extra, the command written in a
cycle reaches the plant only that long after the cycle's sample (commands
keep their order), a read is lost with probability ``drop`` (``Status.TIMEOUT``:
the executor's I/O fault policy applies), and, on the simulated clock, the
exchange's time passes on the clock, so an exchange longer than the period
is an overrun of the simulated scan exactly as on a real link.  Its draws
come from their own seeded generator, so the sensor noise of a run does not
change with the link settings.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Sequence

from rtctl.plant import build, require
from rtctl.errors import ConfigError
from rtctl.plant.disturbances import DisturbanceSet
from rtctl.profile.record import record
from rtctl.profile.schema import Disturbance, Profile
from rtctl.scaling.linear import ChannelScaling
from rtctl.transports.base import Status, Transport

_OK, _TIMEOUT, _NOT_OPEN = Status.OK, Status.TIMEOUT, Status.NOT_OPEN


@record
class LinkImpairment:
    """A slow, jittery or lossy simulated link.

    Parameters
    ----------
    latency
        Time one exchange takes, s: the command reaches the plant this long after the sample.
    jitter
        Upper bound of a uniform extra delay per exchange, s.
    drop
        Probability that a read is lost (0..1).
    seed
        Seed of the link's own generator (delays and losses).
    """

    latency: float = 0.0
    jitter: float = 0.0
    drop: float = 0.0
    seed: int = 0


class SimTransport(Transport):
    """A plant model integrated in step with the scan, reached through raw channel values.

    Parameters
    ----------
    profile
        Supplies the plant model, its parameters, initial state, sub-step and
        disturbances, and the channels.
    initial
        Initial state overrides by state name (SI), on top of ``plant.initial``.
    disturbances
        Extra disturbances on top of the profile's.
    seed
        Seed of the sensor-noise generator (default ``plant.seed``).
    link
        Latency, jitter and lost samples of the link (none: an ideal link).
    """

    name = "sim"

    def __init__(self, profile: Profile, *, initial: dict[str, float] | None = None,
                 disturbances: Sequence[Disturbance] = (), seed: int | None = None,
                 link: LinkImpairment | None = None) -> None:
        io = profile.io
        super().__init__([c.name for c in io.inputs], [c.name for c in io.outputs])
        require(profile, "the sim backend")
        self.model = build(profile)
        self.max_step = profile.plant.max_step
        start = dict(profile.plant.initial or {})
        start.update(initial or {})
        for name in start:
            if name not in self.model.state_names:
                raise ConfigError(f"initial state {name!r}: the {self.model.model} plant has states "
                                  f"{', '.join(self.model.state_names)}")
        self.initial = [float(start.get(name, 0.0)) for name in self.model.state_names]
        self.x = list(self.initial)
        self._step = self.model.step
        self.t = 0.0
        self.inputs = [0.0] * len(self.model.input_names)        # held physical inputs
        self._driven = [0.0] * len(self.model.input_names)       # inputs + disturbances
        self._offsets = [0.0] * len(self.model.input_names)
        self._input_indices = tuple(range(len(self.model.input_names)))
        self.disturbances = DisturbanceSet(tuple(profile.plant.disturbances) + tuple(disturbances), self.model)
        sensor = [(i, self.model.output_names.index(c.source), ChannelScaling(c.scaling, c.name).to_raw, c.noise)
                  for i, c in enumerate(io.inputs)]
        self._exact = tuple((i, index, to_raw) for i, index, to_raw, noise in sensor if not noise)
        self._noisy = tuple(channel for channel in sensor if channel[3])
        self._actuator = tuple(
            (i, self.model.input_names.index(c.source), ChannelScaling(c.scaling, c.name).to_eng)
            for i, c in enumerate(io.outputs))
        if self._noisy or link is not None:
            import random   # the sensor noise's and the link's generators: a noiseless, unimpaired link draws none
        self._rng = random.Random(profile.plant.seed if seed is None else seed) if self._noisy else None
        self.profile = profile
        #: raw outputs as last written (what a drive would be holding)
        self.last_written = [0.0] * len(io.outputs)
        self.link = link
        self._link_rng = random.Random(f"link-{link.seed}") if link is not None else None
        self._delay = 0.0
        self._pending: deque[tuple[float, list[float]]] = deque()   # (time it reaches the plant, inputs)
        self._clock = None

    def use_clock(self, clock) -> None:
        """Let each exchange's delay pass on ``clock`` (a SimulatedClock) as a real link's would."""
        self._clock = clock

    def _open(self) -> None:
        pass

    def _close(self) -> None:
        pass

    # The exchange is plain Python in this process, so the hooks do the contract's bookkeeping themselves
    # (NOT_OPEN while closed, a count per Status) and are ``read`` and ``write`` too: one call per direction
    # and scan, not Transport's public method and then the hook.  A subclass that extends a hook gets
    # Transport's methods back around it (__init_subclass__), and the hooks leave the counting to them.
    _counts_reads = True
    _counts_writes = True

    def __init_subclass__(cls, **kwargs) -> None:
        super().__init_subclass__(**kwargs)
        if "_read" in vars(cls):
            cls.read, cls._counts_reads = Transport.read, False
        if "_write" in vars(cls):
            cls.write, cls._counts_writes = Transport.write, False

    def _read(self, t: float, raw_inputs: list[float]) -> Status:
        if not self.is_open:
            status = _NOT_OPEN
        else:
            lost = False
            if self.link is None:
                span = t - self.t
                if 0.0 < span <= self.max_step and self.disturbances.empty:
                    # the common case, a scan period within max_step on an undisturbed plant: _integrate's one
                    # sub-step without its call (offsets stay 0.0; n = 1, so h = span, from self.t)
                    driven, inputs, offsets = self._driven, self.inputs, self._offsets
                    for j in self._input_indices:
                        driven[j] = inputs[j] + offsets[j]
                    self.x = self._step(self.t, self.x, driven, span)
                    self.t = t
                else:
                    self._integrate(t)
            else:
                self.advance(t)
                lost = self._link_rng.random() < self.link.drop
                self._delay = self.link.latency + self.link.jitter * self._link_rng.random()
                if self._clock is not None:
                    self._clock.advance_ns(int(round(self._delay * 1e9)))
            if lost:
                status = _TIMEOUT
            else:
                measured = self.model.measure(self.x, self._driven)
                for i, index, to_raw in self._exact:
                    raw_inputs[i] = to_raw(measured[index])
                if self._noisy:
                    gauss = self._rng.gauss
                    for i, index, to_raw, noise in self._noisy:
                        raw_inputs[i] = to_raw(measured[index] + gauss(0.0, noise))
                status = _OK
        if self._counts_reads:
            self.counts[status] += 1
        return status

    def _write(self, t: float, raw_outputs: Sequence[float]) -> Status:
        if not self.is_open:
            status = _NOT_OPEN
        else:
            self.last_written[:] = raw_outputs
            if self.link is None:
                inputs = self.inputs
                for i, index, to_eng in self._actuator:
                    inputs[index] = to_eng(raw_outputs[i])
            else:
                values = list(self.inputs if not self._pending else self._pending[-1][1])
                for i, index, to_eng in self._actuator:
                    values[index] = to_eng(raw_outputs[i])
                arrival = t + self._delay
                if self._pending:
                    arrival = max(arrival, self._pending[-1][0])
                self._pending.append((arrival, values))
            status = _OK
        if self._counts_writes:
            self.counts[status] += 1
        return status

    read, write = _read, _write

    def advance(self, t: float) -> None:
        """Integrate the plant from its current time to ``t`` (s) with the held inputs.

        Commands still on an impaired link reach the plant at their arrival times on the way.
        """
        pending = self._pending
        while pending and pending[0][0] <= t:
            arrival, values = pending.popleft()
            self._integrate(arrival)
            self.inputs[:] = values
        self._integrate(t)

    def _integrate(self, t: float) -> None:
        span = t - self.t
        if span <= 0.0:
            return
        max_step = self.max_step
        # within one max_step, span / max_step <= 1 and the formula's n is 1: skip its int() and divisions
        n = 1 if span <= max_step else int(span / max_step - 1e-9) + 1
        h = span / n
        step, x, t0 = self._step, self.x, self.t
        driven, offsets, inputs = self._driven, self._offsets, self.inputs
        disturbances = self.disturbances
        if disturbances.empty:  # offsets stay 0.0: the same sums, once for all sub-steps
            for j in self._input_indices:
                driven[j] = inputs[j] + offsets[j]
            for k in range(n):
                x = step(t0 + k * h, x, driven, h)
        else:
            for k in range(n):
                tk = t0 + k * h
                disturbances.apply_parameter_changes(tk)
                disturbances.input_offsets(tk, offsets)
                for j in range(len(inputs)):
                    driven[j] = inputs[j] + offsets[j]
                x = step(tk, x, driven, h)
        self.x = x
        self.t = t

    def exchange_time(self) -> float:
        """Measured cost (s) of one scan's read + write: the plant integration over one period.

        Measured on a separate instance so this one's state is untouched; the
        median of 50 periods.
        """
        probe = SimTransport(self.profile)
        probe.open()
        period = self.profile.scan.period
        raw_in = [0.0] * len(self.input_names)
        raw_out = [0.0] * len(self.output_names)
        costs = []
        for k in range(1, 51):
            t0 = time.perf_counter()
            probe.read(k * period, raw_in)
            probe.write(k * period, raw_out)
            costs.append(time.perf_counter() - t0)
        import statistics   # its fractions and decimal: only the real-time feasibility check asks for this

        return statistics.median(costs)

    def state(self) -> dict[str, float]:
        """True plant state by name (SI)."""
        return dict(zip(self.model.state_names, self.x))

    def describe(self) -> str:
        return f"sim ({self.model.model})"


def make(url: str, profile: Profile, **options) -> SimTransport:
    """Factory for ``io.backend: sim``; ``options`` are SimTransport's keyword arguments."""
    return SimTransport(profile, **options)
