"""A socketcand-protocol server on 127.0.0.1, bridging TCP clients to a python-can virtual bus.

socketcand (github.com/linux-can/socketcand) exposes a SocketCAN bus over TCP
with an ASCII protocol; python-can's ``socketcand`` interface is its client.
This server implements the part that client uses, in raw mode::

    server: < hi >                 client: < open can0 >
    server: < ok >                 client: < rawmode >
    server: < ok >
    client: < echo >                                    server: < echo >   (liveness, as socketcand)
    client: < send 201 4 f 0 10 27 >                  (id hex, dlc, bytes hex)
    server: < frame 181 1700000000.000123 2700E8030000 >   (id, s.us, data hex)

so the controller process reaches, over loopback TCP only (no vcan, no
multicast), a CAN bus that lives inside the emulator process as a python-can
``virtual`` channel, where :class:`rtctl_hil.cia402_drive.Cia402Drive` sits.  Each
client gets its own bridge node on that channel for as long as it is
connected, served by one thread: the client's frames go onto the bus, the
drive is serviced at once in that thread (``service``, the drive's receive
handler), and what the bus then carries goes back to the client, so a SYNC's
TPDOs return without a thread hand-off.  Frames nobody asked for
(heartbeats) go out within :data:`POLL` s.

Fault injection: a planned disconnect closes the listener and every client
connection, and listens again when the link is to come back.
"""

from __future__ import annotations

import select
import socket
import threading
import time
from collections.abc import Callable

import can

from rtctl_hil.emulator import PlantEmulator

#: longest wait before frames the client did not ask for are passed on, s
POLL = 0.005


def format_frame(message: can.Message) -> bytes:
    """One received frame in socketcand's ``< frame ID SECONDS.MICROS DATA >`` form."""
    cob = f"{message.arbitration_id:08X}" if message.is_extended_id else f"{message.arbitration_id:03X}"
    return f"< frame {cob} {time.time():.6f} {bytes(message.data).hex().upper()} >".encode("ascii")


def parse_send(command: str) -> can.Message | None:
    """``send ID DLC B0 B1 ...`` (without the angle brackets) -> a message; None if malformed."""
    parts = command.split()
    if len(parts) < 3 or parts[0] != "send":
        return None
    try:
        cob, dlc = int(parts[1], 16), int(parts[2], 16)
        data = bytes(int(b, 16) for b in parts[3:3 + dlc])
    except ValueError:
        return None
    if len(data) != dlc or dlc > 8:
        return None
    return can.Message(arbitration_id=cob, data=data, is_extended_id=len(parts[1]) != 3)


def _commands(buffer: bytearray):
    """Pop every complete ``< ... >`` command off ``buffer``."""
    while b">" in buffer:
        end = buffer.index(b">")
        start = buffer.find(b"<")
        command = buffer[start + 1:end].decode("ascii", "replace").strip() if 0 <= start < end else ""
        del buffer[:end + 1]
        yield command


class _Session:
    """One connected client: handshake, then its frames onto the bus and the bus's frames back."""

    def __init__(self, connection: socket.socket, bus_name: str, channel: str, on_close: Callable,
                 service: Callable[[], None], frame_with_ok: bool = False) -> None:
        self.connection = connection
        self.frame_with_ok = frame_with_ok
        self.bus_name = bus_name
        self.channel = channel
        self.on_close = on_close
        self.service = service
        self.bus: can.BusABC | None = None
        self.closed = False
        self.frames_in = 0
        self.frames_out = 0
        #: frames go to the client only after its first send, so none runs into the handshake's
        #: "< ok >" (python-can's client compares that reply byte for byte), unless ``frame_with_ok``
        #: asks for a busy bus's first frame in the same segment as the last "< ok >"
        self.started = False
        self._thread = threading.Thread(target=self._run, name="socketcand-session", daemon=True)
        self._thread.start()

    def _expect(self, buffer: bytearray, word: str) -> str | None:
        """Read one command; None when the client went away or sent something else."""
        while b">" not in buffer:
            data = self.connection.recv(4096)
            if not data:
                return None
            buffer += data
        command = next(_commands(buffer))
        return command if command.split(" ", 1)[0] == word else None

    def _run(self) -> None:
        connection = self.connection
        connection.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        buffer = bytearray()
        try:
            connection.sendall(b"< hi >")
            opened = self._expect(buffer, "open")
            if opened is None or opened.split()[-1] != self.bus_name:
                connection.sendall(b"< error could not open bus >")
                return
            connection.sendall(b"< ok >")
            if self._expect(buffer, "rawmode") is None:
                return
            self.bus = can.Bus(interface="virtual", channel=self.channel)
            if self.frame_with_ok:   # a busy bus: the first frame shares the segment with the "< ok >"
                connection.sendall(b"< ok >" + format_frame(can.Message(arbitration_id=0x7E5, data=b"\x00",
                                                                        is_extended_id=False)))
                self.started = True
            else:
                connection.sendall(b"< ok >")
            self._serve(buffer)
        except (OSError, can.CanError):
            pass
        finally:
            self.close()

    def _serve(self, buffer: bytearray) -> None:
        connection, bus, service = self.connection, self.bus, self.service
        while not self.closed:
            if select.select((connection,), (), (), POLL)[0]:
                data = connection.recv(4096)
                if not data:
                    return
                buffer += data
                sent = False
                for command in _commands(buffer):
                    if command == "echo":   # socketcand's liveness check, answered in every mode
                        connection.sendall(b"< echo >")
                        continue
                    message = parse_send(command)
                    if message is not None:
                        bus.send(message)
                        self.frames_in += 1
                        sent = True
                if sent:
                    self.started = True
                    service()
            if self.started:
                while (message := bus.recv(0.0)) is not None:
                    connection.sendall(format_frame(message))
                    self.frames_out += 1
            else:
                while bus.recv(0.0) is not None:
                    pass

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        try:
            self.connection.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass
        self.connection.close()
        if threading.current_thread() is not self._thread:
            self._thread.join(timeout=1.0)
        if self.bus is not None:
            bus, self.bus = self.bus, None
            bus.shutdown()
        self.on_close(self)


class SocketcandServer:
    """Listens on ``host:port`` (loopback) and bridges clients to the virtual ``channel``.

    ``service`` is called after each batch of client frames went onto the bus
    (the drive's receive handler).
    """

    def __init__(self, emulator: PlantEmulator, host: str, port: int, bus_name: str, channel: str,
                 service: Callable[[], None] = lambda: None) -> None:
        if not host.startswith("127.") and host not in ("::1", "localhost"):
            raise ValueError(f"the socketcand emulator serves loopback only, not {host!r}")
        self.emulator = emulator
        self.service = service
        self.host, self.port = host, port
        self.bus_name = bus_name
        self.channel = channel
        self.sessions: list[_Session] = []
        self.connections = 0
        #: sessions opened from now on send a frame in the same segment as the last "< ok >"
        self.frame_with_ok = False
        self._lock = threading.Lock()
        self._listener: socket.socket | None = None
        self._running = True
        self._listen()
        self._thread = threading.Thread(target=self._run, name="socketcand-server", daemon=True)
        self._thread.start()

    def _listen(self) -> None:
        listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        listener.bind((self.host, self.port))
        listener.listen(4)
        listener.settimeout(0.02)
        self.port = listener.getsockname()[1]
        self._listener = listener

    def url(self) -> str:
        return f"can://socketcand/{self.host}:{self.port}/{self.bus_name}"

    def _run(self) -> None:
        faults = self.emulator.faults
        while self._running:
            down = faults.link_down(self.emulator.now())
            if down and self._listener is not None:
                self._listener.close()
                self._listener = None
                for session in list(self.sessions):
                    session.close()
                faults.report_link(True)
            elif not down and self._listener is None:
                self._listen()
                faults.report_link(False)
            if self._listener is None:
                time.sleep(0.01)
                continue
            try:
                connection, _ = self._listener.accept()
            except (socket.timeout, OSError):
                continue
            connection.settimeout(None)
            self.connections += 1
            with self._lock:
                self.sessions.append(_Session(connection, self.bus_name, self.channel, self._forget,
                                              self.service, self.frame_with_ok))

    def _forget(self, session: _Session) -> None:
        with self._lock:
            if session in self.sessions:
                self.sessions.remove(session)

    def stop(self) -> None:
        self._running = False
        self._thread.join(timeout=1.0)
        if self._listener is not None:
            self._listener.close()
        for session in list(self.sessions):
            session.close()
