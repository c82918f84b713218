"""A mirror of the executor in the housekeeping process, fed from the scan's rows.

The housekeepers (:class:`~rtctl.log.recorder.Recorder`,
:class:`~rtctl.log.status.LiveStatus`, :class:`~rtctl.hmi.server.HmiServer`,
:class:`~rtctl.web.dashboard.WebDashboard`) read an executor: :class:`Mirror`
has the same attributes (cycle, t, state, fault and stop reasons, ``stats``,
``applied``, the last latency and program time, cycle and I/O status, skipped
slots, ``mailbox``, ``request_stop``, ``period_s``), and its ``program`` the
same reading methods (``trace``, ``trace_names``, ``parameters()``,
``status()``, ``retained_state()``).  For each row taken from the
:class:`~rtctl.scan.rings.SharedRing` the mirror fills its image, program
and ``applied`` lists, feeds its own :class:`~rtctl.scan.stats.ScanStats`
(latency, program, cycle, CPU and period histograms), applies the change
records of the changes ring up to the row's cycle (counters, GC figures,
parameters' values: the scan writes one only in a cycle they changed in) and
calls every housekeeper's ``on_cycle``.  ``mailbox.post`` writes the group
to the :class:`~rtctl.scan.control_block.ControlBlock` and returns a
:class:`~rtctl.scan.lifecycle.ParameterChange` whose ``done`` is set when the
scan's verdict arrives.
"""

from __future__ import annotations

import json
import struct
import threading
from collections import deque

from rtctl.image import ProcessImage
from rtctl.scan.clock import MonotonicClock, SimulatedClock
from rtctl.scan.control_block import ControlBlock
from rtctl.scan.handoff import CHANGES, TAIL, change_format, row_format
from rtctl.scan.lifecycle import CycleStatus, Mailbox, ParameterChange, State
from rtctl.scan.rings import FINAL_STATE, FINISHED, HEARTBEAT, READ, SharedRing
from rtctl.scan.stats import ScanStats

#: the end of a run whose scan process was killed (SIGKILL, a crash): the log's end marker says it
KILLED = "runtime process ended without a stop (killed)"
_OK = int(CycleStatus.OK)


class MirrorProgram:
    """What the housekeepers read of the program: trace, parameters, retained states, status()."""

    def __init__(self, setup: dict, control: ControlBlock) -> None:
        self.kind = setup["kind"]
        self.summary = setup["summary"]
        self.trace_names = tuple(setup["trace"])
        self.trace = [0.0] * len(self.trace_names)
        self.trace_units = setup["trace_units"]
        self.names = tuple(setup["parameters"])
        self.values = [float(v) for v in setup["parameters"].values()]
        self.state_names = tuple(setup["states"])
        self.states = [float(v) for v in setup["states"].values()]
        self._control = control
        self._status = json.loads(setup["status"])

    def parameters(self) -> dict[str, float]:
        return dict(zip(self.names, self.values))

    def retained_state(self) -> dict[str, float]:
        return dict(zip(self.state_names, self.states))

    def status(self) -> dict:
        """The program's status() as the scan last published it (at most once a second)."""
        text = self._control.status()
        if text:
            self._status = json.loads(text)
        return dict(self._status)


class MirrorMailbox(Mailbox):
    """The executor's mailbox as the housekeepers use it: ``post`` goes to the scan, one group at a time."""

    def __init__(self, control: ControlBlock, names: tuple[str, ...], max_steps: dict) -> None:
        super().__init__(max_steps)
        self._control = control
        self._index = {name: i for i, name in enumerate(names)}
        self._lock = threading.Lock()
        self._waiting: deque = deque()
        self._sent: ParameterChange | None = None
        self._outstanding = False

    def post(self, changes: tuple[tuple[str, float], ...]) -> ParameterChange:
        request = ParameterChange(tuple(changes))
        unknown = [name for name, _ in request.changes if name not in self._index]
        if unknown:     # the scan's Mailbox would say the same
            request.error = f"no online parameter {unknown[0]!r}"
            self.refused += 1
            request.done.set()
            return request
        with self._lock:
            self._waiting.append(request)
        return request

    def stop(self, reason: str) -> None:
        """Ask the scan to stop (after the groups posted before)."""
        with self._lock:
            self._waiting.append(reason)

    def pump(self, taken_cycle: int, program: MirrorProgram) -> None:
        """Complete the request the scan answered (once the row after it is taken), send the next one."""
        control = self._control
        if self._outstanding:
            if not control.free():
                return
            row, cycle, refused, notes, applied, states = control.verdict()
            if taken_cycle < row:
                return
            request, self._sent, self._outstanding = self._sent, None, False
            self.applied = applied
            if request is not None:
                request.cycle, request.error, request.ramping[:] = cycle, refused, notes
                self.refused += refused is not None
                program.states[:] = states
                request.done.set()
        with self._lock:
            if not self._waiting:
                return
            item = self._waiting.popleft()
        self._outstanding = True
        if isinstance(item, str):
            control.post_stop(item)
        else:
            self._sent = item
            control.post_change([(self._index[name], float(value)) for name, value in item.changes])

    def abandon(self, reason: str) -> None:
        """The scan is gone: refuse what waits (the bridges answer their clients)."""
        with self._lock:
            waiting = [*([self._sent] if self._sent is not None else []), *self._waiting]
            self._waiting.clear()
            self._sent = None
        for request in waiting:
            if isinstance(request, ParameterChange):
                request.error = reason
                request.done.set()


class Mirror:
    """The executor as the housekeepers see it, in the housekeeping process (see the module docstring)."""

    realtime = None

    def __init__(self, setup: dict) -> None:
        fd, width, capacity = setup["ring"]
        self.ring = SharedRing(fd, width, capacity)
        self.changes = SharedRing(*setup["changes"])
        control_fd, states = setup["control"]
        self.control = ControlBlock(control_fd, states)
        self.period_s = setup["period"]
        self.period_ns = int(round(self.period_s * 1e9))
        self.clock = SimulatedClock() if setup["simulated"] else MonotonicClock()
        self.image = ProcessImage(setup["inputs"], setup["outputs"])
        self.program = MirrorProgram(setup, self.control)
        self.mailbox = MirrorMailbox(self.control, self.program.names, setup["max_steps"])
        self.stats = ScanStats(self.period_ns)
        self.applied = [0.0] * len(self.image.outputs)
        self.state = State.ACTIVE
        self.fault_reason: str | None = None
        self.stop_reason: str | None = None
        self.cycle = 0
        self.t = 0.0
        self.last_latency_ns = self.last_program_ns = 0
        self.cycle_status = self.cycle_io = self.overrun_slots = 0
        self.housekeepers: tuple = ()
        self.finished = False
        n_in, n_out, n_trace = len(self.image.inputs), len(self.image.outputs), len(self.program.trace)
        self._unpack = struct.Struct(row_format(n_in, n_out, n_trace)).iter_unpack
        self._unpack_changes = struct.Struct(change_format(len(self.program.names))).iter_unpack
        self._cuts = (2, 2 + n_in, 2 + n_in + n_out, 2 + n_in + n_out + n_trace, 2 + n_in + 2 * n_out + n_trace)
        #: change records taken, not yet applied (their cycle's row is not yet taken), oldest first
        self._pending: deque = deque()
        self._previous: tuple | None = None
        self._lost_seen = 0

    def request_stop(self, reason: str = "stop requested") -> None:
        """Ask the scan to stop at its next cycle boundary (any thread)."""
        self.mailbox.stop(reason)

    def beat(self) -> None:
        """Advance the heartbeat the scan watches."""
        self.ring.header[HEARTBEAT] += 1

    def pump(self) -> int:
        """Take the new rows, run the housekeepers on each, pass requests and verdicts; returns the rows taken."""
        payload, rows = self.ring.take()
        finished = self.ring.header[FINISHED]   # after the take: set before the last row is counted
        changes, _ = self.changes.take()        # after the rows: a taken row's records were written before it
        self._pending.extend(self._unpack_changes(changes))
        end = self.ring.header[READ]
        first = end - rows
        if self.ring.lost != self._lost_seen:
            for keeper in self.housekeepers:      # rows the recorder never saw are dropped rows of the log
                if hasattr(keeper, "dropped"):
                    keeper.dropped += self.ring.lost - self._lost_seen
            self._lost_seen = self.ring.lost
        for k, row in enumerate(self._unpack(payload)):
            if finished and first + k == finished - 1:
                self._load(row)
                self._final()
                break
            self._load(row)
            n, t = self.cycle, self.t
            for keeper in self.housekeepers:
                keeper.on_cycle(n, t, self.image, self.program)
            self.cycle = n + 1
        else:
            if finished and end >= finished and not self.finished:
                self._final()
        self.mailbox.pump(self.cycle - 1, self.program)
        return rows

    def _load(self, row: tuple) -> None:
        a, b, c, d, e = self._cuts
        self.cycle, self.t = row[0], row[1]
        pending = self._pending
        while pending and pending[0][0] <= self.cycle:
            self._apply(pending.popleft())
        self.image.inputs[:] = row[a:b]
        self.image.outputs[:] = row[b:c]
        self.program.trace[:] = row[c:d]
        self.applied[:] = row[d:e]
        tail = dict(zip(TAIL, row[e:]))
        self.cycle_status, self.cycle_io = tail["cycle_status"], tail["cycle_io"]
        self.overrun_slots = tail["overrun_slots"]
        self.last_latency_ns, self.last_program_ns = tail["last_latency_ns"], tail["last_program_ns"]
        self._feed_stats(tail)

    def _apply(self, record: tuple) -> None:
        """A change record: the counters, GC figures and parameters' values from its cycle on."""
        s = self.stats
        figures = dict(zip(CHANGES, record[1:]))
        for name in ("overruns_runtime", "overruns_host", "missed_slots", "safe_cycles", "io_bad_cycles"):
            setattr(s, name, figures[name])
        g = s.gc
        g.count, g.total, g.minimum, g.maximum = (figures["gc_count"], figures["gc_total_ns"], figures["gc_min_ns"],
                                                  figures["gc_max_ns"])
        self.program.values[:] = record[1 + len(CHANGES):]

    def _feed_stats(self, tail: dict) -> None:
        s = self.stats
        previous, self._previous = self._previous, (self.cycle, self.t, tail)
        s.cycles = self.cycle
        if self.cycle_status <= CycleStatus.SAFE:
            s.add_latency(self.last_latency_ns)
            if self.cycle_status == _OK:
                s.program.add(self.last_program_ns)
        if previous is not None and previous[0] == self.cycle - 1:
            s.cycle.add(tail["cycle_total_ns"] - previous[2]["cycle_total_ns"])
            s.cpu.add(tail["cpu_total_ns"] - previous[2]["cpu_total_ns"])
            if self.cycle_status <= CycleStatus.SAFE:
                s.period.add(int((self.t - previous[1]) * 1e9 + 0.5))

    def _final(self) -> None:
        """The final row is loaded: the run's end state and reason (the housekeepers' stop records the row)."""
        self.state = list(State)[self.ring.header[FINAL_STATE]]
        reason = self.control.final_reason() or None
        if self.state is State.FAULT:
            self.fault_reason = reason
        else:
            self.stop_reason = reason
        self.stats.cycles = self.cycle
        self.finished = True
        self.mailbox.abandon(f"runtime is {self.state.value}; nothing changed")

    def runtime_gone(self) -> None:
        """The scan process ended without a stop: take what it wrote, and record how it ended."""
        while self.pump():
            pass
        self.state = State.LOST
        self.stop_reason = KILLED
        self.finished = True
        self.mailbox.abandon(f"runtime is {self.state.value}; nothing changed")

    def close(self) -> None:
        self.ring.close()
        self.changes.close()
        self.control.close()
