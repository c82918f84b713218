"""The scan executor on the simulated clock: deadlines, overruns, watchdog, lifecycle, I/O faults, mailbox."""

from __future__ import annotations

import time

import pytest

from rtctl.control.program import Program
from rtctl.errors import ConfigError
from rtctl.image import ProcessImage
from rtctl.profile.schema import Channel, FaultPolicy, LinearScaling, Watchdog
from rtctl.scaling.linear import InputStage, OutputStage
from rtctl.scan.clock import SimulatedClock
from rtctl.scan.executor import Executor
from rtctl.scan.lifecycle import State
from rtctl.transports.base import Status, Transport

PERIOD = 1e-3
PERIOD_NS = 1_000_000


class RecordingTransport(Transport):
    """A link whose reads return scripted statuses and whose writes are recorded with their time."""

    name = "recording"

    def __init__(self, read_statuses=None, reconnect_ok=True):
        super().__init__(["position"], ["command"])
        self.read_statuses = dict(read_statuses or {})
        self.reads = 0
        self.writes: list[tuple[float, float]] = []
        self.reconnects = 0
        self.reconnect_ok = reconnect_ok

    def _open(self):
        pass

    def _close(self):
        pass

    def _read(self, t, raw_inputs):
        status = self.read_statuses.get(self.reads, Status.OK)
        self.reads += 1
        raw_inputs[0] = 100.0 * t
        return status

    def _write(self, t, raw_outputs):
        self.writes.append((t, raw_outputs[0]))
        return Status.OK

    def reconnect(self):
        self.reconnects += 1
        return self.reconnect_ok


class ScriptedProgram(Program):
    """Writes command = 1 + cycle number; per-cycle actions model long compute, faults and bugs."""

    kind = "scripted"
    trace_names = ("dt",)

    def __init__(self, clock=None, stall=None, fault_at=None, raise_at=None, burn_cpu_at=()):
        super().__init__()
        self.clock = clock
        self.stall = dict(stall or {})
        self.fault_at = fault_at
        self.raise_at = raise_at
        self.burn_cpu_at = set(burn_cpu_at)
        self.calls: list[tuple[float, float, float]] = []
        self.gain = 1.0

    def bind(self, image):
        self.i = image.input_index("position")
        self.o = image.output_index("command")

    def scan(self, t, dt, image):
        n = len(self.calls)
        self.calls.append((t, dt, image.inputs[self.i]))
        self.trace[0] = dt
        if n == self.fault_at:
            return "scripted fault"
        if n == self.raise_at:
            raise ZeroDivisionError("scripted bug")
        if n in self.burn_cpu_at:
            start = time.thread_time_ns()
            while time.thread_time_ns() - start < 2 * PERIOD_NS:
                pass
        if n in self.stall:
            self.clock.advance_ns(self.stall[n])
        image.outputs[self.o] = self.gain * (1.0 + n)
        return None

    def parameters(self):
        return {"gain": self.gain, "offset": 0.0}

    def set_parameter(self, name, value):
        if name == "offset":
            raise ConfigError("offset is read-only in this test")
        self.gain = value


def make_executor(program, transport, clock, **kwargs):
    channels_in = [Channel(name="position", unit="m", scaling=LinearScaling(raw=(0.0, 100.0), eng=(0.0, 1.0), clamp=False))]
    channels_out = [Channel(name="command", unit="V", limits=(-50.0, 50.0), safe=0.0)]
    return Executor(period_s=PERIOD, clock=clock, transport=transport, program=program,
                    image=ProcessImage(["position"], ["command"]), input_stage=InputStage(channels_in),
                    output_stage=OutputStage(channels_out), **kwargs)


def test_releases_are_absolute_and_inputs_scaled():
    clock = SimulatedClock()
    program = ScriptedProgram()
    transport = RecordingTransport()
    executor = make_executor(program, transport, clock, max_cycles=5)
    with transport:
        assert executor.run() is State.STOPPED
    assert [t for t, _, _ in program.calls] == pytest.approx([0.0, 1e-3, 2e-3, 3e-3, 4e-3])
    assert [dt for _, dt, _ in program.calls] == pytest.approx([PERIOD] * 5)
    assert [x for _, _, x in program.calls] == pytest.approx([0.0, 1e-3, 2e-3, 3e-3, 4e-3])  # raw 100*t -> eng t
    # five writes while active, then the safe output once
    assert [v for _, v in transport.writes] == [1.0, 2.0, 3.0, 4.0, 5.0, 0.0]
    assert executor.stats.overruns == 0 and executor.stats.missed_slots == 0


def test_overrun_skips_missed_slots_and_reports_actual_dt():
    clock = SimulatedClock()
    program = ScriptedProgram(clock=clock, stall={2: int(2.5 * PERIOD_NS)})
    executor = make_executor(program, RecordingTransport(), clock, max_cycles=5)
    executor.transport.open()
    executor.run()
    times = [t for t, _, _ in program.calls]
    # cycle 2 started at 2 ms and ended at 4.5 ms: slots 3 and 4 are skipped, the next cycle runs at 5 ms
    assert times == pytest.approx([0.0, 1e-3, 2e-3, 5e-3, 6e-3])
    assert program.calls[3][1] == pytest.approx(3e-3)
    stats = executor.stats
    assert stats.overruns == 1 and stats.missed_slots == 2
    assert stats.overruns_host == 1 and stats.overruns_runtime == 0  # time passed without CPU: a host stall


def test_overrun_with_cpu_longer_than_the_period_is_the_runtimes_own():
    clock = SimulatedClock()
    program = ScriptedProgram(clock=clock, stall={1: int(2.2 * PERIOD_NS)}, burn_cpu_at={1})
    executor = make_executor(program, RecordingTransport(), clock, max_cycles=3)
    executor.transport.open()
    executor.run()
    assert executor.stats.overruns_runtime == 1 and executor.stats.overruns_host == 0


def test_watchdog_faults_on_the_nth_consecutive_overrun():
    clock = SimulatedClock()
    stall = {n: int(1.5 * PERIOD_NS) for n in range(2, 10)}
    program = ScriptedProgram(clock=clock, stall=stall)
    transport = RecordingTransport()
    executor = make_executor(program, transport, clock, watchdog=Watchdog(sensitivity=3, hard_limit=0.5),
                             max_cycles=20)
    transport.open()
    assert executor.run() is State.FAULT
    assert "3 consecutive overruns" in executor.fault_reason
    assert len(program.calls) == 5 and transport.writes[-1][1] == 0.0


def test_watchdog_faults_on_one_cycle_past_the_hard_limit():
    clock = SimulatedClock()
    program = ScriptedProgram(clock=clock, stall={3: 60 * PERIOD_NS})
    executor = make_executor(program, RecordingTransport(), clock, watchdog=Watchdog(sensitivity=100, hard_limit=0.05))
    executor.transport.open()
    assert executor.run() is State.FAULT
    assert "hard limit 50 ms" in executor.fault_reason
    # the cycle that tripped the hard limit is an overrun in the statistics too
    assert executor.stats.overruns == 1 and executor.stats.cycles == 4


def test_program_fault_writes_safe_outputs_and_stops():
    clock = SimulatedClock()
    transport = RecordingTransport()
    executor = make_executor(ScriptedProgram(fault_at=3), transport, clock, max_cycles=10)
    transport.open()
    assert executor.run() is State.FAULT
    assert executor.fault_reason == "scripted fault"
    assert [v for _, v in transport.writes] == [1.0, 2.0, 3.0, 0.0]
    assert executor.applied == [0.0]


def test_an_exception_in_the_scan_is_a_fault_not_a_crash():
    clock = SimulatedClock()
    transport = RecordingTransport()
    executor = make_executor(ScriptedProgram(raise_at=1), transport, clock, max_cycles=10)
    transport.open()
    assert executor.run() is State.FAULT
    assert "ZeroDivisionError" in executor.fault_reason
    assert transport.writes[-1][1] == 0.0


def test_nothing_is_written_before_active_and_stop_requests_end_cleanly():
    clock = SimulatedClock()
    transport = RecordingTransport()
    program = ScriptedProgram()
    executor = make_executor(program, transport, clock)
    assert executor.state is State.CONFIGURED and transport.writes == []

    class StopAfter:
        def start(self, ex):
            self.ex = ex

        def on_cycle(self, n, t, image, prog):
            if n == 2:
                self.ex.request_stop("SIGTERM")

        def stop(self):
            pass

    executor.housekeepers = (StopAfter(),)
    transport.open()
    assert executor.run() is State.STOPPED
    assert executor.stop_reason == "SIGTERM"
    assert [v for _, v in transport.writes] == [1.0, 2.0, 3.0, 0.0]


def test_io_fault_policy_holds_then_writes_safe_then_faults():
    clock = SimulatedClock()
    bad = {n: Status.TIMEOUT for n in range(3, 30)}
    transport = RecordingTransport(read_statuses=bad)
    program = ScriptedProgram()
    executor = make_executor(program, transport, clock, fault_policy=FaultPolicy(hold_cycles=2, fault_cycles=6))
    transport.open()
    assert executor.run() is State.FAULT
    assert "timeout for 6 consecutive cycles" in executor.fault_reason
    values = [v for _, v in transport.writes]
    # three good cycles; of the six bad ones two hold the last output and four write the safe
    # output; then the fault's own safe-state write
    assert values == [1.0, 2.0, 3.0] + [3.0, 3.0] + [0.0] * 4 + [0.0]
    assert len(program.calls) == 3  # the program never runs on stale inputs


def test_io_recovers_and_reconnects_with_backoff():
    clock = SimulatedClock()
    bad = {n: Status.DISCONNECTED for n in range(2, 200)}
    transport = RecordingTransport(read_statuses=bad, reconnect_ok=False)
    executor = make_executor(ScriptedProgram(), transport, clock,
                             fault_policy=FaultPolicy(hold_cycles=1, fault_cycles=400, reconnect_min=0.01,
                                                      reconnect_max=0.04), max_cycles=250)
    transport.open()
    assert executor.run() is State.STOPPED
    # back-off 10, 20, 40, 40 ... ms over ~198 ms of outage: far fewer attempts than cycles
    assert 4 <= transport.reconnects <= 8
    assert executor.stats.io_bad_cycles == 198


def test_mailbox_applies_groups_atomically_at_a_cycle_boundary():
    clock = SimulatedClock()
    program = ScriptedProgram()
    transport = RecordingTransport()

    class Poster:
        def start(self, ex):
            self.ex = ex

        def on_cycle(self, n, t, image, prog):
            if n == 1:
                self.good = self.ex.mailbox.post((("gain", 2.0),))
                self.bad = self.ex.mailbox.post((("gain", 5.0), ("offset", 1.0)))

        def stop(self):
            pass

    poster = Poster()
    executor = make_executor(program, transport, clock, housekeepers=(poster,), max_cycles=4)
    transport.open()
    executor.run()
    assert poster.good.wait(0) and poster.good.cycle == 1
    assert not poster.bad.wait(0) and "read-only" in poster.bad.error
    assert program.gain == 2.0  # the refused group left nothing half-applied
    assert [v for _, v in transport.writes] == [1.0, 2.0, 6.0, 8.0, 0.0]


def test_histogram_percentiles():
    from rtctl.scan.stats import Histogram

    h = Histogram()
    for value in range(1, 1001):
        h.add(value * 1000)  # 1 .. 1000 µs
    assert h.percentile(50) == pytest.approx(500_050, abs=100)
    assert h.percentile(99) == pytest.approx(990_050, abs=100)
    h.add(2_000_000_000)  # a 2 s stall lands in the coarse bins
    assert h.maximum == 2_000_000_000 and h.count == 1001
    assert h.percentile(100) == pytest.approx(2_000_000_000, rel=1e-3)


def test_pooled_histograms_are_the_histogram_of_all_the_values():
    """--stats-json's latency_bins of several runs pool into one distribution, percentile for percentile."""
    import json
    import random

    from rtctl.scan.stats import Histogram

    draw = random.Random(23)
    runs = [[int(draw.lognormvariate(10, 1.5)) for _ in range(3000)] + [draw.randrange(10**7, 10**9)]
            for _ in range(4)]
    alone, together = [], Histogram()
    for values in runs:
        h = Histogram()
        for value in values:
            h.add(value)
            together.add(value)
        alone.append(json.loads(json.dumps((h.bins(), h.summary()))))   # as written and read back
    pooled = Histogram.pooled(alone)
    for p in (50.0, 99.0, 99.9, 100.0):
        assert pooled.percentile_bounds(p) == together.percentile_bounds(p)
    assert pooled.summary()["p99.9"] != max(s["p99.9"] for _, s in alone)    # not the worst run's figure
    assert (pooled.count, pooled.minimum, pooled.maximum) == (together.count, together.minimum, together.maximum)
    assert pooled.bins() == together.bins()
    assert pooled.summary()["mean"] == pytest.approx(together.summary()["mean"], rel=1e-12)


def test_histogram_counts_values_above_a_threshold():
    from rtctl.scan.stats import Histogram

    h = Histogram()
    for value_us in (1, 5, 50, 5_000, 80_000, 120_000):
        h.add(value_us * 1000)
    assert h.count_above(70_000_000) == 2
    assert h.count_above(1_000_000) == 3
    assert h.count_above(0) == 6


def test_an_exact_period_is_reported_exactly_not_as_a_bin_midpoint():
    from rtctl.scan.stats import ScanStats, format_summary

    stats = ScanStats(period_ns=10_000_000)
    for _ in range(100):
        stats.period.add(10_000_000)
    summary = stats.summary()["period"]
    assert summary["median"] == summary["p99"] == 10_000.0
    assert summary["resolution"] == {"median": 0.0, "p99": 0.0, "p99.9": 0.0}
    stats.cycles = 100
    table = format_summary(stats.summary(), 0.01)
    period_row = next(line for line in table.splitlines() if line.startswith("period "))
    assert period_row.split()[1:6] == ["10000.0"] * 5 and "~" not in table


def test_periods_near_the_nominal_are_binned_to_0_1_us():
    from rtctl.scan.stats import ScanStats

    stats = ScanStats(period_ns=10_000_000)
    for value in (9_990_000, 10_000_000, 10_000_000, 10_004_030, 10_010_000):
        stats.period.add(value)
    summary = stats.summary()["period"]
    assert summary["median"] == pytest.approx(10_000.0, abs=0.05) and summary["resolution"]["median"] == 0.05
    assert summary["max"] == 10_010.0 and summary["min"] == 9_990.0
    # a latency of 10.04 ms lies outside its 0-10 ms window: a 100 µs bin, narrowed by the exact max
    stats.latency.add(10_040_000)
    stats.latency.add(10_060_000)
    low, high = stats.latency.percentile_bounds(50)
    assert (low, high) == (10_040_000, 10_060_000)


def test_the_table_marks_figures_known_only_to_a_coarse_bin():
    from rtctl.scan.stats import ScanStats, format_summary

    stats = ScanStats(period_ns=1_000_000)
    for value in (12_000_000, 12_050_000, 30_000_000):
        stats.latency.add(value)
    stats.cycles = 3
    summary = stats.summary()
    assert summary["latency"]["resolution"]["median"] == pytest.approx(50.0)  # the 100 µs bin [12.0, 12.1) ms
    table = format_summary(summary, 0.001)
    row = next(line for line in table.splitlines() if line.startswith("wake-up"))
    assert row.split()[1] == "12000.0" and row.split()[2].startswith("~") and row.split()[5] == "30000.0"
    assert "known to a 100 µs histogram bin only" in table


def test_the_simulated_clock_keeps_only_the_program_time_and_reads_no_cpu_clock(monkeypatch):
    import rtctl.scan.executor as executor_module

    reads = []
    monkeypatch.setattr(executor_module, "_thread_ns", lambda: reads.append(1) or 0)
    clock = SimulatedClock()
    executor = make_executor(ScriptedProgram(), RecordingTransport(), clock, max_cycles=5)
    executor.transport.open()
    executor.run()
    stats = executor.stats
    assert stats.cycles == 5 and stats.program.count == 5 and reads == []
    # wake-up latency, cycle time, cycle CPU and period are the simulated clock's own values: not kept
    assert (stats.latency.count, stats.cycle.count, stats.cpu.count, stats.period.count) == (0, 0, 0, 0)


def test_histograms_a_run_leaves_empty_allocate_no_bins():
    import tracemalloc

    from rtctl.scan.stats import FINE_BINS, Histogram, ScanStats

    tracemalloc.start()
    try:
        stats = ScanStats(period_ns=1_000_000, simulated=True)
        empty = tracemalloc.get_traced_memory()[0]
        stats.program.add(1_500)
        one = tracemalloc.get_traced_memory()[0]
    finally:
        tracemalloc.stop()
    # six histograms of 200 000 bins would be ~9.6 MB; the one that counted a value holds its 1.6 MB
    assert empty < 100_000 and 8 * FINE_BINS <= one - empty
    assert stats.program.percentile(50) == 1_500.0 and stats.latency.summary() == {"count": 0}
    assert stats.cycle.count_above(0) == 0 and stats.cycle.percentile(99) != stats.cycle.percentile(99)  # NaN
    with pytest.raises(TypeError):  # not a count of ns: refused as before, the bins kept
        stats.program.add(1.5)
    assert stats.program.count == 1 and Histogram().fine is None


def test_program_times_counted_in_batches_equal_one_add_per_value():
    import random
    from array import array

    from rtctl.scan.stats import FINE_SPAN_NS, PROGRAM_BATCH, Histogram

    draw = random.Random(5)
    for origin in (0, 950_000_000):
        for batches in ([[1_500]], [[draw.randrange(FINE_SPAN_NS) for _ in range(300)] for _ in range(3)],
                        [[-7, 2_000, 30_000_000_000], [], [draw.randrange(FINE_SPAN_NS) for _ in range(50)]]):
            one_by_one, batched = Histogram(origin), Histogram(origin)
            for values in batches:
                for value in values:
                    one_by_one.add(origin + value)
                batched.add_all(array("q", [origin + value for value in values]))
            assert ((batched.fine, batched.coarse, batched.count, batched.total, batched.minimum, batched.maximum)
                    == (one_by_one.fine, one_by_one.coarse, one_by_one.count, one_by_one.total,
                        one_by_one.minimum, one_by_one.maximum))
    # the simulated clock's executor appends; whoever reads ``program`` sees every value so far
    executor = make_executor(ScriptedProgram(), RecordingTransport(), SimulatedClock(), max_cycles=PROGRAM_BATCH + 7)
    executor.transport.open()
    executor.run()
    stats = executor.stats
    assert len(stats.program_times) == 7 and stats.program.count == PROGRAM_BATCH + 7 and not stats.program_times
    executor.stats.program_times.extend((2_500, 2_600))   # appended after the last read: the summary counts them
    assert stats.summary()["program"]["count"] == PROGRAM_BATCH + 9 and stats.program.maximum >= 2_600
