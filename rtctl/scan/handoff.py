"""The scan's side of the housekeeping process: one row per cycle into shared memory, requests back.

The logger, the status line, the HMI bridge and the web bridge run in one
housekeeping process (:mod:`rtctl.housekeeping`), so that no thread of theirs
shares the scan's interpreter lock; the scan process runs one Python thread.
:class:`Handoff` is the executor housekeeper that feeds it:

* ``start`` makes the rows' and the changes' :class:`~rtctl.scan.rings.SharedRing`
  and the :class:`~rtctl.scan.control_block.ControlBlock`, starts
  ``python -m rtctl.housekeeping.process`` (their descriptors inherited), sends
  it what it needs to build the housekeepers (the profile, the run's options,
  the column and parameter names) and waits for its "ready";
* ``on_cycle`` (the scan thread) writes the cycle's row -- cycle, t, inputs,
  outputs, trace, the values written, and :data:`TAIL`: cycle status, I/O
  status, skipped slots, wake-up latency, program time, the cumulative cycle
  and CPU time -- with one ``struct.pack_into`` (:func:`row_format`) and
  advances the ring's counter.  What changes rarely -- the counters, the GC
  figures (:data:`CHANGES`) and the online parameters' values -- goes into
  the changes ring, one record tagged with the cycle, only in a cycle where
  the stats' ``changes`` moved or the parameters may have (a request waits, a
  ramp moves): the mirror applies each record from its cycle's row on (a
  cycle that writes one -- a bad or safe cycle, an overrun, a GC pass, a
  ramp's step -- costs ~1.4 µs more, thread CPU time).  It
  compares the request counter with the last one taken (a parameter group is
  decoded and posted into the executor's own Mailbox, its verdict written back
  one cycle later); and every ~100 ms of scan time looks at the housekeeping
  side's heartbeat.  ``start`` compiles it for the run's columns
  (:data:`WRITER`);
* ``stop`` (after the executor wrote the safe outputs) writes the final row and
  the final state and reason, sets "finished", and waits for the figures the
  run prints (log rows, HMI and web totals, retain writes).

Housekeeping lost: no heartbeat for :data:`LOST_AFTER_S` while the process has
exited, or for :data:`HUNG_AFTER_S` whatever it does.  The profile's
``scan.housekeeping_lost`` says what follows: ``safe-stop`` (default) stops the
run with the safe outputs and the reason ``housekeeping lost: ...``;
``continue`` keeps controlling to the run's end.  Either way :attr:`lost`
holds the reason and ``rtctl run`` ends with a warning and its own exit code.
"""

from __future__ import annotations

import json
import math
import struct
import time

from rtctl.scan.child_process import STARTUP_TIMEOUT, ChildProcess
from rtctl.scan.control_block import POSTED, STOP, ControlBlock
from rtctl.scan.lifecycle import State
from rtctl.scan.rings import FINAL_STATE, FINISHED, HEADER_BYTES, HEARTBEAT, READ, WRITTEN, SharedRing

_perf_ns = time.perf_counter_ns
#: the row's columns after the image, trace and written values (the executor's attribute or stats figure)
TAIL = ("cycle_status", "cycle_io", "overrun_slots", "last_latency_ns", "last_program_ns", "cycle_total_ns",
        "cpu_total_ns")
#: a change record's columns after its cycle, before the parameters' values (stats counters, GC figures)
CHANGES = ("overruns_runtime", "overruns_host", "missed_slots", "safe_cycles", "io_bad_cycles",
           "gc_count", "gc_total_ns", "gc_min_ns", "gc_max_ns")
#: the scan thread's ``on_cycle``, compiled by ``start`` with ``{columns}`` the run's ``inputs[0], ...,
#: outputs[0], ..., trace[0], ..., applied[0], ...`` (the executor's and program's lists, filled in place
#: every cycle): cycle ``n``'s row in one ``pack_into`` of positional arguments (~0.15 µs less than
#: ``*``-unpacking the lists: no argument tuple is built), its count advanced; a change record when the stats'
#: ``changes`` moved or the parameters may have changed; requests; every ~100 ms the heartbeat.  Its names are
#: bound once in its own namespace (~0.2 µs less than a method's attribute loads).
WRITER = """\
def on_cycle(n, t, image, program):
    w = header[WRITTEN]
    if lossless and w - header[READ] >= mask and handoff.lost is None:
        handoff._wait_for_room(w)
    if handoff._request is not None or handoff._ramping or mailbox.ramps or stats.changes != handoff._changes_seen:
        handoff._record(n, program)
    pack(buffer, HEADER_BYTES + (w & mask) * row_bytes, n, t, {columns}executor.cycle_status, executor.cycle_io,
         executor.overrun_slots, executor.last_latency_ns, executor.last_program_ns, cycle_time.total, cpu_time.total)
    header[WRITTEN] = w + 1
    if handoff._request is not None or words[POSTED] != handoff._taken:
        handoff._requests(n, program)
    if n >= handoff._next_check:
        handoff._check(n, program)
"""
#: heartbeat checks, s of scan time apart; published status() texts, s apart
CHECK_EVERY_S = 0.1
STATUS_EVERY_S = 1.0
#: no heartbeat this long (wall time, s) and the process has exited: lost; this long whatever it does: lost
LOST_AFTER_S = 1.0
HUNG_AFTER_S = 10.0
#: the ring's length, s of rows at the period (at least 1024 rows)
RING_SECONDS = 2.0
#: longest wait for the housekeeping side's figures after "finished", s (beyond the dashboard's linger)
FINISH_WAIT_S = 30.0


def row_width(image, program) -> int:
    """Columns of a row: cycle, t, inputs, outputs, trace, written values, :data:`TAIL`."""
    return 2 + len(image.inputs) + 2 * len(image.outputs) + len(program.trace) + len(TAIL)


def row_format(inputs: int, outputs: int, trace: int) -> str:
    """The row's ``struct`` format: the cycle and :data:`TAIL` as int64 (packing an int as a double costs
    ~2x a double), t, the image, trace and written values as float64; 8 bytes a column, native order and
    size (both sides run on one machine; ~10 % cheaper to pack than ``=``, and 8-byte columns need no
    padding)."""
    return f"@qd{inputs + 2 * outputs + trace}d{len(TAIL)}q"


def change_format(parameters: int) -> str:
    """A change record's ``struct`` format: its cycle and :data:`CHANGES` as int64, the parameters as float64."""
    return f"@q{len(CHANGES)}q{parameters}d"


class Handoff:
    """The housekeeping process of a run, as an executor housekeeper (see the module docstring).

    Parameters
    ----------
    profile
        The loaded profile (sent to the housekeeping process).
    options
        The run's options the housekeepers use (``log``, ``controller``,
        ``hmi``, ``status``, ``retain``), a dict of plain values.
    policy
        ``"safe-stop"`` or ``"continue"`` (the profile's ``scan.housekeeping_lost``).

    Its ``on_cycle`` is made by :meth:`start` for the run (:data:`WRITER`).
    """

    def __init__(self, profile, options: dict, policy: str = "safe-stop") -> None:
        self.profile = profile
        self.options = dict(options)
        self.policy = policy
        #: why the housekeeping process was lost (None: it was not)
        self.lost: str | None = None
        #: what the housekeeping side reported at the end: {"log": ..., "hmi": ..., "web": ..., "retain": ...}
        self.reported: dict = {}
        self.ring: SharedRing | None = None
        #: the counters', GC figures' and parameters' records, one per cycle they changed in
        self.changes: SharedRing | None = None
        self.control: ControlBlock | None = None
        # it starts the HMI and web endpoints (each up to STARTUP_TIMEOUT) before it answers
        self._child = ChildProcess("rtctl.housekeeping.process", "housekeeping process",
                                   startup_timeout=3 * STARTUP_TIMEOUT)
        self._executor = None
        self._request = None

    @property
    def pid(self) -> int | None:
        """The housekeeping process's id while it runs."""
        return self._child.process.pid if self._child.process is not None else None

    # -- start-up ------------------------------------------------------------------------------
    def start(self, executor) -> None:
        """Make the shared memory, start the housekeeping process, wait until it is attached."""
        self._executor = executor
        program, image = executor.program, executor.image
        self._names = tuple(program.parameters())
        self._params = [float(v) for v in program.parameters().values()]
        self._state_names = tuple(program.retained_state())
        width = row_width(image, program)
        capacity = 1 << max(10, math.ceil(RING_SECONDS / executor.period_s - 1).bit_length())
        self.ring = SharedRing.create(width, capacity)
        # as long as the rows' ring (one record a row at most): it loses a record only with its row (drop-oldest),
        # and the simulated clock's wait for room in the rows' ring keeps it lossless too
        self.changes = SharedRing.create(1 + len(CHANGES) + len(self._names), capacity, "rtctl-changes")
        self.control = ControlBlock.create(len(self._state_names))
        self._pack_change = struct.Struct(change_format(len(self._names))).pack_into
        self._stats, self._mailbox = executor.stats, executor.mailbox
        self._changes_seen = -1     # the first cycle writes a record
        self._recorded: tuple = ()
        self.on_cycle = self._writer(executor)
        self._check_every = max(1, round(CHECK_EVERY_S / executor.period_s))
        self._status_every = max(1, round(STATUS_EVERY_S / CHECK_EVERY_S))
        self._checks = 0
        self._next_check = 0
        self._beat = -1
        self._beat_at = _perf_ns()
        self._taken = 0
        self._ramping = False
        self._publish_status = self.options.get("status") and not self.profile.status
        try:
            self._child.start(self._setup(executor, width, capacity), "housekeeping process",
                              pass_fds=(self.ring.fd, self.changes.fd, self.control.fd))
        except BaseException:
            self._close()
            raise

    def _setup(self, executor, width: int, capacity: int) -> dict:
        program, image = executor.program, executor.image
        return {"profile": self.profile, "options": self.options, "ring": (self.ring.fd, width, capacity),
                "changes": (self.changes.fd, self.changes.width, capacity),
                "control": (self.control.fd, len(self._state_names)), "period": executor.period_s,
                "simulated": executor.clock.simulated, "inputs": list(image.input_names),
                "outputs": list(image.output_names), "trace": list(program.trace_names),
                "trace_units": dict(getattr(program, "trace_units", {}) or {}), "kind": program.kind,
                "summary": program.summary, "parameters": dict(zip(self._names, self._params)),
                "states": {name: float(value) for name, value in program.retained_state().items()},
                "status": self._status_text(program), "max_steps": executor.mailbox.max_steps}

    # -- the scan thread -----------------------------------------------------------------------
    def _writer(self, executor):
        """The executor's ``on_cycle(n, t, image, program)`` for this run (:data:`WRITER`, compiled once)."""
        image, program, ring = executor.image, executor.program, self.ring
        columns = "".join(f"{name}[{k}], " for name, values in (("inputs", image.inputs), ("outputs", image.outputs),
                                                              ("trace", program.trace), ("applied", executor.applied))
                          for k in range(len(values)))
        names = {"handoff": self, "executor": executor, "header": ring.header, "buffer": ring.buffer,
                 "mask": ring.mask, "row_bytes": 8 * ring.width, "stats": executor.stats,
                 "mailbox": executor.mailbox, "words": self.control.words, "cycle_time": executor.stats.cycle,
                 "cpu_time": executor.stats.cpu, "lossless": executor.clock.simulated, "inputs": image.inputs,
                 "outputs": image.outputs, "trace": program.trace, "applied": executor.applied,
                 "pack": struct.Struct(row_format(len(image.inputs), len(image.outputs), len(program.trace))).pack_into,
                 "WRITTEN": WRITTEN, "READ": READ, "POSTED": POSTED, "HEADER_BYTES": HEADER_BYTES}
        exec(compile(WRITER.format(columns=columns), "<rtctl.scan.handoff.WRITER>", "exec"), names)
        return names["on_cycle"]

    def _record(self, n: int, program) -> None:
        """The counters, GC figures and parameters from cycle ``n`` on into the changes ring, if they changed."""
        if self._request is not None or self._ramping or self._mailbox.ramps:
            self._refresh_parameters(program)
        stats = self._stats
        # before the figures are read: a change while they are read is recorded again the next cycle
        self._changes_seen = stats.changes
        figures = (*stats.counters(), *self._params)
        if figures == self._recorded:
            return
        self._recorded = figures
        ring = self.changes
        w = ring.header[WRITTEN]
        self._pack_change(ring.buffer, HEADER_BYTES + (w & ring.mask) * 8 * ring.width, n, *figures)
        ring.header[WRITTEN] = w + 1

    def _refresh_parameters(self, program) -> None:
        """The parameters' present values for the change record (after a mailbox drain, and while a ramp moves)."""
        values = program.parameters()
        self._params[:] = [float(values[name]) for name in self._names]
        self._ramping = bool(self._mailbox.ramps)

    def _requests(self, n: int, program) -> None:
        """Answer the group the mailbox has decided; take a newly posted request."""
        control, mailbox = self.control, self._executor.mailbox
        request = self._request
        if request is not None:
            if not request.done.is_set():
                return
            states = program.retained_state() if self._state_names else {}
            control.answer(self._taken, n, request.cycle, request.error, request.ramping, mailbox.applied,
                           [float(states[name]) for name in self._state_names])
            self._request = None
        number = control.words[POSTED]
        if number == self._taken:
            return
        kind, body = control.request()
        self._taken = number
        if kind == STOP:
            self._executor.request_stop(body)
            control.answer(number, n, n, None, [], mailbox.applied, [])
            return
        names = self._names
        self._request = mailbox.post(tuple((names[i] if 0 <= i < len(names) else f"#{i}", value)
                                           for i, value in body))

    def _check(self, n: int, program) -> None:
        """The heartbeat (every ~100 ms of scan time) and, once a second, the program's status() text."""
        self._next_check = n + self._check_every
        self._checks += 1
        if self._publish_status and self._checks % self._status_every == 0:
            self.control.publish_status(self._status_text(program))
        now = _perf_ns()
        beat = self.ring.header[HEARTBEAT]
        if beat != self._beat:
            self._beat, self._beat_at = beat, now
            return
        silent = (now - self._beat_at) * 1e-9
        if self.lost is None and silent > LOST_AFTER_S:
            code = self._child.process.poll()
            if code is not None or silent > HUNG_AFTER_S:
                self._lose(f"the housekeeping process {_ended(code)} at cycle {n}")

    def _lose(self, reason: str) -> None:
        logger = "the log, " if self.options.get("log") else ""
        self.lost = f"{reason}; {logger}the status line, the HMI and the dashboard are off"
        if self.policy == "safe-stop":
            self._executor.request_stop(f"housekeeping lost: {reason}")

    def _wait_for_room(self, w: int) -> None:
        """Simulated clock: wait for the reader instead of overwriting a row it has not taken (lossless)."""
        header = self.ring.header
        since = _perf_ns()
        while w - header[READ] >= self.ring.mask:
            time.sleep(0.0002)
            if (_perf_ns() - since) * 1e-9 > LOST_AFTER_S and self._child.process.poll() is not None:
                self._lose(f"the housekeeping process {_ended(self._child.process.poll())}")
                return

    @staticmethod
    def _status_text(program) -> str:
        try:
            return json.dumps(program.status())
        except Exception as exc:  # a status() bug must not end the run
            return json.dumps({"status": f"<{type(exc).__name__}>"})

    # -- the end ---------------------------------------------------------------------------------
    def stop(self) -> None:
        """Write the final row, state and reason; wait for the housekeeping side's figures (idempotent)."""
        executor = self._executor
        if self.ring is None or executor is None:
            return
        try:
            if self._child.running and self.lost is None:
                self._finish(executor)
        finally:
            self._child.finish(wait=1.0)
            self._close()

    def _finish(self, executor) -> None:
        self._request = None
        self._refresh_parameters(executor.program)
        self._record(executor.cycle, executor.program)      # a group the last drain applied, for the last row
        self.control.publish_final(executor.fault_reason or executor.stop_reason or "")
        self.ring.header[FINAL_STATE] = list(State).index(executor.state)
        # "finished" names the last row before it is counted: a reader that takes it knows it is the last
        self.ring.header[FINISHED] = self.ring.header[WRITTEN] + 1
        self.on_cycle(executor.cycle, executor.t, executor.image, executor.program)  # the safe outputs' row
        conn = self._child.conn
        try:
            if conn.poll(FINISH_WAIT_S + self.options.get("linger", 0.0)):
                message = conn.recv()
                if message[0] == "figures":
                    self.reported = message[1]
        except (EOFError, OSError):
            pass

    def _close(self) -> None:
        for shared in (self.ring, self.changes, self.control):
            if shared is not None:
                shared.close()


def _ended(code: int | None) -> str:
    """How the housekeeping process ended, from its exit status (None: it runs, and has not answered)."""
    if code is None:
        return f"stopped answering for {HUNG_AFTER_S:g} s"
    return f"was killed by signal {-code}" if code < 0 else f"exited with status {code}"
