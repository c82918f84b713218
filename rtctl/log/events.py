"""The run's events in its ``--log`` file: faults, stops, overruns, I/O holds and recoveries, online
changes, refusals and acknowledges -- with or without the dashboard.

The recorder watches the executor with the dashboard's own rules
(:class:`rtctl.log.event_list.EventList`: a state change, counters that rose) after
each flush and once more at the stop, so an event carries the cycle and scan
time at which the recorder saw it (within ``log.flush`` of when it happened).
Housekeepers that see what the scan cannot -- the HMI server's and the
dashboard's bridges: changes applied, refusals, an operator's acknowledge --
list ``event_sinks``; the recorder adds :meth:`RunEvents.note` to them at start.

In a CSV log each event is one comment line among the rows, written with the
rows of the flush that saw it::

    # event {"cycle": 1234, "kind": "fault", "severity": "alarm", "t": 1.234, "text": "fault: ...", "wall": 1.8e9}

(``t`` scan time, s; ``wall`` Unix time, s; ``cycle`` the scan's cycle number).
A reader that skips ``#`` lines reads the same rows as before; a line cut by
SIGKILL is the partial last line the reader drops and says.  Events after the
end marker (an acknowledge while the dashboard lingers) are appended after it.
An ``.rlog`` file cannot hold text between its records: its events go, as the
same lines, to the sidecar ``FILE.events``, which the header names
(``"events_file"``).
"""

from __future__ import annotations

import json
import math
import os
import re
import threading
import time
from typing import Any

from rtctl.log.event_list import EventList
from rtctl.log.logsafe import printable

#: the prefix of an event line
PREFIX = "# event "
#: events ``rtctl report`` prints: the first and the last (the rest counted)
REPORT_FIRST, REPORT_LAST = 20, 80
_ACK = re.compile(r"alarm \d+ \((?P<alarm>.*)\) acknowledged by (?P<by>\S+)$")
#: the executor's counters the event rules compare
COUNTERS = ("cycles", "overruns", "overruns_runtime", "overruns_host", "missed_slots", "io_bad_cycles",
            "safe_cycles")


def executor_status(executor) -> dict[str, Any]:
    """State, fault, stop reason, cycle, scan time (s), wall time (s) and counters of a running executor."""
    stats = executor.stats
    return {"state": executor.state.value, "fault": executor.fault_reason, "stop": executor.stop_reason,
            "cycle": executor.cycle, "t": executor.t, "wall": time.time(),
            "counters": {name: getattr(stats, name) for name in COUNTERS}}


def sidecar(path: str) -> str:
    """The events file beside an ``.rlog`` log."""
    return path + ".events"


def event_line(event: dict[str, Any]) -> str:
    """One event as its log line (newline included)."""
    kept = {key: event.get(key) for key in ("cycle", "t", "wall", "kind", "severity", "text")}
    return PREFIX + json.dumps(kept, sort_keys=True) + "\n"


def parse_events(lines, first_line: int = 1) -> tuple[list[dict], list[str]]:
    """(events, problems) of the event lines among ``lines`` (numbered from ``first_line``); others are skipped."""
    events, problems = [], []
    for number, line in enumerate(lines, start=first_line):
        if not line.startswith(PREFIX):
            continue
        try:
            event = json.loads(line[len(PREFIX):])
            if not isinstance(event, dict) or not isinstance(event.get("text"), str):
                raise ValueError
        except (ValueError, RecursionError):
            problems.append(f"event at line {number} is not readable; dropped")
            continue
        events.append({"text": event["text"], "kind": str(event.get("kind")),
                       "severity": "alarm" if event.get("severity") == "alarm" else "info",
                       "cycle": event["cycle"] if type(event.get("cycle")) is int else None,
                       "t": _finite(event.get("t")), "wall": _finite(event.get("wall"))})
    return events, problems


def _finite(value) -> float | None:
    """A JSON number as a finite float, else None (a damaged line's ``true``, ``1e999``, text)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    try:
        value = float(value)
    except OverflowError:
        return None
    return value if math.isfinite(value) else None


def report_lines(events: list[dict]) -> list[str]:
    """The event list as ``rtctl report`` prints it: a count, then one line each (scan time, cycle, wall
    time UTC, text), an alarm marked with who acknowledged it and when (or that nobody did)."""
    acks = {}
    for event in events:
        match = _ACK.match(str(event.get("text", ""))) if event.get("kind") == "ack" else None
        if match:
            acks.setdefault(match["alarm"], []).append((match["by"], event.get("wall")))
    alarms = [e for e in events if e.get("severity") == "alarm"]
    acked = 0
    lines = []
    for event in events:
        line = f"  {_when(event)}  {event['text']}"
        if event.get("severity") == "alarm":
            answered = acks.get(event["text"])
            if answered:
                by, wall = answered.pop(0)
                acked += 1
                line += f"  [alarm, acknowledged by {by} at {_clock(wall)}]"
            else:
                line += "  [alarm, not acknowledged]"
        lines.append(printable(line))
    if len(lines) > REPORT_FIRST + REPORT_LAST:
        lines[REPORT_FIRST:-REPORT_LAST] = [f"  ... {len(lines) - REPORT_FIRST - REPORT_LAST} events not shown ..."]
    head = f"events: {len(events)} ({len(alarms)} alarms, {acked} acknowledged)" if events else "events: none logged"
    return [head] + lines


def _when(event: dict) -> str:
    t, cycle = event.get("t"), event.get("cycle")
    scan = f"t={t:.6f} s" if t is not None else "t=?"
    return f"{scan}  cycle {cycle if cycle is not None else '?'}  {_clock(event.get('wall'))}"


def _clock(wall) -> str:
    """Unix time, s, as UTC wall-clock time."""
    if wall is None or not 0 <= wall < 1e11:
        return "?"
    return time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime(wall)) + f".{int(wall * 1000) % 1000:03d} UTC"


class RunEvents:
    """The events of one run as the recorder writes them (the rules of :class:`EventList`)."""

    def __init__(self) -> None:
        self.list = EventList()
        self._lock = threading.Lock()
        self._waiting: list[dict] = []
        self._executor = None
        self._late_path: str | None = None

    def start(self, executor) -> None:
        """Watch ``executor`` (its first status is the baseline) and take the events its housekeepers see."""
        self._executor = executor
        self.list.observe(executor_status(executor))
        for keeper in executor.housekeepers:
            sinks = getattr(keeper, "event_sinks", None)
            if sinks is not None:
                sinks.append(self.note)

    def observe(self) -> None:
        """Compare the executor's status with the last one seen (off the scan thread)."""
        with self._lock:
            self._waiting += self.list.observe(executor_status(self._executor))

    def note(self, kind: str, text: str, alarm: bool = False) -> None:
        """One event from another housekeeper, at the executor's present cycle (any thread)."""
        with self._lock:
            event = self.list.add(kind, text, executor_status(self._executor), alarm=alarm)
            if self._late_path is None:
                self._waiting.append(event)
                return
        try:
            with open(self._late_path, "a", encoding="utf-8") as file:
                file.write(event_line(event))
        except OSError:
            pass        # the log's directory went away after the run; the event is still on stderr

    def take(self) -> str:
        """The lines of the events seen since the last call."""
        with self._lock:
            waiting, self._waiting = self._waiting, []
        return "".join(event_line(e) for e in waiting)

    def closed(self, path: str) -> None:
        """The log is closed: later events are appended to ``path`` one by one."""
        with self._lock:
            self._late_path = os.fspath(path)
