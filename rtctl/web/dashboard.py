"""The web dashboard of a running executor (a housekeeper), served from a process of its own.

Three parts, as for the HMI server (:mod:`rtctl.hmi.server`), none of them
in the scan's way (in ``rtctl run`` the first two run in the housekeeping
process, :mod:`rtctl.housekeeping`, against its mirror of the executor, fed
from the scan's one row per cycle in shared memory):

* in the scan thread, ``on_cycle`` writes the cycle's row into a
  :class:`~rtctl.web.feed.FeedRing` (cycle, time, wake-up latency, program
  time, the trend signals): stores by index and a counter, no lock; when
  nobody reads, the oldest rows are overwritten;
* a bridge thread wakes every ``web.refresh`` seconds, takes the new rows,
  adds the status, the scan statistics and the online parameters, and sends
  them to the web process; it posts each checked parameter change from the
  web process as one group to ``executor.mailbox`` (applied atomically at a
  cycle boundary by the program's own ``set_parameter``), answers with the
  scan's verdict without waiting for it (after handing an applied group to the
  mailbox's listeners: the retain file, :mod:`rtctl.retain`), and turns a stop button press into
  ``executor.request_stop`` (a normal stop: safe outputs);
* the HTTP server (Starlette on uvicorn) runs in its own process
  (``python -m rtctl.web.endpoint``, niced by 10), so page loads, event
  streams and floods never compete with the scan for the interpreter lock.
  The bridge writes to it with a send timeout: a web process that stops
  reading is ended, the scan is not held.

The editable parameters are the writable ``param:`` entries of the profile's
``hmi`` section, checked by the same :class:`~rtctl.hmi.register_map.RegisterMap`
(allow-list, ranges, PID(190) words, whole groups).  Every applied change and
every refusal goes to the ``rtctl.web`` logger and the ``audit`` stream with
the client's address, and is kept in :attr:`WebDashboard.applied` /
:attr:`WebDashboard.refused`.  The totals -- changes applied, and every
refusal, busy answer and error the web process counted
(:mod:`rtctl.web.answers`) -- are :meth:`WebDashboard.answers`, which
``rtctl run`` prints at the end of the run and writes to ``--stats-json``.
"""

from __future__ import annotations

import importlib.util
import logging
import os
import secrets
import threading
import time
from collections import deque

from rtctl.errors import ConfigError
from rtctl.hmi.register_map import RegisterMap, served_registers
from rtctl.hmi.server import Change, Refusal
from rtctl.log.events import executor_status
from rtctl.profile.schema import Profile, WebConfig
from rtctl.scan.child_process import ChildProcess
from rtctl.scan.lifecycle import State
from rtctl.web.address import url_host
from rtctl.web.answers import AnswerTally
from rtctl.web.display import display_of
from rtctl.web.feed import ROW_HEAD, FeedRing
from rtctl.log.logsafe import printable
from rtctl.web.security import AccessPolicy, wildcard_refusal

log = logging.getLogger("rtctl.web")

#: the bridge's longest blocking send to the web process, s; past it the web process is ended
SEND_TIMEOUT = 2.0
#: ring length in bridge refresh intervals (slack before the oldest rows are dropped)
RING_REFRESHES = 64
_HISTOGRAMS = ("latency", "cycle", "cpu", "program")


def web_token(config: WebConfig, where: str) -> str | None:
    """The write token the profile names (``web.token``, or the variable ``web.token_env``)."""
    if config.token_env:
        value = os.environ.get(config.token_env)
        if not value:
            raise ConfigError(f"{where}: web.token_env: expected the environment variable {config.token_env} "
                              "to hold the token, found it unset or empty")
        return value
    return config.token or None


class WebDashboard:
    """The dashboard of one run (an executor housekeeper).

    Parameters
    ----------
    config
        The profile's ``web`` section (with ``--web`` applied).
    profile
        The loaded profile: the ``hmi`` section gives the editable parameters.
    controller
        The controller's name, for the page's title.
    audit
        A text stream that gets one line per applied change, refusal and stop.
    """

    def __init__(self, config: WebConfig, profile: Profile, controller: str, audit=None) -> None:
        self.config = config
        self.where = profile.path or profile.name
        missing = [name for name in ("starlette", "uvicorn") if importlib.util.find_spec(name) is None]
        if missing:
            raise ConfigError(f"{self.where}: web: the dashboard needs {' and '.join(missing)}: "
                              "pip install 'rtctl[web]'")
        self.token = web_token(config, self.where)
        refusal = wildcard_refusal(config.bind, config.hosts)
        if refusal:
            raise ConfigError(f"{self.where}: {refusal}")
        registers = served_registers(profile.hmi.registers, controller) if profile.hmi is not None else ()
        self.map = RegisterMap(registers, where=f"{self.where}: hmi.registers")
        self.params = tuple(r for r in self.map.holding if r.config.writable)
        self.profile_name = profile.name
        self._profile = profile
        self._registers = registers
        self._units = {c.name: c.unit for c in (*profile.io.inputs, *profile.io.outputs)}
        self.controller = controller
        self.audit = audit
        self.port: int | None = None
        self.url: str | None = None
        self.applied: deque[Change] = deque(maxlen=10_000)
        self.refused: deque[Refusal] = deque(maxlen=10_000)
        self.changes_applied = 0
        self._answers = AnswerTally().figures()
        self.ring: FeedRing | None = None
        self._slots: tuple = ()
        self._executor = None
        self._child = ChildProcess("rtctl.web.endpoint", "web dashboard", send_timeout=SEND_TIMEOUT)
        self._bridge: threading.Thread | None = None
        self._stopping = threading.Event()
        self._pending: list = []
        self.run_id: str | None = None
        #: called with (kind, text) for each change applied, refusal and acknowledge (the --log recorder's)
        self.event_sinks: list = []

    # -- housekeeper interface ------------------------------------------------------
    def start(self, executor) -> None:
        """Resolve the signals and parameters, start the web process and the bridge."""
        self._executor = executor
        self.run_id = f"{time.strftime('%Y%m%dT%H%M%S')}-{secrets.token_hex(3)}"
        signals = self._resolve(executor)
        refreshes = max(1, int(self.config.refresh / executor.period_s))
        capacity = 1 << max(10, (RING_REFRESHES * refreshes - 1).bit_length())
        self.ring = FeedRing(len(ROW_HEAD) + len(signals), capacity)
        self.port = self._child.start(self._setup(signals, executor), f"{self.where}: web")
        self.url = f"http://{url_host(self.config.bind)}:{self.port}/"
        self._note(f"dashboard on {self.url} ({self._policy().mode})")
        self._stopping.clear()
        self._bridge = threading.Thread(target=self._bridge_loop, name="rtctl-web-bridge", daemon=True)
        self._bridge.start()

    def on_cycle(self, n: int, t: float, image, program) -> None:
        """Write this cycle's row into the ring (scan thread; no lock, never waits)."""
        ring = self.ring
        data = ring.data
        i = (ring.written & ring.mask) * ring.width
        executor = self._executor
        data[i] = n
        data[i + 1] = t
        data[i + 2] = executor.last_latency_ns
        data[i + 3] = executor.last_program_ns
        i += 4
        for values, index in self._slots:
            data[i] = values[index]
            i += 1
        ring.written += 1

    def stop(self) -> None:
        """Send the final status, stop the bridge and the web process (idempotent)."""
        if self._bridge is not None:
            self._stopping.set()
            self._bridge.join()
            self._bridge = None
        if self._child.running:
            try:
                self._publish()
                lost = self._executor.state is State.LOST     # the scan process was killed
                self._child.conn.send(("stop", self._executor.stop_reason) if lost else ("stop",))
            except (OSError, ValueError):
                pass
            if self.config.linger > 0:
                self._say(f"the dashboard keeps the run's final state for {self.config.linger:g} s "
                          "(read-only; web.linger, --web-linger)")
            try:
                self._after_the_end(self.config.linger + 5.0)
                self._child.finish(wait=1.0)
            except KeyboardInterrupt:
                self._child.kill()
                raise

    def answers(self) -> dict:
        """The audit totals: changes applied, and the web process's refusals, busy answers and errors.

        ``{"changes", "refused", "busy", "errors": counts, "by_status": {"400": n ...}, "streams_refused": n}``
        (:mod:`rtctl.web.answers`); complete after :meth:`stop`.
        """
        return {"changes": self.changes_applied, **self._answers}

    def _after_the_end(self, longest: float) -> None:
        """Until the web process ends (its linger), write the events it still says (the fault, acknowledges).

        Read up to its end of the pipe: its last message, the final count of its answers, comes as it exits.
        """
        deadline = time.monotonic() + longest
        conn, process = self._child.conn, self._child.process
        try:
            while time.monotonic() < deadline:
                if conn.poll(0.1):
                    message = conn.recv()
                    if message[0] in ("event", "refused", "answers"):
                        self._handle(message)
                elif process.poll() is not None:
                    return
        except (EOFError, OSError):
            pass

    def __enter__(self) -> WebDashboard:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    # -- set-up ---------------------------------------------------------------------------
    def _policy(self) -> AccessPolicy:
        c = self.config
        return AccessPolicy(c.bind, self.port or c.port, self.token, c.read_only, c.hosts)

    def _resolve(self, executor) -> list[dict]:
        """The trend signals as (values, index) slots; ConfigError for one that does not exist."""
        image, program = executor.image, executor.program
        sources = {"input": (image.input_names, image.inputs), "output": (image.output_names, executor.applied),
                   "trace": (program.trace_names, program.trace)}
        chosen = self.config.signals or tuple(f"{kind}:{name}" for kind, (names, _) in sources.items() for name in names)
        slots, signals = [], []
        for source in chosen:
            kind, _, name = source.partition(":")
            if kind not in sources or name not in sources[kind][0]:
                known = ", ".join(f"{k}:{n}" for k, (names, _) in sources.items() for n in names)
                raise ConfigError(f"{self.where}: web.signals: expected one of {known}; found {source!r}")
            names, values = sources[kind]
            slots.append((values, names.index(name)))
            unit = self._units.get(name, "1") if kind != "trace" else "1"
            try:
                display = display_of(source, kind, name, unit, self._profile)
            except ValueError as exc:
                raise ConfigError(f"{self.where}: status: {source}: display_unit: expected {exc}") from None
            signals.append({"source": source, "name": name, "kind": kind, "si_unit": unit, **display})
        parameters = program.parameters()
        missing = [r.config.name for r in self.params if r.target not in parameters]
        if missing:
            raise ConfigError(f"{self.where}: hmi.registers {', '.join(missing)}: {program.kind} has online "
                              f"parameters {', '.join(sorted(parameters)) or '(none)'}")
        self._slots = tuple(slots)
        return signals

    def _setup(self, signals: list[dict], executor) -> dict:
        """Everything the web process needs to know, sent once."""
        return {
            "config": self.config, "token": self.token, "run": self.run_id, "profile": self.profile_name,
            "controller": self.controller, "summary": executor.program.summary,
            "period": executor.period_s, "signals": signals, "columns": list(ROW_HEAD),
            "registers": self._registers,
            "params": [row for row in self.map.rows() if row["writable"]],
            "outputs": list(executor.image.output_names),
        }

    # -- bridge thread ------------------------------------------------------------------
    def status(self) -> dict:
        """State, fault, statistics, parameters and outputs as written (off the scan thread)."""
        executor = self._executor
        stats = executor.stats
        parameters = executor.program.parameters()
        histograms = {}
        for name in _HISTOGRAMS:
            h = getattr(stats, name)
            histograms[name] = ({"count": h.count, "min": h.minimum, "max": h.maximum, "mean": h.total / h.count}
                                if h.count else {"count": 0})
        return {
            **executor_status(executor), "histograms": histograms,
            "params": {r.config.name: float(parameters.get(r.target, float("nan"))) for r in self.params},
            "outputs": dict(zip(executor.image.output_names, executor.applied)),
            "lost": self.ring.lost if self.ring else 0,
        }

    def _publish(self) -> None:
        payload, rows = self.ring.take()
        self._child.conn.send(("samples", payload, rows))
        self._child.conn.send(("status", self.status()))

    def _bridge_loop(self) -> None:
        refresh = self.config.refresh
        next_publish = time.monotonic()
        while not self._stopping.is_set():
            try:
                wait = max(0.0, min(next_publish - time.monotonic(), refresh))
                if self._pending:
                    wait = min(wait, 0.002)
                if self._child.conn.poll(wait):
                    self._handle(self._child.conn.recv())
                self._answer_done()
                if time.monotonic() >= next_publish:
                    self._publish()
                    next_publish = max(next_publish + refresh, time.monotonic())
            except (EOFError, OSError):
                log.warning("web dashboard process ended or stopped reading; the dashboard is off")
                self._child.kill()
                return

    def _handle(self, message: tuple) -> None:
        kind = message[0]
        executor = self._executor
        if kind == "write":
            _, request_id, changes, client = message
            if executor.state is not State.ACTIVE:
                self._reply(request_id, self._refused(client, 503, f"runtime is {executor.state.value}; "
                                                                   "nothing changed"))
                return
            before_all = executor.program.parameters()
            before = tuple(float(before_all.get(name, float("nan"))) for name, _ in changes)
            request = executor.mailbox.post(tuple(changes))
            deadline = time.monotonic() + self.config.write_timeout
            self._pending.append((request_id, request, deadline, tuple(changes), before, client))
        elif kind == "refused":
            _, client, code, reason = message
            self._refused(client, code, reason)
        elif kind == "answers":
            self._answers = message[1]
        elif kind == "event":
            _, cycle, t, severity, event_kind, text = message
            where = f"cycle {cycle} (t={t:.6f} s)" if cycle is not None else "before the first status"
            self._note(f"{severity} {event_kind} at {where}: {text}")
            if event_kind == "ack":         # the other kinds the recorder sees in the executor itself
                self._event("ack", text)
        elif kind == "stop-request":
            _, request_id, client = message
            if executor.state is not State.ACTIVE:
                self._reply(request_id, self._refused(client, 409, f"runtime is {executor.state.value}"))
                return
            executor.request_stop(f"stop from the web dashboard ({client})")
            self._note(f"stop requested from {client} at cycle {executor.cycle}")
            self._reply(request_id, {"stopping": True, "cycle": executor.cycle})

    def _answer_done(self) -> None:
        """Answer every pending change the scan has applied or refused, or that timed out."""
        still = []
        now = time.monotonic()
        executor = self._executor
        for entry in self._pending:
            request_id, request, deadline, changes, before, client = entry
            described = ", ".join(f"{name}={value:g}" for name, value in changes)
            if request.done.is_set():
                if request.error is not None:
                    result = self._refused(client, 422, f"{described} refused by the program: {request.error}")
                else:
                    change = Change(time.time(), executor.t, request.cycle, client, changes, before)
                    self.applied.append(change)
                    self.changes_applied += 1
                    line = (f"change from {client} applied at cycle {request.cycle} (t={executor.t:.6f} s): "
                            + ", ".join(f"{name} {old:g} -> {new:g}" for (name, new), old in zip(changes, before))
                            + "".join(f"; {ramp}" for ramp in request.ramping))
                    self._note(line)
                    self._event("change", f"web: {line}")
                    executor.mailbox.report(request)  # the retain file is written before the answer
                    result = {"applied": True, "cycle": request.cycle, "changes": changes, "before": before,
                              "ramping": list(request.ramping)}
                self._reply(request_id, result)
            elif now > deadline:
                self._reply(request_id, self._refused(client, 503, f"not applied within "
                                                                   f"{self.config.write_timeout:g} s: {described}"))
            else:
                still.append(entry)
        self._pending = still

    def _reply(self, request_id: int, result: dict) -> None:
        self._child.conn.send(("done", request_id, result))

    def _refused(self, client: str, code: int, reason: str) -> dict:
        reason = printable(reason)          # it may quote a request's header or a name it sent
        self.refused.append(Refusal(time.time(), client, code, reason))
        log.warning("web write from %s refused (%d): %s", printable(client), code, reason)
        self._say(f"refused write from {client}: {reason}")
        self._event("refusal", f"web: write from {client} refused ({code}): {reason}")
        return {"refused": reason, "status": code}

    def _event(self, kind: str, text: str) -> None:
        """Hand one event to the event sinks (the --log recorder's): a change, a refusal, an acknowledge."""
        for sink in self.event_sinks:
            sink(kind, printable(text))

    def _note(self, line: str) -> None:
        line = printable(line)
        log.info("web %s", line)
        self._say(line)

    def _say(self, line: str) -> None:
        """One audit line (control characters escaped); on a terminal, over the live status line."""
        line = printable(line)
        if self.audit is not None:
            clear = "\r\033[K" if getattr(self.audit, "isatty", lambda: False)() else ""
            self.audit.write(f"{clear}rtctl run: web: {line}\n")

