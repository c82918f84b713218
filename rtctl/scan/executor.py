"""The fixed-step scan-cycle executor.

One cycle, the same five steps every time::

    wait for the release time (absolute: t0 + n x period)
    1. read     transport -> raw inputs          (a Status, never an exception)
    2. scale    raw inputs -> SI inputs
    3. program  SI inputs -> SI outputs          (None, or a fault reason)
    4. limit    SI outputs -> limits -> raw outputs
    5. write    raw outputs -> transport         (only while ACTIVE)
    housekeeping: statistics, housekeepers (logger, HMI), parameter mailbox,
                  overrun policy, watchdog, stop requests

Overrun policy, as in a PLC: a cycle that ends after the next release time is
counted; the releases it made impossible are skipped (counted as missed
slots), never run as a burst of catch-up cycles; the program is told the
actual elapsed time ``dt``.  Watchdog, as CODESYS's time x sensitivity: fault
on the ``sensitivity``-th consecutive overrun, or on one cycle whose end is more
than ``hard_limit`` after its release.

I/O fault policy: on a bad read or write the program is not run on stale
inputs; the last raw outputs are held for ``hold_cycles`` cycles, then the safe
outputs are written; after ``fault_cycles`` consecutive bad cycles the runtime
faults.  A lost link is reconnected with exponential back-off.  A read that
delivers NaN or +-inf (raw or scaled) is a bad input of kind ``NON_FINITE``.

Defence in depth: a program output that is NaN or +-inf is the fault
:data:`NON_FINITE_OUTPUT` (the safe outputs are written); the output stage
clamps every value it writes, safe values included, to the channel's limits.
A fault breaks out of the cycle before the housekeepers' ``on_cycle``.  When
the program faulted (its fault reason or a non-finite output), that scan had
read and scaled good inputs: ``fault_inputs_read`` is set, and the image still
holds them, so a housekeeper that judges the measurements (the verdicts, the
recorded run of :mod:`rtctl.scan.session`) takes that last sample in its
``stop`` (the data logger's last row holds it too).  A fault of the I/O, the
watchdog or an exception leaves it False: no new measurement, or one the
housekeepers already saw.
Each cycle leaves what it sent in ``cycle_status`` (:class:`CycleStatus`),
``cycle_io`` (the :class:`Status` of a bad read or write, 0 when both were OK)
and ``overrun_slots`` (release slots skipped before it because the previous
cycle overran), for the data logger.
"""

from __future__ import annotations

import gc
import sys
import time
from collections.abc import Sequence

from rtctl.control.program import Program
from rtctl.image import ProcessImage
from rtctl.profile.schema import FaultPolicy, Realtime, Watchdog
from rtctl.scaling.linear import InputStage, OutputStage
from rtctl.scan import rt
from rtctl.scan.lifecycle import CycleStatus, Mailbox, State
from rtctl.scan.stats import PROGRAM_BATCH, ScanStats, StealMeter
from rtctl.transports.base import Status, Transport

_perf_ns = time.perf_counter_ns
_thread_ns = time.thread_time_ns
_RECONNECTABLE = (Status.DISCONNECTED, Status.NOT_OPEN)
_NON_FINITE = Status.NON_FINITE
_INF = float("inf")
_NEVER = 1 << 63  # ns: later than any clock reading
_OK, _HELD, _SAFE = CycleStatus.OK, CycleStatus.HELD, CycleStatus.SAFE
#: fault reason prefix when the program writes NaN or +-inf
NON_FINITE_OUTPUT = "non-finite program output"


class Executor:
    """Runs ``program`` against ``transport`` every ``period_s`` seconds on ``clock``.

    Parameters
    ----------
    period_s
        Scan period, s.
    clock
        :class:`~rtctl.scan.clock.MonotonicClock` or :class:`~rtctl.scan.clock.SimulatedClock`.
    housekeepers
        Objects with ``start(executor)``, ``on_cycle(n, t, image, program)`` and
        ``stop()``; ``on_cycle`` runs in the scan thread and must not block.
    duration_s, max_cycles
        Stop after this much scan time or this many cycles (None: until stopped).
    retained
        Block states handed to ``program.restore_state`` right after
        ``program.start``, before the first cycle (the retain file's, checked
        by :mod:`rtctl.retain` before the run; None: none).
    freeze_gc
        Without ``realtime``: freeze the objects that exist at start (``gc.freeze()``,
        O(1), no collection first) so no full GC pass scans them during the run,
        and unfreeze after.  Real-time runs collect and freeze per ``realtime.gc``.
    """

    def __init__(self, *, period_s: float, clock, transport: Transport, program: Program,
                 image: ProcessImage, input_stage: InputStage, output_stage: OutputStage,
                 watchdog: Watchdog = Watchdog(), fault_policy: FaultPolicy = FaultPolicy(),
                 realtime: Realtime | None = None, housekeepers: Sequence = (),
                 duration_s: float | None = None, max_cycles: int | None = None,
                 freeze_gc: bool = False, retained: dict[str, float] | None = None, warn=None) -> None:
        self.period_ns = int(round(period_s * 1e9))
        self.period_s = self.period_ns * 1e-9
        self.clock = clock
        self.transport = transport
        self.program = program
        self.image = image
        self.input_stage = input_stage
        self.output_stage = output_stage
        self.watchdog = watchdog
        self.fault_policy = fault_policy
        self.realtime = realtime
        self.housekeepers = tuple(housekeepers)
        self.duration_ns = None if duration_s is None else int(round(duration_s * 1e9))
        self.max_cycles = max_cycles
        self.freeze_gc = freeze_gc
        self.retained = retained
        self.warn = warn or (lambda message: None)

        self.state = State.CONFIGURED
        self.stats = ScanStats(self.period_ns, simulated=clock.simulated)
        self.mailbox = Mailbox()
        #: SI outputs after limits, as last sent (the safe values after a stop)
        self.applied = [0.0] * len(image.outputs)
        self.fault_reason: str | None = None
        #: the program faulted in a scan whose good inputs are still in the image and no housekeeper saw
        self.fault_inputs_read = False
        self.stop_reason: str | None = None
        self.realtime_applied: list[str] = []
        self.cycle = 0
        self.t = 0.0
        #: wall time of the last program step, ns
        self.last_program_ns = 0
        #: wake-up latency of the current cycle (wake-up minus release), ns
        self.last_latency_ns = 0
        #: what this cycle sent (CycleStatus), the Status of its bad read/write (0: OK), slots skipped before it
        self.cycle_status = 0
        self.cycle_io = 0
        self.overrun_slots = 0
        self._stop_request: str | None = None
        self._steal: StealMeter | None = None

    # -- control from outside the scan thread ---------------------------------------------
    def request_stop(self, reason: str = "stop requested") -> None:
        """Ask the loop to stop at the next cycle boundary (signal- and thread-safe)."""
        self._stop_request = reason

    # -- the loop ----------------------------------------------------------------------------
    def run(self) -> State:
        """Run until stopped, the duration is reached, or a fault; returns the final state."""
        self._start()
        try:
            self.transport.start_exchange()
            self._loop()
        finally:
            self._finish()
        return self.state

    def _start(self) -> None:
        self.program.bind(self.image)
        self.output_stage.reset()
        # nothing computed yet: a hold before the first good cycle holds the safe outputs
        self.image.raw_outputs[:] = self.output_stage.safe_raw()
        self.applied[:] = self.output_stage.safe
        started = []
        try:
            for keeper in self.housekeepers:
                keeper.start(self)
                started.append(keeper)
        except BaseException:  # one that cannot start stops the ones before it (an HMI server process ...)
            for keeper in reversed(started):
                keeper.stop()
            raise
        self._switch_interval = sys.getswitchinterval()
        if self.realtime is not None:
            self.realtime_applied = rt.apply_realtime(self.realtime, self.warn)
            self.realtime_applied.append(rt.freeze_gc(self.realtime.gc))
        elif self.freeze_gc:
            gc.freeze()
        if not self.clock.simulated:
            # another Python thread (status, HMI server, logger) holds the GIL at most this long
            sys.setswitchinterval(min(max(self.period_s / 10.0, 5e-5), self._switch_interval))
            self._steal = StealMeter()
        self.stats.watch_gc()

    def _loop(self) -> None:
        clock, period_ns, stats = self.clock, self.period_ns, self.stats
        image, transport, program = self.image, self.transport, self.program
        raw_inputs, inputs, outputs, raw_outputs = image.raw_inputs, image.inputs, image.outputs, image.raw_outputs
        applied = self.applied
        scale_inputs, limit_outputs = self.input_stage.apply, self.output_stage.apply
        # bound once: a housekeeper may choose its on_cycle in start() (the recorders, the hand-off), not later
        on_cycles = tuple(keeper.on_cycle for keeper in self.housekeepers)
        hold_cycles, fault_cycles = self.fault_policy.hold_cycles, self.fault_policy.fault_cycles
        sensitivity = self.watchdog.sensitivity
        hard_limit_ns = int(self.watchdog.hard_limit * 1e9)
        safe_raw = self.output_stage.safe_raw()
        safe = self.output_stage.safe
        duration_ns, max_cycles = self.duration_ns, self.max_cycles
        steal = self._steal if self._steal is not None and self._steal.available else None
        # Mailbox.pending() without its call each cycle: both stay the same objects for the whole run
        waiting, ramps = self.mailbox.waiting, self.mailbox.ramps
        # on the simulated clock only the program's compute time is real (ScanStats): no CPU clock read per cycle,
        # and the program times are counted in batches (ScanStats), a wall clock's one by one as they come
        wall = not clock.simulated
        program_times = stats.program_times
        add_program = stats.program.add if wall else program_times.append
        cpu_start = program_ns = 0

        t0 = clock.now_ns()
        slot = 0
        release = t0
        stop_ns = t0 + duration_ns if duration_ns is not None else _NEVER  # the first wake-up time that stops
        previous_wake = t0 - period_ns
        consecutive_overruns = 0
        bad_cycles = 0
        reconnect_at = 0.0
        backoff = self.fault_policy.reconnect_min
        self.state = State.ACTIVE
        program.start(0.0)
        if self.retained:
            program.restore_state(self.retained)

        while True:
            wake = clock.sleep_until_ns(release)
            self.last_latency_ns = wake - release
            if wake >= stop_ns:
                self.stop_reason = "duration reached"
                self.t = (wake - t0) * 1e-9  # the safe outputs are written at the stop
                break
            if wall:
                cpu_start = _thread_ns()
            t = (wake - t0) * 1e-9
            dt = (wake - previous_wake) * 1e-9
            previous_wake = wake
            self.t = t
            try:
                # 1. read
                status = transport.read(t, raw_inputs)
                if not status:
                    # 2. scale to engineering units
                    scale_inputs(raw_inputs, inputs)
                    check = sum(raw_inputs, sum(inputs, 0.0))
                    # check - check is NaN when a value is NaN or +-inf (or the sum overflows: then look closer);
                    # a float start keeps sum() on its float loop (from the int 0 it adds object by object)
                    if check - check and (_non_finite(raw_inputs) or _non_finite(inputs)):
                        status = _NON_FINITE
                if not status:
                    # 3. program
                    p0 = _perf_ns()
                    reason = program.scan(t, dt, image)
                    self.last_program_ns = program_ns = _perf_ns() - p0
                    add_program(program_ns)
                    if reason is not None:
                        self._fault(t, reason)
                        self.fault_inputs_read = True
                        break
                    check = sum(outputs, 0.0)
                    if check - check and _non_finite(outputs):
                        self._fault(t, _non_finite_output(image))
                        self.fault_inputs_read = True
                        break
                    # 4. limits, scale to raw
                    limit_outputs(t, dt, outputs, applied, raw_outputs)
                    self.cycle_status = _OK
                elif bad_cycles >= hold_cycles:
                    raw_outputs[:] = safe_raw
                    applied[:] = safe
                    stats.safe_cycles += 1
                    self.cycle_status = _SAFE
                else:
                    self.cycle_status = _HELD
                # 5. write
                write_status = transport.write(t, raw_outputs)
            except Exception as exc:  # a bug in a program or transport must still end in the safe state
                self._fault(t, f"{type(exc).__name__} in the scan: {exc}")
                break

            # housekeeping
            self.cycle_io = io = status or write_status
            if io:
                bad_cycles += 1
                stats.io_bad_cycles += 1
                if bad_cycles >= fault_cycles:
                    detail = transport.detail() if Status.DEVICE_EXCEPTION in (status, write_status) else ""
                    self._fault(t, f"I/O fault: {Status(io).name.lower()} "
                                   f"for {bad_cycles} consecutive cycles on {transport.describe()}"
                                   + (f": {detail}" if detail else ""))
                    break
                lost = status in _RECONNECTABLE or write_status in _RECONNECTABLE
                if lost and t >= reconnect_at:
                    if transport.reconnect():
                        backoff = self.fault_policy.reconnect_min
                    else:
                        backoff = min(2.0 * backoff if backoff else self.fault_policy.reconnect_min,
                                      self.fault_policy.reconnect_max)
                    reconnect_at = t + backoff
            else:
                bad_cycles = 0
            for on_cycle in on_cycles:
                on_cycle(self.cycle, t, image, program)
            if waiting or ramps:
                self.mailbox.drain(self.cycle, program.set_parameter, program.parameters, dt)
            self.cycle += 1

            end = clock.now_ns()
            if wall:
                cpu = _thread_ns() - cpu_start
                stats.add_latency(wake - release)  # before the count: the count indexes the latency ring
                stats.cycle.add(end - wake)
                stats.cpu.add(cpu)
                if slot:
                    stats.period.add(int(dt * 1e9 + 0.5))
            else:  # the program's real time stands for the cycle's CPU time when an overrun is classified
                cpu = program_ns
                program_ns = 0
                if len(program_times) >= PROGRAM_BATCH:
                    stats.count_program_times()
            stats.cycles += 1

            if steal is not None:
                steal.refresh(end)
            next_release = release + period_ns
            tripped = end - release > hard_limit_ns
            if end > next_release or tripped:  # the cycle that trips the hard limit is an overrun too
                if cpu > period_ns and (steal is None or 2.0 * steal.stolen_ns() < cpu - period_ns):
                    stats.overruns_runtime += 1
                else:
                    stats.overruns_host += 1
                if tripped:
                    self._fault(t, f"watchdog: cycle ended {(end - release) / 1e6:.3f} ms after its release, "
                                   f"hard limit {hard_limit_ns / 1e6:g} ms")
                    break
                consecutive_overruns += 1
                if consecutive_overruns >= sensitivity:
                    self._fault(t, f"watchdog: {consecutive_overruns} consecutive overruns of the "
                                   f"{period_ns / 1e6:g} ms period")
                    break
                next_slot = -(-(end - t0) // period_ns)
                self.overrun_slots = next_slot - slot - 1
                stats.missed_slots += self.overrun_slots
                slot = next_slot
            else:
                consecutive_overruns = 0
                self.overrun_slots = 0
                slot += 1
            release = t0 + slot * period_ns

            if self._stop_request is not None:
                self.stop_reason = self._stop_request
                break
            if max_cycles is not None and self.cycle >= max_cycles:
                self.stop_reason = "cycle count reached"
                break

    def _fault(self, t: float, reason: str) -> None:
        self.state = State.FAULT
        self.fault_reason = reason
        self.t = t

    def _finish(self) -> None:
        """Leave ACTIVE: write the safe outputs once, stop housekeepers, undo real-time set-up."""
        if self.state is State.ACTIVE or self.state is State.CONFIGURED:
            self.state = State.STOPPED
        safe_raw = self.output_stage.safe_raw()
        self.image.raw_outputs[:] = safe_raw
        self.applied[:] = self.output_stage.safe
        self.cycle_status = CycleStatus.FAULT if self.state is State.FAULT else CycleStatus.STOPPED
        self.overrun_slots = 0
        self.cycle_io = self.transport.write(self.t, safe_raw) if self.transport.is_open else Status.NOT_OPEN
        self.stats.unwatch_gc()
        if self._steal is not None:
            self.stats.host_steal_ms = self._steal.total_since_start_ms()
            self._steal.close()
        sys.setswitchinterval(self._switch_interval)
        if self.realtime is not None:
            rt.restore(self.realtime)
        elif self.freeze_gc:
            gc.unfreeze()
        for keeper in self.housekeepers:
            keeper.stop()


def _non_finite(values: list[float]) -> bool:
    """True when a value is NaN or +-inf."""
    return not all(-_INF < v < _INF for v in values)


def _non_finite_output(image: ProcessImage) -> str:
    """The fault reason naming the program outputs that are NaN or +-inf (formatted once, on the fault)."""
    bad = [f"{name}={value!r}" for name, value in zip(image.output_names, image.outputs) if not -_INF < value < _INF]
    return f"{NON_FINITE_OUTPUT}: {', '.join(bad)}; safe outputs written"
