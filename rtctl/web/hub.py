"""The web process's view of the run: trend history, latest status, live pages, changes in flight.

Fed by the runtime's bridge over one pipe (see :mod:`rtctl.web.endpoint`):

``("samples", bytes, rows)``
    float64 rows (cycle, t, latency_ns, program_ns, signals ...) since the last;
``("status", dict)``
    state, fault, counters, parameters, outputs as written -- one page update;
``("done", id, result)``
    the scan's verdict on a change or a stop request;
``("stop",)``
    the run ended: the last status has been sent;
``("stop", why)``
    the scan process ended without a stop (the housekeeping process saw it
    killed): the pages show the run *gone*, with ``why``.

To the runtime it sends, beside writes, stops, refusals and events,
``("answers", figures)``: the counts of its refusals, busy answers and errors
(:mod:`rtctl.web.answers`), after each status update that finds them changed.

Every message to a page carries the run's id (``run``): a page opened on
another run (a new ``rtctl run`` on the same port) reloads instead of mixing
two runs' data.  When the runtime's pipe closes without ``stop`` the run is
*gone* (killed): the pages are told so, not shown its last status as live.

A live stream's first message is its ``history`` (the trend so far); every
update's ``samples`` are the rows since, both as binary blocks
(:mod:`rtctl.web.frames`).  Each live page is a :class:`Subscriber` with a short queue; a page that
falls behind loses its oldest updates (counted), never the server's time.
"""

from __future__ import annotations

import asyncio
import itertools
import json
import math
import time
from collections import deque

import numpy as np

from rtctl.hmi.register_map import ILLEGAL_VALUE, RegisterMap, WriteRefused
from rtctl.web.answers import AnswerTally
from rtctl.web.display import shown, with_signs
from rtctl.log.event_list import EventList
from rtctl.web.frames import frame
from rtctl.web.latency import LatencyDistribution
from rtctl.log.logsafe import printable

#: updates queued per live page before the oldest is dropped
PAGE_QUEUE = 32
#: how often the latency percentiles and histogram are recomputed, s
LATENCY_INTERVAL = 0.5
#: changes waiting for the scan at once; more are refused as busy
MAX_PENDING_WRITES = 4
#: shortest time between two changes forwarded to the runtime, s
MIN_WRITE_INTERVAL = 0.02
#: shortest time between two refusal reports to the runtime's audit log, s (the rest are counted)
REFUSAL_REPORT_INTERVAL = 0.5
#: register types whose word holds whole raw numbers only
INTEGER_WORDS = ("int16", "uint16", "int32", "uint32")
#: how far from a whole raw number a value may be (relative) and still count as exact (float noise)
WHOLE_WORD_TOLERANCE = 1e-9
#: audit entries kept for a page's first load, and sent with every update
AUDIT_LENGTH = 50
AUDIT_LIVE = 10


class Subscriber:
    """One live page: a bounded queue of JSON updates (drop-oldest), its session and client address."""

    def __init__(self, session: str, address: str) -> None:
        self.session = session
        self.address = address
        self.queue: deque[str | None] = deque(maxlen=PAGE_QUEUE)
        self.event = asyncio.Event()
        self.dropped = 0

    def push(self, message: str | None) -> None:
        if len(self.queue) == self.queue.maxlen:
            self.dropped += 1
        self.queue.append(message)
        self.event.set()

    async def batch(self) -> list[str | None]:
        """Every update queued (at least one); a None in it means the run has ended."""
        while not self.queue:
            self.event.clear()
            await self.event.wait()
        batch = list(self.queue)
        self.queue.clear()
        return batch


def _finite(values) -> list:
    """Floats for JSON: NaN and infinities become null."""
    return [v if math.isfinite(v) else None for v in values]


class Hub:
    """Everything the web process knows about the run.

    Parameters
    ----------
    setup
        What the runtime sent at start (see :meth:`rtctl.web.dashboard.WebDashboard._setup`).
    send
        Sends one message to the runtime's bridge.
    """

    def __init__(self, setup: dict, send) -> None:
        self.setup = setup
        self.config = config = setup["config"]
        self.send = send
        self.signals = with_signs(setup["signals"])
        self.width = len(setup["columns"]) + len(self.signals)
        period = setup["period"]
        self.stride = max(1, round(1.0 / (period * config.plot_rate)))
        self.history: deque[list[float]] = deque(maxlen=int(config.history / (period * self.stride)) + 1)
        self.map = RegisterMap(setup["registers"])
        self.latency = LatencyDistribution()
        self.status: dict | None = None
        self.audit: deque[dict] = deque(maxlen=AUDIT_LENGTH)
        self.answers = AnswerTally()
        self._answers_sent = 0
        self.subscribers: set[Subscriber] = set()
        self.events = EventList()
        self._events_sent = 0
        self.run = setup["run"]
        self.ended = False
        self.gone: str | None = None
        self.received = 0
        self._fresh: list[np.ndarray] = []
        self._latency_summary: dict = {}
        self._latency_at = 0.0
        self._ids = itertools.count(1)
        self._pending: dict[int, asyncio.Future] = {}
        self._write_lock = asyncio.Lock()
        self._waiting = 0
        self._last_write = 0.0
        self._last_report = 0.0
        self._unreported = 0

    # -- from the runtime -----------------------------------------------------------
    def on_message(self, message: tuple) -> None:
        kind = message[0]
        if kind == "samples":
            self._samples(message[1], message[2])
        elif kind == "status":
            self.status = message[1]
            for event in self.events.observe(self.status):
                self._said(event)
            self._broadcast()
            if self.answers.version != self._answers_sent:
                self.send_answers()
        elif kind == "done":
            future = self._pending.pop(message[1], None)
            if future is not None and not future.done():
                future.set_result(message[2])
        elif kind == "stop":
            self.end(message[1] if len(message) > 1 else None)

    def send_answers(self) -> None:
        """Send the runtime the counts of refusals, busy answers and errors so far."""
        self._answers_sent = self.answers.version
        self._send(("answers", self.answers.figures()))

    def end(self, gone: str | None = None) -> None:
        """The run is over (``gone``: why it ended without its final status): tell every page."""
        if not self.ended:
            self.ended = True
            self.gone = gone
            final = self._final()
            for subscriber in self.subscribers:
                subscriber.push(final)
                subscriber.push(None)

    def _final(self) -> str:
        return json.dumps({"type": "end", "run": self.run, "status": self.status, "gone": self.gone,
                           "latency": self._latency(force=True)})

    def _samples(self, payload: bytes, rows: int) -> None:
        if not rows:
            return
        block = np.frombuffer(payload, dtype=np.float64).reshape(rows, self.width)
        self.received += rows
        self.latency.add(block[:, 2])
        kept = block[block[:, 0] % self.stride == 0]
        signals = shown(kept[:, 4:], self.signals)
        columns = np.column_stack([np.round(kept[:, 1], 6), *signals])     # t to the µs, signals as displayed
        self.history.extend(columns.tolist())
        self._fresh.append(columns)

    def _latency(self, force: bool = False) -> dict:
        now = time.monotonic()
        if force or now - self._latency_at >= LATENCY_INTERVAL:
            self._latency_at = now
            p50, p99, p999 = self.latency.percentiles()
            self._latency_summary = {"count": self.latency.count, "p50": p50, "p99": p99, "p99.9": p999,
                                     **self.latency.histogram()}
        return self._latency_summary

    def _broadcast(self) -> None:
        update = {"type": "update", "run": self.run, "samples": frame(self._fresh_rows()), "status": self.status,
                  "latency": self._latency(), "audit": list(self.audit)[-AUDIT_LIVE:]}
        if self.events.version != self._events_sent:
            self._events_sent = self.events.version
            update["events"] = self.events.shown()
        message = json.dumps(update)
        self._fresh = []
        for subscriber in self.subscribers:
            subscriber.push(message)

    def _fresh_rows(self) -> np.ndarray:
        """The trend rows (t, signals ...) not yet sent to the pages."""
        return np.concatenate(self._fresh) if self._fresh else np.empty((0, 1 + len(self.signals)))

    def _history_message(self) -> str:
        """A new page's first message: the history up to the rows its first update will carry (no hole, no twice)."""
        rows = list(self.history)
        rows = rows[:max(0, len(rows) - sum(len(block) for block in self._fresh))]
        block = np.array(rows, dtype=np.float64).reshape(len(rows), 1 + len(self.signals))
        return json.dumps({"type": "history", "run": self.run, "samples": frame(block)})

    def columns(self, rows) -> dict:
        """Rows of (t, signals ...) as ``{"t": [...], "values": [[...] per signal]}``."""
        if not rows:
            return {"t": [], "values": [[] for _ in self.signals]}
        columns = list(zip(*rows))
        return {"t": list(columns[0]), "values": [_finite(c) for c in columns[1:]]}

    # -- for the pages ----------------------------------------------------------------
    def slot_refusal(self, session: str, address: str) -> str | None:
        """Why the page of ``session`` at ``address`` gets no live stream now, or None.

        A page that opens its stream again (a reconnect) first ends its old one.
        """
        for old in [s for s in self.subscribers if s.session == session]:
            old.push(None)
            self.subscribers.discard(old)
        config = self.config
        if len(self.subscribers) >= config.max_clients:
            return (f"no live slot: {config.max_clients} pages are live already (web.max_clients); "
                    "close one and reload")
        if sum(s.address == address for s in self.subscribers) >= config.max_clients_per_address:
            return (f"no live slot: {config.max_clients_per_address} pages from {address} are live already "
                    "(web.max_clients_per_address); close one and reload")
        return None

    def subscribe(self, session: str, address: str) -> Subscriber:
        """A new live page (after :meth:`slot_refusal` said None)."""
        subscriber = Subscriber(session, address)
        if self.ended:                  # a page loaded after the end has the history from /api/history
            subscriber.push(self._final())
            subscriber.push(None)
        else:
            subscriber.push(self._history_message())
        self.subscribers.add(subscriber)
        return subscriber

    def unsubscribe(self, subscriber: Subscriber) -> None:
        self.subscribers.discard(subscriber)

    def snapshot(self) -> dict:
        """The history so far, the latest status and latency figures (a page's first load)."""
        return {"run": self.run, "samples": self.columns(self.history), "status": self.status,
                "latency": self._latency(True), "audit": list(self.audit), "ended": self.ended, "gone": self.gone,
                "events": self.events.shown()}

    async def change(self, values: dict, client: str) -> tuple[int, dict]:
        """Check ``{register name: engineering value}`` and have the scan apply it; (HTTP status, body)."""
        described = printable(", ".join(f"{name}={value:g}" for name, value in values.items()))
        try:
            self._check_whole_words(values)
            changes = self.map.decode_values(values)
        except WriteRefused as refused:
            return self.refuse(client, 422, refused.reason, f"set {described}")
        status, result = await self._forward(("write",), changes, client)
        self._record(client, f"set {described}", result)
        if "refused" not in result:
            self.events.add("change", f"online change from {client}: {described}, applied at cycle "
                                                 f"{result.get('cycle')}", self.status)   # logged by the runtime
        return status, result

    def acknowledge(self, event_id: int, client: str) -> tuple[int, dict]:
        """An operator's acknowledge of alarm ``event_id`` (audited); (HTTP status, body)."""
        event, reason = self.events.acknowledge(event_id, client, self.status)
        if event is None:
            return self.refuse(client, 409, reason, f"acknowledge {event_id}")
        self._said(self.events.events[-1])
        self._record(client, f"acknowledge alarm {event_id}", {"acknowledged": event_id})
        return 200, {"acknowledged": event_id, "event": event}

    def _said(self, event: dict) -> None:
        """Have the runtime write the event to its log (stderr and the rtctl.web logger)."""
        self._send(("event", event["cycle"], event["t"], event["severity"], event["kind"], event["text"]))

    def _check_whole_words(self, values: dict) -> None:
        """Refuse a value an integer word cannot hold exactly (1.5 into a word of scale 1), never round it."""
        by_name = {r.config.name: r.config for r in self.map.holding}
        for name, value in values.items():
            c = by_name.get(name)
            if c is None or c.type not in INTEGER_WORDS or not math.isfinite(value):
                continue
            raw = (value - c.offset) / c.scale
            nearest = round(raw)
            if abs(raw - nearest) > WHOLE_WORD_TOLERANCE * max(1.0, abs(raw)):
                low, high = math.floor(raw), math.ceil(raw)
                unit = f" {c.unit}" if c.unit and c.unit != "1" else ""
                raise WriteRefused(ILLEGAL_VALUE, f"{name}: {value:g}{unit} is raw {raw:.6g}, not a whole {c.type} word "
                                      f"(steps of {c.scale:g}{unit}): nearest {low * c.scale + c.offset:g} or "
                                      f"{high * c.scale + c.offset:g}{unit}; nothing changed")

    async def stop(self, client: str) -> tuple[int, dict]:
        """Ask the runtime for a normal stop (safe outputs)."""
        status, result = await self._forward(("stop-request",), None, client)
        self._record(client, "stop", result)
        return status, result

    def refuse(self, client: str, status: int, reason: str, what: str = "write") -> tuple[int, dict]:
        """A refusal made here: reported to the runtime's audit log (at most two a second)."""
        reason = printable(reason)          # it may quote a header or a name the request sent
        result = {"refused": reason, "status": status}
        self._record(client, what, result)
        self.events.add("refusal", f"{what} from {client} refused ({status}): {reason}", self.status)
        now = time.monotonic()
        if now - self._last_report >= REFUSAL_REPORT_INTERVAL:
            suffix = f" (and {self._unreported} more refusals not reported)" if self._unreported else ""
            self._last_report, self._unreported = now, 0
            self._send(("refused", client, status, reason + suffix))
        else:
            self._unreported += 1
        return status, result

    async def _forward(self, kind: tuple, changes, client: str) -> tuple[int, dict]:
        if self.ended or self.status is None or self.status["state"] != "active":
            state = self.status["state"] if self.status else "starting"
            return 409, {"refused": f"runtime is {state}; nothing changed", "status": 409}
        if self._waiting >= MAX_PENDING_WRITES:
            return 503, {"refused": "busy: too many changes waiting", "status": 503}
        self._waiting += 1
        try:
            async with self._write_lock:
                pause = MIN_WRITE_INTERVAL - (time.monotonic() - self._last_write)
                if pause > 0:
                    await asyncio.sleep(pause)
                request_id = next(self._ids)
                future = asyncio.get_running_loop().create_future()
                self._pending[request_id] = future
                self._send(kind + ((request_id, changes, client) if changes is not None else (request_id, client)))
                try:
                    result = await asyncio.wait_for(future, self.config.write_timeout + 2.0)
                except asyncio.TimeoutError:
                    self._pending.pop(request_id, None)
                    result = {"refused": "the runtime did not answer", "status": 503}
                self._last_write = time.monotonic()
        finally:
            self._waiting -= 1
        return (200 if "refused" not in result else int(result["status"])), result

    def _send(self, message: tuple) -> None:
        try:
            self.send(message)
        except OSError:
            self.end()

    def _record(self, client: str, what: str, result: dict) -> None:
        if "refused" in result:
            text, ok = f"{what}: refused: {result['refused']}", False
        elif "cycle" in result and "changes" in result:
            text = f"{what}: applied at cycle {result['cycle']}"
            ok = True
        else:
            text, ok = f"{what}: requested at cycle {result.get('cycle')}", True
        self.audit.append({"wall": time.time(), "client": client, "text": text, "ok": ok})
