"""The runtime's own Modbus TCP server, for HMI and SCADA access while it runs.

:class:`HmiServer` is an executor housekeeper.  Three parts, none of them in
the scan's way (in ``rtctl run`` the first two run in the housekeeping
process, :mod:`rtctl.housekeeping`, against its mirror of the executor):

* in the scan thread, ``on_cycle`` copies the mapped image and trace values of
  the cycle into a preallocated list under a sequence counter (a few list
  stores, no lock, no allocation beyond two small ints);
* a bridge thread wakes every ``hmi.refresh`` seconds, takes a consistent copy,
  adds the program's parameters, the status words and the statistics, and
  sends them to the server process; it also receives checked writes from the
  server process, posts each as one group to ``executor.mailbox`` (applied
  atomically at a cycle boundary by the program's own ``set_parameter``),
  waits for the verdict, logs it, hands an applied group to the mailbox's
  listeners (the retain file is written here, :mod:`rtctl.retain`) and answers;
* the pymodbus server runs in a process of its own
  (:mod:`rtctl.hmi.endpoint`), so floods, many connections and malformed
  frames are handled on another interpreter and never compete with the scan
  for the interpreter lock.

Security defaults: bound to 127.0.0.1 unless ``hmi.bind`` says otherwise,
``hmi.allow`` restricts clients, ``hmi.read_only`` refuses every write, only
``writable`` registers accept writes.

Audit: every applied change and every refused request is one line on stderr
(``rtctl hmi: applied CLIENT at cycle N (t S s): NAME OLD -> NEW``, with
``; REGISTER: ramping from OLD to NEW UNIT at R UNIT/s`` when the register's
``on_large_step: ramp`` ramps it /
``rtctl hmi: refused CLIENT at cycle N: FC.. exception C (name): reason``;
under systemd that is the service's journal), and every refusal is counted:
:meth:`HmiServer.figures` (printed at the end of ``rtctl run``, and in its
``--stats-json``) adds the endpoint's totals to the runtime's own.  Applied
changes are kept in :attr:`HmiServer.changes`, the runtime's refusals in
:attr:`HmiServer.refusals`.  "cycle" is the executor's 0-based index of the
cycle at whose end the change was applied: the data log's row with that
``cycle`` still shows the old value, the next row the new one.
"""

from __future__ import annotations

import logging
import sys
import threading
import time
from array import array
from collections import deque
from dataclasses import dataclass

from rtctl.hmi.register_map import DEVICE_FAILURE, ILLEGAL_VALUE, RAMPED
from rtctl.hmi.sources import resolve, served_map
from rtctl.profile.schema import HmiConfig
from rtctl.scan.child_process import ChildProcess
from rtctl.scan.lifecycle import State
from rtctl.transports.modbus import exception_text

log = logging.getLogger("rtctl.hmi")

#: ``status:state`` word values
STATE_CODES = {State.CONFIGURED: 0, State.ACTIVE: 1, State.STOPPED: 2, State.FAULT: 3}


@dataclass(frozen=True)
class Change:
    """One accepted write: when, from whom, what, and the cycle it took effect at."""

    wall_time: float
    scan_time: float
    cycle: int
    client: str
    changes: tuple[tuple[str, float], ...]
    before: tuple[float, ...]


@dataclass(frozen=True)
class Refusal:
    wall_time: float
    client: str
    code: int
    reason: str


class HmiServer:
    """The Modbus TCP server of a running executor (a housekeeper).

    Parameters
    ----------
    config
        The profile's ``hmi`` section.
    where
        Prefix for configuration errors (the profile file).
    controller
        The running controller's name: only the registers served for it
        (:func:`~rtctl.hmi.register_map.served_registers`); None serves all.
    announce
        Called with one line (address, port, registers) once the server listens.
    """

    def __init__(self, config: HmiConfig, where: str = "hmi", controller: str | None = None,
                 announce=None) -> None:
        self.announce = announce
        self.config, self.map = served_map(config, where, controller)
        self.where = where
        self.port: int | None = None
        self.changes: deque[Change] = deque(maxlen=10_000)
        #: called with (kind, text) for each change applied and refusal (the --log recorder's)
        self.event_sinks: list = []
        self.refusals: deque[Refusal] = deque(maxlen=10_000)
        #: refusals per Modbus exception code: the runtime's own, and the endpoint's latest totals
        self._refused_here: dict[int, int] = {}
        self._refused_there: dict[int, int] = {}
        self._connections_refused = 0
        #: where the audit lines go
        self.audit = sys.stderr
        self._executor = None
        self._child = ChildProcess("rtctl.hmi.endpoint", "hmi server")
        self._bridge: threading.Thread | None = None
        self._stopping = threading.Event()
        self._seq = 0
        self._slots: tuple = ()
        self._snapshot: list[float] = []

    # -- housekeeper interface ---------------------------------------------------
    def start(self, executor) -> None:
        """Resolve every register's source, start the server process and the bridge."""
        self._executor = executor
        self._readers = self._resolve(executor)
        self.port = self._child.start(self.config, self.where)
        log.info("HMI Modbus TCP server on %s:%d (%s, %d registers)", self.config.bind, self.port,
                 "read-only" if self.config.read_only else "writable", len(self.map.registers))
        if self.announce is not None:
            self.announce(f"hmi: Modbus TCP server on {self.config.bind}:{self.port} "
                          f"({'read-only' if self.config.read_only else 'writable'}, {len(self.map.registers)} registers)")
        self._stopping.clear()
        self._publish()
        self._bridge = threading.Thread(target=self._bridge_loop, name="rtctl-hmi-bridge", daemon=True)
        self._bridge.start()

    def on_cycle(self, n: int, t: float, image, program) -> None:
        """Copy the mapped values of this cycle (scan thread; no lock, no allocation)."""
        self._seq += 1
        snapshot = self._snapshot
        i = 0
        for values, index in self._slots:
            snapshot[i] = values[index]
            i += 1
        self._seq += 1

    def stop(self) -> None:
        """Stop the bridge and the server process (idempotent)."""
        if self._bridge is not None:
            self._stopping.set()
            self._bridge.join()
            self._bridge = None
        conn = self._child.conn
        if conn is not None:
            try:
                conn.send(("stop",))
                while conn.poll(2.0):  # the endpoint's final totals, then EOF
                    message = conn.recv()
                    if message[0] == "refusals":
                        self._handle(message)
            except (OSError, ValueError, EOFError):
                pass
        self._child.finish()

    def __enter__(self) -> HmiServer:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    # -- sources ---------------------------------------------------------------------
    def _resolve(self, executor) -> list:
        """One reader per register, in map order; ConfigError for a source that does not exist."""
        readers, slots = resolve(self.map, self.where, executor.image, executor.program)
        self._slots = tuple(slots)
        self._snapshot = [0.0] * len(slots)
        return readers

    def _consistent_snapshot(self) -> list[float]:
        """A copy of the values of one cycle (retries while the scan is writing)."""
        for _ in range(100):
            before = self._seq
            if before & 1 == 0:
                copy = list(self._snapshot)
                if self._seq == before:
                    return copy
            time.sleep(0)
        return list(self._snapshot)

    def values(self) -> list[float]:
        """The engineering value of every register, in map order (off the scan thread)."""
        executor = self._executor
        snapshot = self._consistent_snapshot()
        parameters = executor.program.parameters()
        stats = executor.stats
        out = []
        for kind, target in self._readers:
            if kind == "snapshot":
                out.append(snapshot[target])
            elif kind == "param":
                out.append(float(parameters.get(target, 0.0)))
            elif kind == "status":
                if target == "state":
                    out.append(float(STATE_CODES.get(executor.state, 0)))
                elif target == "fault":
                    out.append(1.0 if executor.state is State.FAULT else 0.0)
                elif target == "cycle":
                    out.append(float(executor.cycle))
                else:
                    out.append(float(executor.t))
            else:
                name, field = target
                if not field:
                    out.append(float(getattr(stats, name)))
                else:
                    h = getattr(stats, name)
                    if h.count == 0:
                        out.append(0.0)
                    elif field == "count":
                        out.append(float(h.count))
                    elif field == "mean":
                        out.append(h.total / h.count * 1e-9)
                    else:
                        out.append((h.minimum if field == "min" else h.maximum) * 1e-9)
        return out

    # -- bridge thread -----------------------------------------------------------------
    def _publish(self) -> None:
        self._child.conn.send(("values", array("d", self.values()).tobytes(), self._executor.cycle))

    def figures(self) -> dict:
        """The audit totals: changes applied, requests refused (all, and per exception code), connections refused."""
        by_code = dict(self._refused_there)
        for code, count in self._refused_here.items():
            by_code[code] = by_code.get(code, 0) + count
        return {"port": self.port, "changes": len(self.changes), "refused": sum(by_code.values()),
                "refused_by_code": {str(code): by_code[code] for code in sorted(by_code)},
                "connections_refused": self._connections_refused}

    def _bridge_loop(self) -> None:
        refresh = self.config.refresh
        next_publish = time.monotonic() + refresh
        while not self._stopping.is_set():
            try:
                if self._child.conn.poll(max(0.0, min(next_publish - time.monotonic(), refresh))):
                    self._handle(self._child.conn.recv())
                if time.monotonic() >= next_publish:
                    self._publish()
                    next_publish = max(next_publish + refresh, time.monotonic())
            except (EOFError, OSError, BrokenPipeError):
                log.warning("HMI server process ended; operator access is off")
                return

    def _handle(self, message: tuple) -> None:
        if message[0] == "write":
            _, request, changes, client = message
            self._child.conn.send(("done", request, self._apply(changes, client)))
        elif message[0] == "refusals":
            _, self._refused_there, self._connections_refused = message

    def _apply(self, changes: tuple[tuple[str, float], ...], client: str) -> tuple[int, str] | None:
        """Post one group of changes and wait for the scan's verdict; None when applied, RAMPED when ramped."""
        executor = self._executor
        if executor.state is not State.ACTIVE:
            return self._refused(client, DEVICE_FAILURE, f"runtime is {executor.state.value}; nothing changed")
        before_all = executor.program.parameters()
        before = tuple(float(before_all.get(name, float("nan"))) for name, _ in changes)
        request = executor.mailbox.post(changes)
        if not request.done.wait(self.config.write_timeout):
            return self._refused(client, DEVICE_FAILURE,
                                 f"not applied within {self.config.write_timeout:g} s: {_describe(changes)}")
        if request.error is not None:
            return self._refused(client, ILLEGAL_VALUE, f"{_describe(changes)} refused by the program: {request.error}")
        change = Change(time.time(), executor.t, request.cycle, client, tuple(changes), before)
        self.changes.append(change)
        line = (f"applied {client} at cycle {request.cycle} (t {executor.t:.6f} s): "
                + ", ".join(f"{name} {old:g} -> {new:g}" for (name, new), old in zip(changes, before))
                + "".join(f"; {ramp}" for ramp in request.ramping))
        self._say(line)
        self._event("change", f"hmi: {line}")
        executor.mailbox.report(request)  # the retain file is written before the client is answered
        return RAMPED if request.ramping else None

    def _refused(self, client: str, code: int, reason: str) -> tuple[int, str]:
        self.refusals.append(Refusal(time.time(), client, code, reason))
        self._refused_here[code] = self._refused_here.get(code, 0) + 1
        self._say(f"refused {client} at cycle {self._executor.cycle}: {exception_text(code)}: {reason}")
        self._event("refusal", f"hmi: refused {client}: {exception_text(code)}: {reason}")
        return code, reason

    def _event(self, kind: str, text: str) -> None:
        """Hand one event to the event sinks (the --log recorder's): a change or a refusal."""
        for sink in self.event_sinks:
            sink(kind, text)

    def _say(self, line: str) -> None:
        self.audit.write(f"rtctl hmi: {line}\n")
        self.audit.flush()


def _describe(changes) -> str:
    return ", ".join(f"{name}={value:g}" for name, value in changes)
