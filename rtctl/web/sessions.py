"""The dashboard's per-page sessions: bounded, the idle oldest forgotten first, created at a bounded rate.

Each page load asks ``GET /api/session`` for a token of its own; every write
and the page's event stream carry it.  The table is bounded
(:data:`MAX_SESSIONS`).  When it is full, the session forgotten to make room is
the oldest in the first of these classes that has one:

1. never wrote and has no live page (a tab closed, or a flood of GETs);
2. wrote, but longer than :data:`WRITER_IDLE` ago, and has no live page;
3. never wrote, but its page is live.

A session whose page is live and which has written, or which has written in
the last :data:`WRITER_IDLE` seconds, is never forgotten: when only such
sessions are left, a new one is refused instead.  A session is bound to the
client address that asked for it, and each address may create sessions at
:data:`SESSION_RATE` a second after a burst of :data:`SESSION_BURST` (a
token bucket), so one client cannot churn the table.
"""

from __future__ import annotations

import secrets
import time
from collections import OrderedDict

#: sessions remembered at once
MAX_SESSIONS = 256
#: a session that wrote this recently is never forgotten, s
WRITER_IDLE = 600.0
#: sessions one client address may create in a burst, and then per second
SESSION_BURST = 10
SESSION_RATE = 1.0
#: client addresses whose creation rate is remembered (the least recent is dropped, its bucket full again)
MAX_ADDRESSES = 4096


class SessionRefused(Exception):
    """A new session was refused; ``status`` is the HTTP status, ``retry_after`` seconds to wait."""

    def __init__(self, status: int, reason: str, retry_after: float) -> None:
        super().__init__(reason)
        self.status = status
        self.reason = reason
        self.retry_after = retry_after


class _Session:
    __slots__ = ("address", "wrote_at", "pages")

    def __init__(self, address: str) -> None:
        self.address = address
        self.wrote_at: float | None = None
        self.pages = 0


class SessionTable:
    """The sessions of one dashboard.

    Parameters
    ----------
    capacity
        Sessions remembered at once.
    clock
        Monotonic seconds (a test may pass its own).
    """

    def __init__(self, capacity: int = MAX_SESSIONS, clock=time.monotonic) -> None:
        self.capacity = capacity
        self.clock = clock
        self._sessions: OrderedDict[str, _Session] = OrderedDict()
        self._buckets: OrderedDict[str, tuple[float, float]] = OrderedDict()   # address -> (tokens, at)
        self.evicted = 0

    def __len__(self) -> int:
        return len(self._sessions)

    def create(self, address: str) -> str:
        """A new session for a page at ``address``.

        Raises
        ------
        SessionRefused
            429 when the address creates sessions too fast, 503 when every
            remembered session belongs to a live writing page.
        """
        now = self.clock()
        tokens, at = self._buckets.pop(address, (float(SESSION_BURST), now))
        tokens = min(float(SESSION_BURST), tokens + (now - at) * SESSION_RATE)
        if tokens < 1.0:
            self._remember_bucket(address, tokens, now)
            wait = (1.0 - tokens) / SESSION_RATE
            raise SessionRefused(429, f"too many new sessions from {address}: at most {SESSION_BURST} at once "
                                      f"and {SESSION_RATE:g} a second; retry in {wait:.1f} s", wait)
        if len(self._sessions) >= self.capacity and not self._evict_one(now):
            self._remember_bucket(address, tokens, now)
            raise SessionRefused(503, f"all {self.capacity} sessions belong to pages that are live and "
                                      "writing; close one", 5.0)
        self._remember_bucket(address, tokens - 1.0, now)
        session = secrets.token_urlsafe(24)
        self._sessions[session] = _Session(address)
        return session

    def valid(self, session: str, address: str) -> bool:
        """True for a session this table remembers, used from the address it was created for."""
        entry = self._sessions.get(session) if session else None
        return entry is not None and entry.address == address

    def wrote(self, session: str) -> None:
        """The session's write passed every check: it is now a writing session."""
        entry = self._sessions.get(session)
        if entry is not None:
            entry.wrote_at = self.clock()

    def page_opened(self, session: str) -> None:
        """The session's page opened its event stream (it is live)."""
        entry = self._sessions.get(session)
        if entry is not None:
            entry.pages += 1

    def page_closed(self, session: str) -> None:
        entry = self._sessions.get(session)
        if entry is not None and entry.pages > 0:
            entry.pages -= 1

    def _evict_one(self, now: float) -> bool:
        """Forget the oldest session of the first non-empty class; False when none may go."""
        first: list[str | None] = [None, None, None]
        for session, entry in self._sessions.items():
            idle_writer = entry.wrote_at is not None and now - entry.wrote_at > WRITER_IDLE
            if entry.wrote_at is None and not entry.pages:
                first[0] = session
                break
            if idle_writer and not entry.pages and first[1] is None:
                first[1] = session
            elif entry.wrote_at is None and entry.pages and first[2] is None:
                first[2] = session
        victim = next((s for s in first if s is not None), None)
        if victim is None:
            return False
        del self._sessions[victim]
        self.evicted += 1
        return True

    def _remember_bucket(self, address: str, tokens: float, now: float) -> None:
        self._buckets[address] = (tokens, now)
        while len(self._buckets) > MAX_ADDRESSES:
            self._buckets.popitem(last=False)
