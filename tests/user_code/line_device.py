"""The device at the other end of :mod:`line_link`: a tank integrated in wall time, served on loopback TCP.

Started by the tests (``with LineDevice(Tank(Params())) as device: device.port``); it reads the level
in millimetres and takes the pump voltage in millivolts, as the user profile's scaling says.
"""

from __future__ import annotations

import socketserver
import threading
import time

from rtctl.api import integrate


class LineDevice:
    """A threaded TCP server on 127.0.0.1 (a free port) speaking the line protocol for one tank."""

    def __init__(self, plant, level: float = 0.1) -> None:
        self.plant = plant
        self.x = [level]
        self.u = [0.0]
        self.t = time.monotonic()
        self.lock = threading.Lock()
        self.requests = 0
        self.writes = 0
        device = self

        class Handler(socketserver.StreamRequestHandler):
            def handle(self) -> None:
                for line in self.rfile:
                    self.wfile.write(device.answer(line.split()))

        self.server = socketserver.ThreadingTCPServer(("127.0.0.1", 0), Handler, bind_and_activate=True)
        self.server.daemon_threads = True
        self.port = self.server.server_address[1]
        self.thread = threading.Thread(target=self.server.serve_forever, name="line-device", daemon=True)

    def answer(self, fields: list[bytes]) -> bytes:
        with self.lock:
            now = time.monotonic()
            self.x = integrate(self.plant, 0.0, self.x, self.u, now - self.t, 1e-3)
            self.t = now
            self.requests += 1
            if fields == [b"R"]:
                return f"V {round(self.x[0] * 1000.0)}\n".encode()
            if len(fields) == 2 and fields[0] == b"W" and fields[1].lstrip(b"-").isdigit():
                self.u = [int(fields[1]) / 1000.0]
                self.writes += 1
                return b"K\n"
            return b"E unknown request\n"

    @property
    def level(self) -> float:
        with self.lock:
            return self.x[0]

    def __enter__(self) -> "LineDevice":
        self.thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self.server.shutdown()
        self.server.server_close()
        self.thread.join(timeout=5)
