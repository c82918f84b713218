"""The emulated drive as a Modbus TCP slave: one thread, ``selectors``, MBAP framing around :mod:`rtctl_hil.pdu_server`.

The wire (Modbus Messaging on TCP/IP v1.0b): every request is a 7-byte MBAP
header (transaction id, protocol id 0, length = 1 + the PDU's bytes, unit
id) and its PDU; the reply echoes the transaction and unit id.  The server
takes any number of clients, several requests in one segment (answered in
order) and a request split over several segments.  Each connection has a
preallocated receive buffer and TCP_NODELAY; a reply is one ``send``.  A
client that does not read its replies until the socket's send buffer is
full is disconnected (the server never blocks on one client).

As pymodbus's server, which this one replaced, answered: a unit id other
than the drive's (broadcast 0 included) is exception 0x0B (gateway target
device failed to respond); a header with a protocol id other than 0 or a
length of 0 or longer than the receive buffer discards what the connection had buffered, without
a reply; a header with no PDU (length 1) is skipped.

Faults (:class:`rtctl_hil.faults.FaultInjector`), where pymodbus's server had them:

* latency: a request the drive acts on waits ``delay()`` s before it is
  applied and answered (a slow drive takes its time before it acts; FC23:
  in its read part, its write is applied at once); it feeds the drive's
  watchdog, and a read is counted, when it arrives; the other requests and
  connections are served meanwhile;
* suppressed replies (silent, dropped) and damaged ones (Modbus TCP has no
  CRC: the MBAP length is damaged so the frame cannot decode), for every
  reply sent, exceptions included;
* the planned link-down, polled every :data:`LINK_POLL` s: the listener
  and every connection are closed (requests still waiting are lost), and
  when it ends the server listens on the same port again.
"""

from __future__ import annotations

import heapq
import itertools
import selectors
import socket
import time

from rtctl.transports.modbus_wire import MBAP

from rtctl_hil.pdu_server import PduServer, exception

#: s between two looks at the fault plan's link state (and at a stop)
LINK_POLL = 0.01
#: bytes of a connection's receive buffer (an MBAP frame is at most 260)
BUFFER = 4096
#: longest MBAP length field taken (the unit id and a PDU, which Modbus limits to 253 bytes; a longer one is
#: answered as its PDU deserves, as pymodbus's server did, if it fits the buffer)
LONGEST = BUFFER - 6
GATEWAY_TARGET_FAILED = 0x0B


class _Connection:
    __slots__ = ("sock", "buffer", "view", "fill", "open")

    def __init__(self, sock: socket.socket) -> None:
        self.sock = sock
        self.buffer = bytearray(BUFFER)
        self.view = memoryview(self.buffer)
        self.fill = 0
        self.open = True


class TcpSlave:
    """Serves ``drive`` (a :class:`~rtctl_hil.modbus_server.ModbusDrive`) on ``host``:``port`` (0: any free port).

    The listener is bound at construction (:attr:`url` is final then);
    :meth:`serve` runs the server in the calling thread until :meth:`stop`.
    """

    def __init__(self, drive, host: str, port: int = 0) -> None:
        self.drive = drive
        self.server = PduServer(drive)
        self.unit = drive.params.device_id
        self._emulator = drive.emulator
        self._faults = drive.emulator.faults
        self.host = host
        self._family = socket.AF_INET6 if ":" in host else socket.AF_INET
        self._selector = selectors.DefaultSelector()
        self._wake, self._waker = socket.socketpair()
        self._wake.setblocking(False)
        self._selector.register(self._wake, selectors.EVENT_READ, self._wake)
        self._connections: dict[socket.socket, _Connection] = {}
        #: requests waiting for their latency: (due, order, connection, transaction id, PDU)
        self._held: list[tuple[float, int, _Connection, int, bytearray]] = []
        self._order = itertools.count()
        self._running = True
        self._listener: socket.socket | None = self._listen(port)
        self.port = self._listener.getsockname()[1]
        self.url = f"modbus-tcp://{host}:{self.port}"

    def _listen(self, port: int) -> socket.socket:
        listener = socket.create_server((self.host, port), family=self._family)   # SO_REUSEADDR set
        listener.setblocking(False)
        self._selector.register(listener, selectors.EVENT_READ, None)
        return listener

    def serve(self) -> None:
        """Serve until :meth:`stop`; then close every socket."""
        select, held, clock = self._selector.select, self._held, time.monotonic
        next_poll = clock()
        try:
            while self._running:
                timeout = LINK_POLL if not held else min(LINK_POLL, max(0.0, held[0][0] - clock()))
                for key, _ in select(timeout):
                    connection = key.data
                    if connection is None:
                        self._accept()
                    elif connection is self._wake:
                        self._wake.recv(64)
                    else:
                        self._receive(connection)
                now = clock()
                if held and held[0][0] <= now:
                    self._release(now)
                if now >= next_poll:
                    next_poll = now + LINK_POLL
                    self._poll_link()
        finally:
            self._close_link()
            self._selector.close()
            self._wake.close()
            self._waker.close()

    def stop(self) -> None:
        """Ask :meth:`serve` to return (from any thread, or a signal handler)."""
        self._running = False
        try:
            self._waker.send(b"\0")
        except OSError:
            pass   # already closed: serve has returned

    # -- connections ---------------------------------------------------------------
    def _accept(self) -> None:
        try:
            sock, _ = self._listener.accept()
        except OSError:
            return
        sock.setblocking(False)
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        connection = _Connection(sock)
        self._connections[sock] = connection
        self._selector.register(sock, selectors.EVENT_READ, connection)

    def _drop(self, connection: _Connection) -> None:
        if connection.open:
            connection.open = False
            del self._connections[connection.sock]
            self._selector.unregister(connection.sock)
            connection.sock.close()

    def _receive(self, connection: _Connection) -> None:
        fill = connection.fill
        try:
            got = connection.sock.recv_into(connection.view[fill:] if fill else connection.view)
        except BlockingIOError:
            return
        except OSError:
            got = 0
        if not got:
            self._drop(connection)
            return
        fill += got
        buffer, start = connection.buffer, 0
        while fill - start >= 7:
            transaction, protocol, length, unit = MBAP.unpack_from(buffer, start)
            if protocol != 0 or not 1 <= length <= LONGEST:
                start = fill   # not Modbus TCP: what came is discarded
                break
            end = start + 6 + length
            if end > fill:
                break   # the rest of this request is in a later segment
            if length > 1:
                self._request(connection, transaction, unit, buffer[start + 7:end])
                if not connection.open:
                    return
            start = end
        if start:
            buffer[:fill - start] = buffer[start:fill]
        connection.fill = fill - start

    # -- requests and replies ---------------------------------------------------------
    def _request(self, connection: _Connection, transaction: int, unit: int, pdu: bytearray) -> None:
        if unit != self.unit:
            self._send(connection, transaction, unit, exception(pdu[0], GATEWAY_TARGET_FAILED))
            return
        refusal = self.server.refusal(pdu)
        if refusal is not None:
            self._send(connection, transaction, unit, refusal)
            return
        server = self.server
        server.arrived(pdu)   # the watchdog is fed, a read counted, when the request arrives
        faults = self._faults
        delay = 0.0 if faults.quiet else faults.delay()
        if delay > 0.0:
            if pdu[0] == 23:
                server.act(pdu, read=False)   # FC23's write is applied at once, its read waits
            heapq.heappush(self._held, (time.monotonic() + delay, next(self._order), connection, transaction, pdu))
            return
        self._send(connection, transaction, unit, server.act(pdu))

    def _release(self, now: float) -> None:
        """Apply and answer the held requests whose latency has passed (applied even if their client left)."""
        held = self._held
        while held and held[0][0] <= now:
            _, _, connection, transaction, pdu = heapq.heappop(held)
            reply = self.server.act(pdu, write=False)
            if connection.open:
                self._send(connection, transaction, self.unit, reply)

    def _send(self, connection: _Connection, transaction: int, unit: int, pdu: bytes) -> None:
        faults = self._faults
        frame = MBAP.pack(transaction, 0, len(pdu) + 1, unit) + pdu
        if not faults.passes():
            if faults.suppress_reply(self._emulator.now()):
                return
            frame = faults.damage(frame, 4, 6)
        try:
            sent = connection.sock.send(frame)
        except OSError:
            sent = 0
        if sent != len(frame):
            self._drop(connection)   # gone, or not reading its replies

    # -- the planned link-down ---------------------------------------------------------
    def _poll_link(self) -> None:
        faults = self._faults
        down = faults.link_down(self._emulator.now())
        if down and self._listener is not None:
            self._close_link()
            faults.report_link(True)
        elif not down and self._listener is None:
            self._listener = self._listen(self.port)
            faults.report_link(False)

    def _close_link(self) -> None:
        for connection in list(self._connections.values()):
            self._drop(connection)
        self._held.clear()
        if self._listener is not None:
            self._selector.unregister(self._listener)
            self._listener.close()
            self._listener = None
