"""The Modbus TCP endpoint: a pymodbus server in a process of its own.

The runtime's scan thread and this server never share an interpreter lock, so
however many connections, floods or malformed frames a client sends, the scan
does not wait for the server (a thread would: a busy Python thread delays the
scan's wake-up by up to the interpreter's switch interval, 5 ms).

The process talks to :class:`rtctl.hmi.server.HmiServer` over one pipe:

``("values", bytes, cycle)`` (runtime -> endpoint)
    the current engineering value of every register, float64 in map order,
    and the executor's cycle count, sent every ``hmi.refresh`` seconds;
``("write", id, changes, client)`` (endpoint -> runtime)
    a checked holding-register write, as ``(parameter, SI value)`` pairs;
``("done", id, refusal)`` (runtime -> endpoint)
    ``None`` when the scan applied it, :data:`RAMPED` when it ramps to it (the
    words then read the present value, not the target), else ``(Modbus
    exception code, reason)``;
``("refusals", {code: n}, connections_refused)`` (endpoint -> runtime)
    the running totals of the requests this process refused (every one
    counted), at most every :data:`TOTALS_INTERVAL` and once more at stop;
``("stop",)`` (runtime -> endpoint).

Every request the endpoint refuses (a function code or quantity
:mod:`rtctl.hmi.strict` rejects, a write the map refuses, a full write queue)
is one line on this process's stderr (the runtime's: inherited), with the
client, the runtime's cycle and the reason; refused connections are counted
each and said at most once a second (with the count since the last line).

Admission: connections are admitted in the order they arrive, up to
``max_connections``; later ones are closed at once (a burst keeps the first).

The register store is pymodbus's current ``SimDevice``/``SimData`` API with an
``action`` callback that fills reads from the latest values and turns writes
into checked parameter changes.
"""

from __future__ import annotations

import asyncio
import contextvars
import ipaddress
import itertools
import logging
import struct
import sys
from array import array
from collections import Counter, deque
from multiprocessing.connection import Connection

from pymodbus.constants import ExcCodes
from pymodbus.exceptions import ModbusIOException
from pymodbus.pdu import ExceptionResponse
from pymodbus.server import ModbusTcpServer
from pymodbus.server.requesthandler import ServerRequestHandler
from pymodbus.simulator import DataType, SimData, SimDevice

from rtctl.hmi import strict
from rtctl.hmi.allow import allowed_networks
from rtctl.hmi.register_map import RAMPED, RegisterMap, WriteRefused
from rtctl.profile.schema import HmiConfig
from rtctl.scan.child_process import child_setup
from rtctl.transports.modbus import exception_text

#: writes waiting for the scan at once; more are answered DEVICE_BUSY
MAX_PENDING_WRITES = 4
#: shortest time between two writes forwarded to the runtime, s (a write flood costs the runtime
#: at most 1 / MIN_WRITE_INTERVAL mailbox posts per second)
MIN_WRITE_INTERVAL = 0.02
#: shortest time between two refusal-total messages to the runtime, s (every refusal is counted)
TOTALS_INTERVAL = 0.1
#: refused connections get one stderr line at most this often, s (a reconnect loop would flood it; all are counted)
CONNECTION_LINE_INTERVAL = 1.0

_client: contextvars.ContextVar[str] = contextvars.ContextVar("rtctl_hmi_client", default="?")


class Endpoint:
    """Register values, write checks and admission for one server process."""

    def __init__(self, config: HmiConfig, conn: Connection) -> None:
        self.config = config
        self.map = RegisterMap(config.registers, config.read_only)
        self.conn = conn
        self.networks = allowed_networks(config.allow)
        self.words = {"input": {}, "holding": {}}
        for register in self.map.registers:
            for address, word in zip(range(register.address, register.end), register.encode(0.0)):
                self.words[register.table][address] = word
        self.pending: dict[int, asyncio.Future] = {}
        self.ids = itertools.count(1)
        self.write_lock = asyncio.Lock()
        self.last_write = 0.0
        #: the runtime's cycle count as of the last values message
        self.cycle = 0
        #: refused requests per Modbus exception code, and refused connections (every one)
        self.refused: Counter[int] = Counter()
        self.connections_refused = 0
        self._connections_said = 0
        self._last_connection_line = -CONNECTION_LINE_INTERVAL
        self.admitted: set = set()
        self._totals_due = False
        self.closed: asyncio.Future = asyncio.get_running_loop().create_future()

    # -- admission --------------------------------------------------------------
    def admits(self, peer) -> str | None:
        """None when a connection from ``peer`` is admitted now, else why not."""
        if len(self.admitted) >= self.config.max_connections:
            return f"{self.config.max_connections} connections already (max_connections)"
        if not self.networks:
            return None
        try:
            host = ipaddress.ip_address(peer[0])
        except (TypeError, ValueError, IndexError):
            return "no peer address"
        return None if any(host in network for network in self.networks) else "not in hmi.allow"

    # -- the audit ----------------------------------------------------------------
    def refuse(self, client: str, code: int, reason: str, function: int | None = None) -> None:
        """Count one refused request and say it on stderr, one line."""
        self.refused[code] += 1
        what = f"FC{function} " if function is not None else ""
        self._say(f"refused {client} at cycle {self.cycle}: {what}{exception_text(code)}: {reason}")
        self._send_totals_soon()

    def refuse_connection(self, client: str, reason: str) -> None:
        """Count one refused connection; a line for the first, then at most one a second with the count between."""
        self.connections_refused += 1
        now = asyncio.get_running_loop().time()
        if now - self._last_connection_line >= CONNECTION_LINE_INTERVAL:
            also = self.connections_refused - self._connections_said - 1
            self._say(f"refused connection from {client} at cycle {self.cycle}: {reason}"
                      + (f" (and {also} more since the last line)" if also else ""))
            self._last_connection_line, self._connections_said = now, self.connections_refused
        self._send_totals_soon()

    def check_addresses(self, pdu: bytes) -> tuple[int, str] | None:
        """A request :func:`rtctl.hmi.strict.check_request` passed, against the map: (code, reason) or None.

        Reads must cover mapped registers only (exception 2); writes get the
        map's own checks (whole values, groups, writable, ranges: exception 2
        or 3).  Done here, before pymodbus, so that every refusal is counted.
        """
        function = pdu[0]
        if function in (3, 4, 23):
            table = "input" if function == 4 else "holding"
            start, count = struct.unpack_from(">HH", pdu, 1)
            missing = next((a for a in range(start, start + count) if self.map.at(table, a) is None), None)
            if missing is not None:
                return 2, f"no {table} register at {missing} (read of {start}..{start + count - 1})"
        if function == 3 or function == 4:
            return None
        if function == 6:
            address, words = struct.unpack_from(">H", pdu, 1)[0], [struct.unpack_from(">H", pdu, 3)[0]]
        else:
            at = 5 if function == 23 else 1
            address = struct.unpack_from(">H", pdu, at)[0]
            data = pdu[10:] if function == 23 else pdu[6:]
            words = list(struct.unpack(f">{len(data) // 2}H", data))
        try:
            self.map.decode_write(address, words)
        except WriteRefused as refused:
            return refused.code, f"write at {address}: {refused.reason}"
        return None

    @staticmethod
    def _say(line: str) -> None:
        sys.stderr.write(f"rtctl hmi: {line}\n")
        sys.stderr.flush()

    def _send_totals_soon(self) -> None:
        if not self._totals_due:
            self._totals_due = True
            asyncio.get_running_loop().call_later(TOTALS_INTERVAL, self.send_totals)

    def send_totals(self) -> None:
        self._totals_due = False
        try:
            self.conn.send(("refusals", dict(self.refused), self.connections_refused))
        except (OSError, ValueError):
            pass

    # -- pipe from the runtime --------------------------------------------------
    def on_message(self) -> None:
        try:
            message = self.conn.recv()
        except (EOFError, OSError):
            self._close()
            return
        kind = message[0]
        if kind == "values":
            self._update(array("d", message[1]))
            if len(message) > 2:
                self.cycle = message[2]
        elif kind == "done":
            future = self.pending.pop(message[1], None)
            if future is not None and not future.done():
                future.set_result(message[2])
        elif kind == "stop":
            self.send_totals()
            self._close()

    def _close(self) -> None:
        loop = asyncio.get_running_loop()
        loop.remove_reader(self.conn.fileno())
        if not self.closed.done():
            self.closed.set_result(None)

    def _update(self, values: array) -> None:
        for register, value in zip(self.map.registers, values):
            words = self.words[register.table]
            for address, word in zip(range(register.address, register.end), register.encode(value)):
                words[address] = word

    # -- pymodbus datastore action ----------------------------------------------
    async def action(self, function_code: int, start: int, address: int, count: int,
                     registers: list[int], values) -> ExcCodes | None:
        table = "input" if function_code == 4 else "holding"
        if values is None:
            words = self.words[table]
            for i in range(count):
                registers[address - start + i] = words.get(address + i, 0)
            return None
        try:
            changes = self.map.decode_write(address, list(values))
        except WriteRefused as refused:
            self.refuse(_client.get(), refused.code, f"write at {address}: {refused.reason}", function_code)
            return ExcCodes(refused.code)
        if len(self.pending) >= MAX_PENDING_WRITES:
            self.refuse(_client.get(), ExcCodes.DEVICE_BUSY, f"write at {address}: {MAX_PENDING_WRITES} writes "
                        f"already wait for the scan", function_code)
            return ExcCodes.DEVICE_BUSY
        loop = asyncio.get_running_loop()
        async with self.write_lock:
            wait = self.last_write + MIN_WRITE_INTERVAL - loop.time()
            if wait > 0:
                await asyncio.sleep(wait)
            self.last_write = loop.time()
            request = next(self.ids)
            future = asyncio.get_running_loop().create_future()
            self.pending[request] = future
            self.conn.send(("write", request, changes, _client.get()))
            try:
                refusal = await asyncio.wait_for(future, self.config.write_timeout + 1.0)
            except asyncio.TimeoutError:
                self.pending.pop(request, None)
                self.refuse(_client.get(), ExcCodes.DEVICE_FAILURE, f"write at {address}: the runtime did not "
                            f"answer within {self.config.write_timeout + 1.0:g} s", function_code)
                return ExcCodes.DEVICE_FAILURE
        if refusal == RAMPED:
            return None
        if refusal is not None:
            return ExcCodes(refusal[0])
        words = self.words["holding"]
        for i, word in enumerate(values):
            words[address + i] = int(word)
        return None


class _Handler(ServerRequestHandler):
    """Admission, the strict front (:mod:`rtctl.hmi.strict`) on each whole frame, requests tagged with the peer.

    The handler cuts the byte stream into MBAP frames itself, whatever the
    segments: several requests in one segment and one request split over
    several are the same stream.  Modbus TCP lets a client send requests
    before the first is answered (pipelining), so every frame is queued in
    arrival order and one task per connection answers them one after the
    other, each with its own transaction id: a write is applied (or refused)
    before the next request of the stream is looked at.  A frame the strict
    check refuses is answered in its place in that order.

    At most ``hmi.max_outstanding`` requests may be received and not yet
    answered; one more and the connection is closed and counted as a refused
    connection (a client that does not read its answers cannot hold the
    server's memory).
    """

    last_seen = 0.0

    def connection_made(self, transport) -> None:
        super().connection_made(transport)
        self.last_seen = asyncio.get_running_loop().time()
        self.buffer = bytearray()
        self.queue: deque = deque()
        self.worker: asyncio.Task | None = None
        peer = transport.get_extra_info("peername")
        self.peer = f"{peer[0]}:{peer[1]}" if peer else "?"
        endpoint: Endpoint = self.server.endpoint
        refusal = endpoint.admits(peer)
        if refusal is not None:
            endpoint.refuse_connection(self.peer, refusal)
            self.close()
        else:
            endpoint.admitted.add(self)

    def callback_disconnected(self, exc: Exception | None) -> None:
        """The client went away (pymodbus does not call this after a close of our own: see :meth:`close`)."""
        self.server.endpoint.admitted.discard(self)
        self.queue.clear()
        super().callback_disconnected(exc)

    def close(self, reconnect: bool = False) -> None:
        self.server.endpoint.admitted.discard(self)
        self.queue.clear()
        super().close(reconnect)

    def data_received(self, data: bytes) -> None:
        """Every byte straight to :meth:`callback_data`, which keeps its own buffer.

        pymodbus's transport buffer discards a read longer than one frame
        (260 bytes) in some versions: a pipelined stream is longer.
        """
        self.callback_data(data)

    def callback_data(self, data: bytes, addr: tuple | None = None) -> int:
        endpoint: Endpoint = self.server.endpoint
        buffer = self.buffer
        buffer += data
        while len(buffer) >= 8:
            size = strict.check_header(bytes(buffer[:7]))
            if size == strict.CLOSE:
                transaction, protocol, length, _ = strict.MBAP.unpack(bytes(buffer[:7]))
                self._drop(f"not Modbus TCP (MBAP protocol id {protocol}, length {length}); connection closed")
                return len(data)
            if len(buffer) < size:
                break
            frame = bytes(buffer[:size])
            del buffer[:size]
            self.last_seen = asyncio.get_running_loop().time()
            if len(self.queue) >= endpoint.config.max_outstanding:
                self._drop(f"more than {endpoint.config.max_outstanding} requests outstanding "
                           f"(hmi.max_outstanding); connection closed")
                return len(data)
            self.queue.append((frame, addr))
        if self.queue and (self.worker is None or self.worker.done()):
            self.worker = asyncio.get_running_loop().create_task(self._answer_all())
        return len(data)

    def _drop(self, reason: str) -> None:
        self.server.endpoint.refuse_connection(self.peer, reason)
        self.buffer.clear()
        self.close()

    async def _answer_all(self) -> None:
        """Answer the queued frames in arrival order, one at a time (the connection's only worker)."""
        _client.set(self.peer)
        queue = self.queue
        while queue:
            frame, addr = queue[0]
            try:
                await self._answer(frame, addr)
            finally:
                if queue and queue[0][0] is frame:
                    queue.popleft()

    async def _answer(self, frame: bytes, addr) -> None:
        endpoint: Endpoint = self.server.endpoint
        transaction, _, _, unit = strict.MBAP.unpack(frame[:7])
        function = frame[7]
        refusal = strict.check_request(unit, frame[7:]) or endpoint.check_addresses(frame[7:])
        if refusal is None:
            try:
                _, pdu = self.framer.handleFrame(frame, 0, 0)
            except ModbusIOException:
                pdu = None
            if pdu is None:
                refusal = strict.ILLEGAL_FUNCTION, f"function code {function} request pymodbus cannot decode"
        if refusal is not None:
            code, reason = refusal
            endpoint.refuse(self.peer, code, reason, function)
            self.send(strict.exception_frame(transaction, unit, function, code))
            return
        pdu = self.trace_pdu(False, pdu)
        try:
            response = await pdu.datastore_update(self.server.context, pdu.dev_id)
        except Exception as exc:  # pylint: disable=broad-except  (answered, as pymodbus's own handler does)
            endpoint.refuse(self.peer, ExcCodes.DEVICE_FAILURE, f"the register store failed: {exc}", function)
            response = ExceptionResponse(function, ExcCodes.DEVICE_FAILURE)
        response.transaction_id = transaction
        response.dev_id = unit
        if self.transport is not None:
            self.server_send(response, addr)


async def _close_idle(server: ModbusTcpServer, timeout: float) -> None:
    """Close connections that sent no complete request for ``timeout`` s, so idle clients free their slots."""
    loop = asyncio.get_running_loop()
    while True:
        await asyncio.sleep(min(1.0, timeout / 2))
        now = loop.time()
        for handler in list(server.active_connections.values()):
            if now - getattr(handler, "last_seen", now) > timeout:
                handler.close()


class _Server(ModbusTcpServer):
    def __init__(self, device: SimDevice, address: tuple[str, int], endpoint: Endpoint) -> None:
        super().__init__(device, address=address)
        self.endpoint = endpoint

    def callback_new_connection(self):
        return _Handler(self, self.trace_packet, self.trace_pdu, self.trace_connect)


def _device(endpoint: Endpoint) -> SimDevice:
    def block(table):
        entries = [SimData(r.address, count=r.words, values=0, datatype=DataType.REGISTERS,
                           readonly=not (r.config.writable and not endpoint.map.read_only))
                   for r in table]
        return entries or [SimData(0, count=1, datatype=DataType.INVALID)]

    bits = [SimData(0, values=[False] * 16, datatype=DataType.BITS, readonly=True)]
    return SimDevice(0, simdata=(bits, list(bits), block(endpoint.map.holding), block(endpoint.map.input)),
                     action=endpoint.action)


async def _main(config: HmiConfig, conn: Connection) -> None:
    endpoint = Endpoint(config, conn)
    server = _Server(_device(endpoint), (config.bind, config.port), endpoint)
    try:
        await server.serve_forever(background=True)
    except RuntimeError as error:
        conn.send(("error", f"hmi: cannot listen on {config.bind}:{config.port}: {error}"))
        return
    port = server.transport.sockets[0].getsockname()[1]
    conn.send(("ready", port))
    asyncio.get_running_loop().add_reader(conn.fileno(), endpoint.on_message)
    reaper = asyncio.create_task(_close_idle(server, config.idle_timeout))
    await endpoint.closed
    reaper.cancel()
    await server.shutdown()


def serve(config: HmiConfig, conn: Connection) -> None:
    """Serve until told to stop or the pipe closes (the runtime ended)."""
    logging.getLogger("pymodbus").setLevel(logging.CRITICAL)
    asyncio.run(_main(config, conn))


#: the server process runs at this lower CPU priority, so that on a busy host
#: the scheduler prefers the scan even when it is not SCHED_FIFO
NICENESS = 10


def main(argv: list[str]) -> int:
    """``python -m rtctl.hmi.endpoint FD``: FD is a connected socket; the config comes first on it."""
    opened = child_setup(argv, NICENESS)
    if opened is None:
        return 1
    conn, config = opened
    serve(config, conn)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
