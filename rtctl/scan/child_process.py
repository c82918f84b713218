"""A housekeeper's own process: ``python -m MODULE FD`` on one end of a socket pair.

The HMI server and the web dashboard serve their clients from a process of
their own, so that no client's request can hold the scan's interpreter lock;
the housekeeper in the runtime (its bridge thread) talks to it through a
:class:`multiprocessing.connection.Connection` over a socket pair.  The child
reads its set-up message first and answers ``("ready", payload)`` once it
serves, or ``("error", reason)``.
"""

from __future__ import annotations

import os
import socket
import struct
import subprocess
import sys
import threading
from multiprocessing.connection import Connection
from typing import Any

from rtctl.errors import ConfigError, TransportError

#: s a child may take from its start to its "ready" answer
STARTUP_TIMEOUT = 30.0


class ChildProcess:
    """One child endpoint process and the runtime's end of its socket pair.

    Parameters
    ----------
    module
        Module run as ``python -m MODULE FD`` (FD: the child's end of the pair).
    what
        What it is, for messages ("hmi server", "web dashboard").
    send_timeout
        s a send may block before it fails (a child that stopped reading);
        None: no limit.
    startup_timeout
        s the child may take from its start to its "ready" answer (longer for
        a child that starts children of its own).
    """

    def __init__(self, module: str, what: str, send_timeout: float | None = None,
                 startup_timeout: float = STARTUP_TIMEOUT) -> None:
        self.module = module
        self.what = what
        self.send_timeout = send_timeout
        self.startup_timeout = startup_timeout
        self.process: subprocess.Popen | None = None
        self.conn: Connection | None = None
        #: one kill at a time: the run's stop and an operator's (or a test's) kill may come together
        self._killing = threading.Lock()

    @property
    def running(self) -> bool:
        """True from :meth:`start` until :meth:`kill`."""
        return self.process is not None

    def start(self, setup: Any, where: str, pass_fds: tuple[int, ...] = ()) -> Any:
        """Start the child, send it ``setup``, wait for its ready answer; return the answer's payload.

        A child that does not answer within ``startup_timeout``, exits, or answers
        an error is killed, and the reason raised as a TransportError prefixed
        by ``where``; one that answers ``("failed", "config" | "transport",
        text)`` (the housekeeping process, whose own start-up checks failed) is
        killed and ``text`` raised as that ConfigError or TransportError.
        ``pass_fds`` are more descriptors the child inherits (shared memory).
        """
        ours, theirs = socket.socketpair()
        if self.send_timeout is not None:
            ours.setsockopt(socket.SOL_SOCKET, socket.SO_SNDTIMEO, struct.pack("ll", int(self.send_timeout), 0))
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
        self.process = subprocess.Popen([sys.executable, "-m", self.module, str(theirs.fileno())],
                                        pass_fds=(theirs.fileno(), *pass_fds), env=env, stdin=subprocess.DEVNULL)
        theirs.close()
        self.conn = Connection(ours.detach())
        message = ("error", f"{self.what} did not start within {self.startup_timeout:g} s")
        try:
            self.conn.send(setup)
            if self.conn.poll(self.startup_timeout):
                message = self.conn.recv()
        except (EOFError, OSError):
            message = ("error", f"{self.what} process exited at start-up")
        if message[0] == "failed":
            self.kill()
            raise (ConfigError if message[1] == "config" else TransportError)(message[2])
        if message[0] != "ready":
            self.kill()
            raise TransportError(f"{where}: {message[1]}")
        return message[1]

    def finish(self, wait: float = 5.0) -> None:
        """Give a child that was asked to stop ``wait`` s to exit, then :meth:`kill` it (idempotent)."""
        process = self.process  # one read: a kill from another thread may clear it meanwhile
        if process is not None:
            try:
                process.wait(wait)
            except subprocess.TimeoutExpired:
                pass
        self.kill()

    def kill(self) -> None:
        """Terminate the child (SIGKILL if it does not end in 2 s: a stopped or hung one), close the pair.

        Idempotent and safe from two threads at once (the second waits, then finds nothing left to do).
        """
        with self._killing:
            if self.process is not None:
                if self.process.poll() is None:
                    self.process.terminate()
                    try:
                        self.process.wait(2.0)
                    except subprocess.TimeoutExpired:
                        self.process.kill()
                        self.process.wait(5.0)
                self.process = None
            if self.conn is not None:
                self.conn.close()
                self.conn = None


def child_setup(argv: list[str], niceness: int) -> tuple[Connection, Any] | None:
    """The child's side of :meth:`ChildProcess.start`: ``(connection, set-up message)``.

    Lowers the child's CPU priority to ``niceness`` (so that on a busy host the
    scheduler prefers the scan even when it is not SCHED_FIFO; the same for an
    endpoint started by the housekeeping process, itself niced, as by the
    scan's), opens the socket whose descriptor is ``argv[1]`` and reads the
    set-up; None when the runtime closed its end first.
    """
    try:
        os.nice(max(0, niceness - os.getpriority(os.PRIO_PROCESS, 0)))
    except OSError:
        pass
    conn = Connection(int(argv[1]))
    try:
        return conn, conn.recv()
    except EOFError:
        return None
