"""The run's event list: faults, overruns, I/O holds, link loss and recovery,
online changes, stops and refusals, with alarms an operator must acknowledge.

One set of rules for the dashboard (which keeps it in the web process for the
whole run) and the log (:mod:`rtctl.log.events`).  The dashboard's list is
kept (:data:`MAX_EVENTS`, the oldest acknowledged first to go), read from the status updates the runtime sends
(:meth:`EventList.observe`: the state, the fault, the counters) and from the
dashboard's own changes and refusals (:meth:`EventList.add`).  Each event has
an id, wall time, cycle, scan time, kind, severity and text.  An *alarm*
(a fault, watchdog overruns, held I/O, a link lost) stays unacknowledged until
an operator acknowledges it by id; the acknowledge names who and when, and is
itself an event.  Every event is also said to the runtime, which writes it to
its stderr and the ``rtctl.web`` logger (see :mod:`rtctl.web.dashboard`).
"""

from __future__ import annotations

import itertools
import time
from collections import deque

#: events kept for the run (the oldest acknowledged or informational ones go first)
MAX_EVENTS = 2000
#: events sent with a page's first load and with an update that changed the list
EVENTS_SHOWN = 100
#: I/O quiet this long after bad cycles counts as the link recovered, s of scan time
RECOVERY = 0.5


class EventList:
    """The events and alarms of one run."""

    def __init__(self) -> None:
        self.events: deque[dict] = deque()
        self.version = 0
        self._ids = itertools.count(1)
        self._last: dict | None = None
        self._io_bad_since: float | None = None
        self._io_bad_at = 0.0
        self._overruns_from = 0

    def add(self, kind: str, text: str, status: dict | None, alarm: bool = False) -> dict:
        """Record one event at the cycle of ``status`` (the latest known); an alarm needs acknowledge."""
        event = {"id": next(self._ids), "wall": time.time(), "cycle": status["cycle"] if status else None,
                 "t": status["t"] if status else None, "kind": kind, "severity": "alarm" if alarm else "info",
                 "text": text, "acked": None}
        self.events.append(event)
        while len(self.events) > MAX_EVENTS:
            done = next((e for e in self.events if e["severity"] == "info" or e["acked"]), self.events[0])
            self.events.remove(done)
        self.version += 1
        return event

    def observe(self, status: dict) -> list[dict]:
        """The events a new status shows against the last one (a state change, counters that rose)."""
        last, self._last = self._last, status
        if last is None:
            return []
        new = []
        if status["state"] != last["state"]:
            if status["state"] == "fault":
                new.append(self.add("fault", f"fault: {status['fault']}", status, alarm=True))
            elif status["state"] == "stopped":
                new.append(self.add("stop", f"stopped: {status['stop']}", status))
            else:
                new.append(self.add("state", f"state {last['state']} -> {status['state']}", status))
        now, before = status["counters"], last["counters"]
        overruns = now["overruns"] - before["overruns"]
        if overruns > 0:
            # one alarm while it is unacknowledged, its count kept up to date (not one per update)
            open_alarm = self._open("overrun")
            if open_alarm is None:
                self._overruns_from = before["overruns"]
                open_alarm = self.add("overrun", "", status, alarm=True)
                new.append(open_alarm)
            else:
                self.version += 1
            open_alarm["text"] = (f"{now['overruns'] - self._overruns_from} watchdog overrun(s) since cycle "
                                  f"{open_alarm['cycle']}, the last at cycle {status['cycle']} "
                                  f"({now['overruns_runtime']} the runtime's, {now['overruns_host']} host stalls "
                                  "in the run)")
        bad = now["io_bad_cycles"] - before["io_bad_cycles"]
        held = now["safe_cycles"] - before["safe_cycles"]
        if bad > 0:
            self._io_bad_at = status["t"]
            if self._io_bad_since is None:
                self._io_bad_since = status["t"]
                new.append(self.add("link-lost", f"I/O link lost: {bad} bad I/O cycle(s), outputs held"
                                    + (f", {held} at the safe outputs" if held > 0 else ""), status, alarm=True))
        elif self._io_bad_since is not None and status["t"] - self._io_bad_at >= RECOVERY:
            lasted = self._io_bad_at - self._io_bad_since
            self._io_bad_since = None
            new.append(self.add("link-recovered", f"I/O link recovered ({now['io_bad_cycles']} bad I/O cycles "
                                                  f"so far; the last hold lasted {lasted:.3f} s)", status))
        return new

    def _open(self, kind: str) -> dict | None:
        """The unacknowledged alarm of ``kind``, if any."""
        return next((e for e in reversed(self.events) if e["kind"] == kind and not e["acked"]), None)

    def acknowledge(self, event_id: int, client: str, status: dict | None) -> tuple[dict | None, str | None]:
        """(the acknowledged alarm, None), or (None, why not)."""
        event = next((e for e in self.events if e["id"] == event_id), None)
        if event is None or event["severity"] != "alarm":
            return None, f"no alarm {event_id}"
        if event["acked"]:
            return None, f"alarm {event_id} was acknowledged by {event['acked']['by']} already"
        event["acked"] = {"by": client, "wall": time.time()}
        self.add("ack", f"alarm {event_id} ({event['text']}) acknowledged by {client}", status)
        return event, None

    def shown(self) -> list[dict]:
        """The latest events, and every alarm not yet acknowledged."""
        latest = list(self.events)[-EVENTS_SHOWN:]
        first = latest[0]["id"] if latest else 0
        return [e for e in self.events if e["id"] < first and e["severity"] == "alarm" and not e["acked"]] + latest
