"""Per-task scan statistics, kept without allocation in the loop.

Durations go into fixed histograms with exact count, sum, min and max, so
percentiles of a run of any length cost nothing per cycle: 100 ns bins over a
10 ms window (from 0 for latencies and cycle times; centred on the nominal
period for the period histogram, so a 10 ms period is measured to 0.1 µs, not
to a 100 µs bin), and 100 µs bins up to 10 s outside that window.

A percentile is known only to its bin.  :meth:`Histogram.percentile_bounds`
gives the interval it lies in (the bin, narrowed by the exact min and max);
the summary reports the interval's middle and its half-width
(``resolution``), and the table marks figures known only to a 100 µs bin.
The histograms are read from other threads for the live status; a reading may
be a cycle behind, never torn in a way that matters for display.
"""

from __future__ import annotations

import gc
import os
import time
from array import array
from collections import Counter
from itertools import compress, islice, repeat
from operator import floordiv, sub

FINE_NS = 100
FINE_BINS = 100_000          # 100 ns x 100_000 = a 10 ms window
FINE_SPAN_NS = FINE_NS * FINE_BINS
COARSE_NS = 100_000
COARSE_BINS = 100_000        # 100 µs x 100_000 = 10 s
PERCENTILES = (50.0, 99.0, 99.9)
RECENT = 1024                # ring of the latest wake-up latencies, for the live status
PROGRAM_BATCH = 4096         # program times the simulated clock's executor holds before it counts them


class Histogram:
    """Distribution of durations in ns.

    Parameters
    ----------
    origin_ns
        Start of the 100 ns window (rounded down to a 100 µs bin edge); values
        in ``[origin, origin + 10 ms)`` are binned to 100 ns, the rest to 100 µs.
    """

    __slots__ = ("fine", "coarse", "count", "total", "minimum", "maximum", "origin")

    def __init__(self, origin_ns: int = 0) -> None:
        self.origin = max(0, int(origin_ns) // COARSE_NS * COARSE_NS)
        # the bins (1.6 MB) are allocated by the first add: a run leaves some histograms empty (the simulated
        # clock fills only program and gc), and allocating and freeing them cost ~1 ms each per run.  Readers
        # of an empty histogram never touch them; add allocates them before it counts.  (Not __getattr__:
        # a class with one gets no specialised attribute access, which made every add ~20 % slower.)
        self.fine: list[int] | None = None
        self.coarse: list[int] | None = None
        self.count = 0
        self.total = 0
        self.minimum = 1 << 62
        self.maximum = 0

    def add(self, value_ns: int) -> None:
        if value_ns < 0:
            value_ns = 0
        offset = value_ns - self.origin
        try:
            if 0 <= offset < FINE_SPAN_NS:
                self.fine[offset // FINE_NS] += 1
            else:
                index = value_ns // COARSE_NS
                self.coarse[index if index < COARSE_BINS else COARSE_BINS - 1] += 1
        except TypeError:  # None is not subscriptable: the first value, allocate the bins (no cost until raised)
            if self.fine is not None:
                raise
            self.fine = [0] * FINE_BINS
            self.coarse = [0] * COARSE_BINS
            self.add(value_ns)
            return
        self.count += 1
        self.total += value_ns
        if value_ns < self.minimum:
            self.minimum = value_ns
        if value_ns > self.maximum:
            self.maximum = value_ns

    def add_all(self, values_ns) -> None:
        """:meth:`add` each of ``values_ns`` (ints, ns, e.g. an ``array('q')``), in C loops where it can.

        When every value lies in the 100 ns window (after the first value, which
        allocates the bins), one ``Counter`` pass over the bin indices, ``sum``,
        ``min`` and ``max`` do the work of a Python call per value; otherwise
        the values go one by one.  The result is the one :meth:`add` gives
        value by value.
        """
        if values_ns and self.fine is None:  # the first value allocates the bins
            self.add(values_ns[0])
            values_ns = values_ns[1:]
        if not values_ns:
            return
        low, high = min(values_ns), max(values_ns)
        origin, fine = self.origin, self.fine
        if low < origin or high - origin >= FINE_SPAN_NS:
            for value in values_ns:
                self.add(value)
            return
        for index, n in Counter(map(floordiv, map(sub, values_ns, repeat(origin)), repeat(FINE_NS))).items():
            fine[index] += n
        self.count += len(values_ns)
        self.total += sum(values_ns)
        if low < self.minimum:
            self.minimum = low
        if high > self.maximum:
            self.maximum = high

    def _bins(self):
        """(count, low edge ns, width ns) of every bin that holds a value, in value order (off the scan: a generator).

        Empty bins are skipped by ``itertools.compress``, at C speed: of the
        200 000 bins a run fills few, and walking all of them in Python cost
        ~3 ms per percentile (18 per run summary).  Nothing for an empty histogram.
        """
        if not self.count:
            return
        coarse, fine, origin = self.coarse, self.fine, self.origin
        below = origin // COARSE_NS
        for i in compress(range(below), coarse):
            yield coarse[i], i * COARSE_NS, COARSE_NS
        for i in compress(range(FINE_BINS), fine):
            yield fine[i], origin + i * FINE_NS, FINE_NS
        above = (origin + FINE_SPAN_NS) // COARSE_NS
        for i in compress(range(above, COARSE_BINS), islice(coarse, above, None)):
            yield coarse[i], i * COARSE_NS, COARSE_NS

    def bins(self) -> list[list[int]]:
        """``[low edge ns, width ns, count]`` of every bin that holds a value, in value order (``--stats-json``)."""
        return [[low, width, n] for n, low, width in self._bins()]

    @classmethod
    def pooled(cls, runs) -> "Histogram":
        """One histogram of the values of several runs, from each run's :meth:`bins` and summary.

        ``runs``: ``(bins, summary)`` per run, both of a histogram with this
        class's default origin (0: latencies and cycle times), ``summary`` as
        :meth:`summary` gives it (µs).  Percentiles of the result are those of
        all the runs' values together, to the same bins; min and max are exact,
        the mean to the summaries' float rounding.
        """
        pooled = cls()
        pooled.fine, pooled.coarse = [0] * FINE_BINS, [0] * COARSE_BINS
        for bins, summary in runs:
            for low, width, n in bins:
                if width == FINE_NS:
                    pooled.fine[(low - pooled.origin) // FINE_NS] += n
                else:
                    pooled.coarse[low // COARSE_NS] += n
            if summary.get("count"):
                pooled.count += summary["count"]
                pooled.total += round(summary["mean"] * 1e3 * summary["count"])
                pooled.minimum = min(pooled.minimum, round(summary["min"] * 1e3))
                pooled.maximum = max(pooled.maximum, round(summary["max"] * 1e3))
        return pooled

    def percentile_bounds(self, p: float) -> tuple[float, float]:
        """The interval (ns) the p-th percentile lies in: its bin, narrowed to the exact min and max."""
        if self.count == 0:
            return float("nan"), float("nan")
        rank = max(1, int(round(p / 100.0 * self.count + 0.4999)))
        seen = 0
        for n, low, width in self._bins():
            if n:
                seen += n
                if seen >= rank:
                    high = low + width if low + width < COARSE_NS * COARSE_BINS else self.maximum  # last bin: open
                    return float(max(low, self.minimum)), float(min(high, self.maximum))
        return float(self.maximum), float(self.maximum)

    def percentile(self, p: float) -> float:
        """The p-th percentile in ns: the middle of :meth:`percentile_bounds`."""
        low, high = self.percentile_bounds(p)
        return 0.5 * (low + high)

    def count_above(self, threshold_ns: int) -> int:
        """How many values exceeded ``threshold_ns`` (to the bin: 100 ns in the window, 100 µs outside)."""
        return sum(n for n, low, _ in self._bins() if low > threshold_ns)

    def summary(self) -> dict:
        """min / median / p99 / p99.9 / max / mean in µs, the count, and each percentile's half-width.

        ``resolution`` maps median, p99 and p99.9 to the half-width (µs) of the
        interval the figure is known to lie in; min, max and mean are exact.
        """
        if self.count == 0:
            return {"count": 0}
        figures = {}
        resolution = {}
        for name, p in zip(("median", "p99", "p99.9"), PERCENTILES):
            low, high = self.percentile_bounds(p)
            figures[name] = 0.5 * (low + high) / 1e3
            resolution[name] = 0.5 * (high - low) / 1e3
        return {"count": self.count, "min": self.minimum / 1e3, **figures, "max": self.maximum / 1e3,
                "mean": self.total / self.count / 1e3, "resolution": resolution}


def _counter(name: str) -> property:
    """A :class:`ScanStats` counter whose every store advances the stats' ``changes`` (see there)."""
    slot = "_" + name

    def get(stats) -> int:
        return getattr(stats, slot)

    def put(stats, value: int) -> None:
        setattr(stats, slot, value)
        stats.changes += 1

    return property(get, put)


class ScanStats:
    """Everything the executor counts about its cycles.

    ``latency``
        wake-up time minus the cycle's release time (deadline);
    ``cycle``
        wall time of the cycle's work, input read to end of housekeeping;
    ``cpu``
        CPU time of the scan thread in that work (tells preemption apart);
    ``program``
        wall time of the program step alone;
    ``period``
        time from one wake-up to the next;
    ``gc``
        duration of each garbage-collector pass during the run.

    On the simulated clock (``simulated``) only ``program`` (real compute
    time) and ``gc`` are filled, one value per cycle at most: latency, cycle,
    period and the clock's own overruns would be the simulated clock's values,
    and reading the thread's CPU clock every cycle would cost more than the
    scan it measures; an overrun there (a simulated link's delay) is the
    runtime's own when the program step alone took longer than the period.
    There the executor appends each cycle's program time to ``program_times``
    (a C call, not :meth:`Histogram.add`'s Python one) and :meth:`count_program_times`
    moves them into ``program`` (:meth:`Histogram.add_all`) every
    :data:`PROGRAM_BATCH` cycles and whenever ``program`` is read, so no
    reader sees it behind.  On that clock the statistics are read in the scan's
    thread or while it waits (:mod:`rtctl.testing`), never beside a running scan.

    Overruns: a cycle that ends after the next release time.  It is the
    runtime's own (``overruns_runtime``) when the cycle's CPU time alone exceeds
    the period and the hypervisor did not steal that time (see
    :class:`StealMeter`), otherwise a host stall (``overruns_host``): the time
    went to a late wake-up or to the host taking the CPU away.

    ``changes`` advances at every store of a counter (``overruns_runtime``,
    ``overruns_host``, ``missed_slots``, ``io_bad_cycles``, ``safe_cycles``)
    and after every garbage-collector pass: the hand-off
    (:mod:`rtctl.scan.handoff`) compares it, one integer a cycle, and sends the
    counters and GC figures only when it moved.  The counters are stored
    rarely (an overrun, a bad or safe cycle), so the store's extra ~0.2 µs
    costs nothing in a normal cycle.

    Parameters
    ----------
    period_ns
        Nominal scan period, ns: the ``period`` histogram's 100 ns window is centred on it.
    simulated
        The run is on the simulated clock (see above).
    """

    HISTOGRAMS = ("latency", "cycle", "cpu", "program", "period", "gc")
    overruns_runtime = _counter("overruns_runtime")
    overruns_host = _counter("overruns_host")
    missed_slots = _counter("missed_slots")
    io_bad_cycles = _counter("io_bad_cycles")
    safe_cycles = _counter("safe_cycles")

    def __init__(self, period_ns: int = 0, simulated: bool = False) -> None:
        self.simulated = simulated
        self.latency = Histogram()
        self.cycle = Histogram()
        self.cpu = Histogram()
        self._program = Histogram()
        #: program times (ns) not yet counted in ``program`` (see above)
        self.program_times = array("q")
        #: the 100 ns window centred on the nominal period
        self.period = Histogram(origin_ns=period_ns - FINE_SPAN_NS // 2)
        self.gc = Histogram()
        self.cycles = 0
        #: stores of a counter and GC passes so far (see above)
        self.changes = 0
        self.overruns_runtime = 0
        self.overruns_host = 0
        self.missed_slots = 0
        self.io_bad_cycles = 0
        self.safe_cycles = 0
        #: the last RECENT wake-up latencies (ns), written by the scan, read by the live status
        self.recent_latency = array("q", bytes(8 * RECENT))
        #: CPU time the hypervisor took from this VM during the run, ms, all CPUs (None: not known)
        self.host_steal_ms: float | None = None
        self._gc_start = 0

    @property
    def program(self) -> Histogram:
        """The program step's wall times, ``program_times`` counted in first."""
        if self.program_times:
            self.count_program_times()
        return self._program

    def count_program_times(self) -> None:
        """Move the values of ``program_times`` into the ``program`` histogram."""
        self._program.add_all(self.program_times)
        del self.program_times[:]

    def add_latency(self, value_ns: int) -> None:
        self.latency.add(value_ns)
        self.recent_latency[self.cycles % RECENT] = value_ns

    def recent_latency_percentile(self, p: float) -> float:
        """p-th percentile (ns) of the latest wake-up latencies: cheap enough for another thread."""
        n = min(self.cycles, RECENT)
        if n == 0:
            return float("nan")
        ordered = sorted(self.recent_latency[:n])
        return float(ordered[min(n - 1, int(p / 100.0 * n))])

    @property
    def overruns(self) -> int:
        return self.overruns_runtime + self.overruns_host

    def counters(self) -> tuple[int, ...]:
        """The counters and GC figures the hand-off sends when ``changes`` moved, in
        :data:`rtctl.scan.handoff.CHANGES`' order (read from their slots, not through the properties: one call)."""
        g = self.gc
        return (self._overruns_runtime, self._overruns_host, self._missed_slots, self._safe_cycles,
                self._io_bad_cycles, g.count, g.total, g.minimum, g.maximum)

    def gc_callback(self, phase: str, info: dict) -> None:
        if phase == "start":
            self._gc_start = time.perf_counter_ns()
        elif self._gc_start:
            self.gc.add(time.perf_counter_ns() - self._gc_start)
            self._gc_start = 0
            self.changes += 1

    def watch_gc(self) -> None:
        if self.gc_callback not in gc.callbacks:
            gc.callbacks.append(self.gc_callback)

    def unwatch_gc(self) -> None:
        if self.gc_callback in gc.callbacks:
            gc.callbacks.remove(self.gc_callback)

    def summary(self) -> dict:
        return {
            "cycles": self.cycles,
            "overruns": self.overruns,
            "overruns_runtime": self.overruns_runtime,
            "overruns_host": self.overruns_host,
            "missed_slots": self.missed_slots,
            "io_bad_cycles": self.io_bad_cycles,
            "safe_cycles": self.safe_cycles,
            "host_steal_ms": self.host_steal_ms,
            "simulated": self.simulated,
            **{name: getattr(self, name).summary() for name in self.HISTOGRAMS},
        }


#: the table's columns, and the half-width (µs) up to which a figure is printed to 0.1 µs
FIGURES = ("min", "median", "p99", "p99.9", "max")
FINE_HALF_US = 0.05 + 1e-9
SIMULATED_NOTE = ("simulated clock: only the program's compute time is measured (wake-up, cycle, cycle cpu "
                  "and period would be the simulated clock's own)")
COARSE_NOTE = "~ : known to a 100 µs histogram bin only (± up to {:.0f} µs); other figures to 0.1 µs, min and max exact"


def format_figure(summary: dict, key: str) -> str:
    """One figure of a histogram summary (µs) to its resolution: ``10000.0``, or ``~10050`` for a 100 µs bin."""
    if summary.get("resolution", {}).get(key, 0.0) > FINE_HALF_US:
        return f"~{summary[key]:.0f}"
    return f"{summary[key]:.1f}"


def format_summary(summary: dict, period_s: float) -> str:
    """The end-of-run statistics table, in µs.

    Figures known to 0.1 µs or better are printed with one decimal; a
    percentile known only to a 100 µs bin is printed as a whole number marked
    ``~`` (the middle of what the bin and the exact min/max allow), and a note
    under the table says so.  min and max are exact.
    """
    lines = [f"{'µs':<10}{'min':>10}{'median':>10}{'p99':>10}{'p99.9':>10}{'max':>10}{'count':>10}"]
    labels = {"latency": "wake-up", "cycle": "cycle", "cpu": "cycle cpu", "program": "program",
              "period": "period", "gc": "gc pause"}
    coarse = 0.0
    for name, label in labels.items():
        s = summary[name]
        if s.get("count"):
            lines.append(f"{label:<10}" + "".join(f"{format_figure(s, key):>10}" for key in FIGURES)
                         + f"{s['count']:>10d}")
            coarse = max(coarse, *s.get("resolution", {0: 0.0}).values())
        else:
            lines.append(f"{label:<10}{'-':>10}{'-':>10}{'-':>10}{'-':>10}{'-':>10}{0:>10d}")
    if coarse > FINE_HALF_US:
        lines.append(COARSE_NOTE.format(coarse))
    if summary.get("simulated"):
        lines.append(SIMULATED_NOTE)
    lines.append(f"cycles {summary['cycles']}  period {period_s * 1e3:g} ms  overruns {summary['overruns']} "
                 f"(runtime {summary['overruns_runtime']}, host stalls {summary['overruns_host']})  "
                 f"missed slots {summary['missed_slots']}  bad I/O cycles {summary['io_bad_cycles']}")
    if summary.get("host_steal_ms") is not None:
        lines.append(f"host steal time during the run: {summary['host_steal_ms']:.0f} ms over all CPUs "
                     "(time the hypervisor ran something else; on a guest without steal-time accounting it "
                     "can show as scan CPU time)")
    return "\n".join(lines)


class StealMeter:
    """This VM's steal time, cheaply: /proc/stat's first line, re-read at most every ``refresh_ns``.

    A guest kernel without steal-time accounting books the time the hypervisor
    ran something else to whatever thread was running, so a host stall can look
    like a cycle that used more CPU than its period.  When a cycle's CPU time
    exceeds the period, the executor asks how much was stolen since the last
    reading (at most ``refresh_ns`` ago, 10 ms tick resolution) and counts the
    overrun as a host stall when the host took at least half of the excess.
    """

    def __init__(self, refresh_ns: int = 10_000_000) -> None:
        self.refresh_ns = refresh_ns
        try:
            self._fd: int | None = os.open("/proc/stat", os.O_RDONLY)
        except OSError:
            self._fd = None
        self._ns_per_tick = 1e9 / os.sysconf("SC_CLK_TCK")
        self.at = 0
        self.value = self.read_ns()
        #: the reading when the meter was made: the baseline of :meth:`total_since_start_ms`
        self.started = self.value

    @property
    def available(self) -> bool:
        return self._fd is not None and self.value is not None

    def read_ns(self) -> float | None:
        """Steal time of all CPUs so far, ns (None where there is none)."""
        if self._fd is None:
            return None
        try:
            return int(os.pread(self._fd, 128, 0).split()[8]) * self._ns_per_tick
        except (OSError, IndexError, ValueError):
            return None

    def refresh(self, now_ns: int) -> None:
        if now_ns - self.at >= self.refresh_ns:
            self.at = now_ns
            self.value = self.read_ns()

    def stolen_ns(self) -> float:
        """Steal (ns, all CPUs) since the last refresh; resets the reading."""
        now = self.read_ns()
        stolen = 0.0 if now is None or self.value is None else now - self.value
        self.value = now
        return stolen

    def total_since_start_ms(self) -> float | None:
        """Steal (ms, all CPUs) since the meter was made."""
        now = self.read_ns()
        return None if now is None or self.started is None else (now - self.started) / 1e6

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None
