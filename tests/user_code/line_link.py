"""A line-protocol link to a level transmitter and pump drive over TCP (``tank-line://HOST:PORT``).

The device answers one ASCII line per request::

    R\\n            -> V <raw input> ...\\n     (one integer per input channel, in the profile's order)
    W <raw> ...\\n  -> K\\n                      (one integer per output channel)
    anything wrong -> E <reason>\\n

Raw values are the channels' raw counts (the profile's scaling turns them into metres and volts).
"""

from __future__ import annotations

import socket
from dataclasses import dataclass

from rtctl.api import ConfigError, Status, Transport, TransportError, link_params, number, parse_url, quantity

SCHEME = "tank-line"


@dataclass(frozen=True, kw_only=True)
class Params:
    """Where the device is and how long a reply may take."""

    host: str = "127.0.0.1"
    port: int = number(7070, minimum=1, maximum=65535, doc="TCP port of the device")
    timeout: float = quantity("s", 0.05, minimum=1e-4, doc="longest wait for one reply")
    round_trip: float = quantity("s", 1e-4, minimum=0.0, doc="one request and its reply on this network")


class LineTransport(Transport):
    """Level and pump over a line protocol: one request and one reply per read and per write."""

    name = SCHEME

    def __init__(self, params: Params, input_names, output_names, host: str, port: int) -> None:
        super().__init__(input_names, output_names)
        self.params = params
        self.address = (host, port)
        self.sock = None
        self.buffer = bytearray(256)
        self.view = memoryview(self.buffer)

    def _open(self) -> None:
        try:
            self.sock = socket.create_connection(self.address, timeout=self.params.timeout)
        except OSError as exc:
            raise TransportError(f"{self.describe()}: cannot connect: {exc.strerror or exc}") from None
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)

    def _reply(self) -> int:
        """Bytes of one reply line in ``buffer`` (0: the device closed the connection)."""
        size = 0
        while True:
            got = self.sock.recv_into(self.view[size:])
            if not got:
                return 0
            size += got
            if self.buffer[size - 1] == 10 or size == len(self.buffer):
                return size

    def _exchange(self, request: bytes) -> tuple[Status, int]:
        try:
            self.sock.sendall(request)
            size = self._reply()
        except socket.timeout:
            return Status.TIMEOUT, 0
        except OSError:
            return Status.DISCONNECTED, 0
        if size == 0:
            return Status.DISCONNECTED, 0
        if self.buffer[0] == 69:        # "E": the device refused the request
            return Status.DEVICE_EXCEPTION, size
        return Status.OK, size

    def _read(self, t, raw_inputs):
        status, size = self._exchange(b"R\n")
        if status:
            return status
        fields = bytes(self.buffer[:size]).split()
        if fields[:1] != [b"V"] or len(fields) != len(raw_inputs) + 1:
            return Status.CRC_ERROR
        for i in range(len(raw_inputs)):
            raw_inputs[i] = float(fields[i + 1])
        return Status.OK

    def _write(self, t, raw_outputs):
        request = ("W " + " ".join(str(int(round(v))) for v in raw_outputs) + "\n").encode()
        status, size = self._exchange(request)
        if status:
            return status
        return Status.OK if self.buffer[0] == 75 else Status.CRC_ERROR

    def _close(self) -> None:
        if self.sock is not None:
            self.sock.close()
            self.sock = None

    def exchange_time(self) -> float:
        return 2.0 * self.params.round_trip

    def describe(self) -> str:
        return f"{SCHEME} {self.address[0]}:{self.address[1]}"


def make(url: str, profile) -> LineTransport:
    """Line-protocol link to a tank's level transmitter and pump drive (tank-line://HOST:PORT)."""
    # the profile names this transport by its entry point (tank-line) or as ./line_link.py:make: that name
    # is the URL's scheme and the key of its io.links section
    name, sep, rest = url.partition("://")
    parts = parse_url(f"{SCHEME}://{rest}" if sep else SCHEME, SCHEME)
    params = link_params(profile, name, Params, parts.query)
    if parts.path not in ("", "/"):
        raise ConfigError(f"io URL {url!r}: expected tank-line://HOST:PORT, found a path {parts.path!r}")
    return LineTransport(params, [c.name for c in profile.io.inputs], [c.name for c in profile.io.outputs],
                         parts.host or params.host, parts.port or params.port)
