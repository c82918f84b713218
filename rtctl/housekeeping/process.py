"""``python -m rtctl.housekeeping.process FD``: the housekeeping process of one ``rtctl run``.

It hosts what the scan process no longer runs: the data logger (``--log``),
the live status line, the HMI server's bridge and the web dashboard's bridge
(their endpoint processes are its children), and the retain writer of online
changes.  It reads the scan's rows through a :class:`~rtctl.housekeeping.mirror.Mirror`
of the executor, so each housekeeper runs as it would beside the executor.

Its life: the set-up message (the profile, the run's options, the shared
memory's descriptors and the names of the columns), the housekeepers started,
``("ready", None)``; then, every :data:`POLL_S`, a heartbeat, the new rows
and the requests; until the scan says "finished" (the housekeepers stop: the
log's end marker, the dashboard's linger) or the scan process is gone (its
parent id changes: SIGKILL, a crash; the rows in the ring are drained and the
log's end marker says ``lost``); last, ``("figures", {...})``: what
``rtctl run`` prints.  Niced by :data:`NICENESS`, never SCHED_FIFO; Ctrl-C and
SIGTERM are the runtime's (it stops the run, and this process follows).
"""

from __future__ import annotations

import os
import signal
import sys
import time

from rtctl.errors import ConfigError, RtctlError
from rtctl.housekeeping.mirror import Mirror
from rtctl.scan.child_process import child_setup

#: CPU niceness of the housekeeping process (the endpoints' own)
NICENESS = 10
#: s between two looks at the ring
POLL_S = 0.002


def _say(line: str) -> None:
    sys.stderr.write(line + "\n")
    sys.stderr.flush()


def build_housekeepers(profile, options: dict) -> list:
    """The data logger (``log``), the profile's HMI server (``hmi``) and its web dashboard, in that order.

    The HMI server runs with real-time runs only (``rtctl run`` says so in
    ``options["hmi"]``): on the simulated clock scan time runs many times faster
    than an operator's, and the run ends before a client could connect.
    """
    controller = options["controller"]
    keepers = []
    if options.get("log"):
        from rtctl.log.recorder import Recorder

        keepers.append(Recorder.for_profile(options["log"], profile, controller=controller))
    if options.get("hmi") and profile.hmi is not None:
        from rtctl.hmi.server import HmiServer

        keepers.append(HmiServer(profile.hmi, where=profile.path, controller=controller,
                                 announce=lambda line: print(line, flush=True)))
    if profile.web is not None:
        from rtctl.web.dashboard import WebDashboard

        keepers.append(WebDashboard(profile.web, profile, controller, audit=sys.stderr))
    return keepers


class Host:
    """The housekeepers of one run around the mirror (start, the loop, stop, the figures)."""

    def __init__(self, setup: dict) -> None:
        self.mirror = Mirror(setup)
        self.profile, self.options = setup["profile"], setup["options"]
        self.keepers: list = []
        self.status = None
        self.retain = None

    def start(self) -> None:
        from rtctl.log.status import LiveStatus, StatusFigures
        from rtctl.retain.store import RetainStore

        mirror = self.mirror
        keepers = build_housekeepers(self.profile, self.options)
        mirror.housekeepers = tuple(keepers)
        started = []
        try:
            for keeper in keepers:
                keeper.start(mirror)
                started.append(keeper)
            if self.options.get("retain"):
                self.retain = RetainStore(self.profile, self.options["controller"], mirror.program, say=_say)
                self.retain.attach(mirror)
            if self.options.get("status"):
                figures = StatusFigures(self.profile.status, self.profile, mirror.image, mirror.program)
                self.status = LiveStatus(mirror, mirror.program, sys.stderr, figures=figures)
                self.status.start()
        except BaseException:
            for keeper in reversed(started):
                keeper.stop()
            raise
        self.keepers = keepers

    def run(self, parent: int) -> None:
        """Until the scan finishes or its process is gone (``rtctl doctor``'s probe first asks it to stop)."""
        mirror = self.mirror
        if self.options.get("probe"):
            mirror.request_stop("rtctl doctor: housekeeping probe")
        while not mirror.finished:
            mirror.beat()
            if not mirror.pump():
                if os.getppid() != parent:
                    mirror.runtime_gone()
                    break
                time.sleep(POLL_S)

    def stop(self) -> dict:
        """Stop the status line and the housekeepers (the log's end marker, the endpoints); the figures."""
        if self.status is not None:
            self.status.stop()
        for keeper in self.keepers:
            keeper.stop()
        figures: dict = {}
        for keeper in self.keepers:
            if hasattr(keeper, "dropped"):
                figures["log"] = {"rows": keeper.rows, "dropped": keeper.dropped, "path": keeper.path}
            if hasattr(keeper, "figures"):
                figures["hmi"] = keeper.figures()
            if hasattr(keeper, "answers"):
                figures["web"] = keeper.answers()
        if self.retain is not None:
            figures["retain"] = self.retain.figures()
        return figures


def _leave_realtime() -> None:
    """Never SCHED_FIFO: an inherited real-time policy goes back to SCHED_OTHER."""
    try:
        if os.sched_getscheduler(0) != os.SCHED_OTHER:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    except (OSError, AttributeError):
        pass


def main(argv: list[str]) -> int:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    parent = os.getppid()
    _leave_realtime()
    opened = child_setup(argv, NICENESS)
    if opened is None:
        return 1
    conn, setup = opened
    host = Host(setup)
    try:
        host.start()
    except RtctlError as exc:
        try:
            conn.send(("failed", "config" if isinstance(exc, ConfigError) else "transport", str(exc)))
        except OSError:
            pass    # the scan process is gone
        return 1
    conn.send(("ready", None))
    host.run(parent)
    figures = host.stop()
    try:
        conn.send(("figures", figures))
    except OSError:
        pass        # the scan process is gone
    host.mirror.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
