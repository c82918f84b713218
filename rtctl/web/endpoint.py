"""The dashboard's process: uvicorn serving :func:`rtctl.web.app.build_app`, fed by the runtime.

``python -m rtctl.web.endpoint FD``: FD is a connected socket to the runtime's
bridge (:class:`rtctl.web.dashboard.WebDashboard`); the set-up comes first on
it, then the messages :mod:`rtctl.web.hub` describes.  The process binds the
listening socket itself (port 0 picks a free one), answers ``("ready", port)``
or ``("error", reason)``, and serves until the runtime sends ``("stop",)`` or
the pipe closes.  After the run's end it keeps serving the final state and
the whole history, read-only, for ``web.linger`` seconds (at least
:data:`END_GRACE`), so a page reloaded then shows how the run ended, and
sends the final count of its answers as it ends; a pipe
that closes without ``stop`` (the runtime killed) is said to every page as
"runtime gone".  Ctrl-C on the terminal is the runtime's: this process
ignores SIGINT and ends when the runtime ends.
"""

from __future__ import annotations

import asyncio
import contextlib
import signal
import socket
from multiprocessing.connection import Connection

import uvicorn

from rtctl.scan.child_process import child_setup
from rtctl.web.app import build_app
from rtctl.web.hub import Hub
from rtctl.web.security import AccessPolicy

#: the web process runs at this lower CPU priority, as the HMI server does
NICENESS = 10
#: after the run's end, the shortest time pages get to receive the final status, s
END_GRACE = 0.5
GONE = "the runtime ended without its final status (killed?): these are its last values"


class _Server(uvicorn.Server):
    @contextlib.contextmanager
    def capture_signals(self):
        """Leave signals alone: the runtime decides when this process ends."""
        yield


def listen(bind: str, port: int) -> socket.socket:
    """A listening TCP socket on ``bind:port`` (IPv6 when the address has a colon)."""
    family = socket.AF_INET6 if ":" in bind else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((bind.strip("[]"), port))
        sock.listen(64)
    except OSError:
        sock.close()
        raise
    return sock


async def _serve(setup: dict, conn: Connection, sock: socket.socket) -> None:
    config = setup["config"]
    port = sock.getsockname()[1]
    hub = Hub(setup, conn.send)
    policy = AccessPolicy(config.bind, port, setup["token"], config.read_only, config.hosts)
    server = _Server(uvicorn.Config(build_app(hub, policy), log_level="warning", access_log=False,
                                    lifespan="off", timeout_graceful_shutdown=1, ws="none"))
    loop = asyncio.get_running_loop()

    def shut_down(gone: str | None = None) -> None:
        hub.end(gone)
        loop.call_later(max(END_GRACE, config.linger), setattr, server, "should_exit", True)

    def on_readable() -> None:
        try:
            while conn.poll(0):
                message = conn.recv()
                hub.on_message(message)
                if message[0] == "stop":
                    loop.remove_reader(conn.fileno())
                    shut_down()
                    return
        except (EOFError, OSError):
            loop.remove_reader(conn.fileno())
            shut_down(GONE)

    loop.add_reader(conn.fileno(), on_readable)
    conn.send(("ready", port))
    await server.serve(sockets=[sock])
    hub.send_answers()          # the last count, the linger's answers included


def main(argv: list[str]) -> int:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    opened = child_setup(argv, NICENESS)
    if opened is None:
        return 1
    conn, setup = opened
    config = setup["config"]
    try:
        sock = listen(config.bind, config.port)
    except OSError as exc:
        conn.send(("error", f"cannot listen on {config.bind}:{config.port}: {exc.strerror or exc}"))
        return 1
    asyncio.run(_serve(setup, conn, sock))
    return 0


if __name__ == "__main__":
    import sys

    raise SystemExit(main(sys.argv))
