"""The Modbus master's side of the wire: one request, its own reply, and every other reply named.

A reply that arrives after its request timed out is not this request's.  On
TCP the MBAP transaction id says whose it is; on RTU, which has none, the
line does (a half-duplex line carries only the slave's answers): bytes that
arrive between two transactions, and a frame with another slave address or
function code, answer an earlier request.  Such a reply is discarded and
counted as *late* (:attr:`Wire.late`, with how late the latest one was);
only a frame that fails its checks (RTU CRC, an MBAP header that is not
Modbus) is a CRC error.

Both classes do blocking I/O with an explicit deadline and never raise
inside the scan: :meth:`Wire.transact` returns ``(Status, reply PDU or
None)``.  TCP's hot path is lean: the MBAP header and the PDU go out as one
buffer in one ``send``; the socket is drained before a request only while a
timed-out request may still be answered (otherwise nothing can be waiting
but a frame no one asked for, which the reply check finds just the same); a
reply that arrives whole is read by one ``recv_into`` (a preallocated chunk)
and checked in the chunk, its PDU the one object made per transaction.
While replies have been there by the time the send returned (a device on
the same host that answers at once, as ``rtctl hil serve`` does on a busy
CPU), the wire looks with that ``recv_into`` before it waits; once a look
finds nothing it waits in ``select`` first (to the µs of the deadline), and
looks first again after :data:`LOOK_AGAIN` exchanges.  The socket stays
non-blocking: a socket timeout would poll in whole ms and ``SO_RCVTIMEO``
in kernel ticks, both coarser than an I/O budget of a fraction of a ms.
"""

from __future__ import annotations

import select
import socket
import struct
import time
from collections import deque

from rtctl.transports.base import Status

MBAP = struct.Struct(">HHHB")
#: timed-out requests remembered, so that their replies are known for late ones
REMEMBERED = 64
#: s a timed-out RTU request is still owed its reply (a slave that takes longer dropped it)
OWED_FOR = 1.0
#: TCP: after a look for the reply right after the send found nothing, exchanges that wait before they look again
LOOK_AGAIN = 16


def crc16(data: bytes | bytearray) -> int:
    """Modbus RTU CRC-16 (poly 0xA001 reflected, init 0xFFFF); on the wire low byte first."""
    crc = 0xFFFF
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = (crc >> 1) ^ 0xA001 if crc & 1 else crc >> 1
    return crc


class Wire:
    """What both framings count.

    Attributes
    ----------
    late
        Replies discarded because their request had already timed out.
    late_by
        s after its deadline the latest late reply came (0.0 when unknown: RTU
        bytes found between transactions).
    late_what
        The request the latest late reply answered (``FC3``), for messages.
    """

    def __init__(self) -> None:
        self.late = 0
        self.late_by = 0.0
        self.late_what = ""

    def _late(self, what: str, by: float) -> None:
        self.late += 1
        self.late_by = by
        self.late_what = what

    def late_text(self) -> str:
        """``2 late replies, the last to FC3 12.3 ms after its timeout`` ("" when none)."""
        if not self.late:
            return ""
        by = f" {self.late_by * 1e3:.1f} ms after its timeout" if self.late_by > 0.0 else " after its timeout"
        return f"{self.late} late {'reply' if self.late == 1 else 'replies'}, the last to {self.late_what}{by}"


class TcpWire(Wire):
    """Modbus TCP master over one socket; replies matched by transaction id."""

    def __init__(self, host: str, port: int, connect_timeout: float) -> None:
        super().__init__()
        self.sock = socket.create_connection((host, port), timeout=connect_timeout)
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.sock.setblocking(False)
        self._tid = 0
        #: bytes of a reply not taken yet (a partial one, or what followed a late one); empty between transactions
        self._buffer = bytearray()
        self._readable = (self.sock.fileno(),)
        self._chunk = bytearray(4096)
        self._chunk_view = memoryview(self._chunk)
        #: transaction id -> (function, deadline) of requests that timed out
        self._timed_out: dict[int, tuple[int, float]] = {}
        #: look for the reply as soon as the send returns (it was there last time), else wait for it first;
        #: exchanges that waited since a look found nothing
        self._look_first = True
        self._waited = 0
        self.connected = True

    def close(self) -> None:
        self.connected = False
        try:
            self.sock.close()
        except OSError:
            pass

    def transact(self, unit: int, pdu: bytes | bytearray, timeout: float) -> tuple[Status, bytearray | None]:
        if not self.connected:
            return Status.DISCONNECTED, None
        self._tid = tid = self._tid % 0xFFFF + 1
        monotonic = time.monotonic
        deadline = monotonic() + timeout
        timed_out = self._timed_out
        buffer = self._buffer
        chunk = self._chunk
        try:
            if timed_out:
                timed_out.pop(tid, None)
                self._drain()   # replies that came since the last transaction: late, counted after the send
            frame = MBAP.pack(tid, 0, len(pdu) + 1, unit) + pdu
            try:
                sent = self.sock.send(frame)
            except BlockingIOError:
                sent = 0
            if sent != len(frame):
                self._send_rest(frame, sent, deadline)
            if buffer:   # late replies drained before the request, or what followed the last reply
                status, reply = self._take(tid)
                if status is not None:
                    return status, reply
            look = self._look_first
            if not look:
                self._waited += 1
                if self._waited == LOOK_AGAIN:   # the next exchange looks first again
                    self._waited = 0
                    self._look_first = True
            while True:
                if look:   # the reply may be there already: one recv, no select
                    look = False
                    try:
                        got = self.sock.recv_into(chunk)
                    except (BlockingIOError, InterruptedError):
                        self._look_first = False   # not there: from now on wait first
                        continue
                else:
                    left = deadline - monotonic()
                    if not select.select(self._readable, (), (), left if left > 0.0 else 0.0)[0]:
                        break
                    try:
                        got = self.sock.recv_into(chunk)
                    except (BlockingIOError, InterruptedError):
                        continue   # readable but nothing there (a spurious wake-up): wait again
                if not got:
                    raise ConnectionError("closed by the device")
                if not buffer and got >= 8:   # a chunk that may be this request's whole reply, and only that
                    transaction, protocol, length, _ = MBAP.unpack_from(chunk)
                    if transaction == tid and got == 6 + length and protocol == 0 and length <= 254:
                        reply = chunk[7:got]
                        return (Status.DEVICE_EXCEPTION if reply[0] & 0x80 else Status.OK), reply
                buffer += self._chunk_view[:got]
                status, reply = self._take(tid)
                if status is not None:
                    return status, reply
        except (ConnectionError, OSError):
            self.close()
            return Status.DISCONNECTED, None
        if len(buffer) >= 7:
            transaction = MBAP.unpack_from(buffer)[0]
            if transaction not in timed_out:   # our reply (or no one's) with a length that does not fit
                buffer.clear()
                return Status.CRC_ERROR, None
        timed_out[tid] = (pdu[0], deadline)
        while len(timed_out) > REMEMBERED:
            del timed_out[next(iter(timed_out))]
        return Status.TIMEOUT, None

    def _send_rest(self, frame: bytes, sent: int, deadline: float) -> None:
        """What a full socket buffer left of ``frame`` after ``sent`` bytes, in a loop until ``deadline``."""
        view = memoryview(frame)[sent:]
        while view:
            if time.monotonic() >= deadline:
                raise TimeoutError("send")
            select.select((), (self.sock,), (), max(0.0, deadline - time.monotonic()))
            try:
                sent = self.sock.send(view)
            except BlockingIOError:
                sent = 0
            view = view[sent:]

    def _drain(self) -> None:
        """Take into the buffer what has arrived, without waiting."""
        while True:
            try:
                got = self.sock.recv_into(self._chunk)
            except (BlockingIOError, InterruptedError):
                return
            if not got:
                raise ConnectionError("closed by the device")
            self._buffer += self._chunk_view[:got]

    def _take(self, tid: int) -> tuple[Status | None, bytearray | None]:
        """This request's reply from the buffer, discarding (and counting) late ones; (None, None) when not yet."""
        buffer = self._buffer
        while len(buffer) >= 7:
            transaction, protocol, length, _ = MBAP.unpack_from(buffer)
            if protocol != 0 or not 2 <= length <= 254:
                buffer.clear()   # not a Modbus frame: no boundary to resynchronise on
                return Status.CRC_ERROR, None
            if len(buffer) < 6 + length:
                return None, None
            pdu = buffer[7:6 + length]
            del buffer[:6 + length]
            if transaction == tid:
                if pdu[0] & 0x80:
                    return Status.DEVICE_EXCEPTION, pdu
                return Status.OK, pdu
            old = self._timed_out.pop(transaction, None)
            if old is not None:
                self._late(f"FC{old[0]}", time.monotonic() - old[1])
            else:
                return Status.CRC_ERROR, None   # a transaction id never sent or already answered
        return None, None


def rtu_reply_length(buffer: bytes | bytearray) -> int | None:
    """Length of the RTU reply at the start of ``buffer`` from its function code; None when not known yet."""
    if len(buffer) < 3:
        return None
    function = buffer[1]
    if function & 0x80:
        return 5
    if function in (3, 4, 23):
        return 5 + buffer[2]
    return 8   # FC 6 and 16 echo address and value / quantity


class RtuWire(Wire):
    """Modbus RTU master on a serial port (pyserial); replies matched by slave address, function and timing.

    RTU has no transaction id, and a slave answers its requests one after the
    other, so timing tells the replies apart:

    * frames on the line before a request is sent answer earlier requests:
      late;
    * after a request that timed out (its reply is owed, for at most
      :data:`OWED_FOR` s), the master listens for the whole budget: of the
      matching frames that come, the last is this request's reply and the ones
      before it are late (a slave that dropped the owed reply sends one frame,
      which is then this request's);
    * a frame with another slave address or function code is late.

    Only a frame that fails its CRC is a CRC error.
    """

    def __init__(self, port: str, baud: int, parity: str, stopbits: int) -> None:
        super().__init__()
        import serial

        self.serial = serial.Serial(port, baud, parity=parity, stopbits=stopbits, timeout=0, write_timeout=1.0)
        self._errors = (serial.SerialException, OSError)
        self._buffer = bytearray()
        #: (function, deadline) of the requests that timed out and whose reply has not come yet, oldest first
        self._owed: deque[tuple[int, float]] = deque(maxlen=REMEMBERED)
        self.connected = True

    def close(self) -> None:
        self.connected = False
        try:
            self.serial.close()
        except OSError:
            pass

    def transact(self, unit: int, pdu: bytes, timeout: float) -> tuple[Status, bytes | None]:
        if not self.connected:
            return Status.DISCONNECTED, None
        started = time.monotonic()
        deadline = started + timeout
        frame = bytes((unit,)) + pdu
        owed = self._owed
        while owed and started - owed[0][1] > OWED_FOR:
            owed.popleft()   # a reply this late is not coming: the slave dropped it
        try:
            waiting = self.serial.in_waiting
            if waiting:   # between transactions only late replies are on the line
                self._buffer += self.serial.read(waiting)
            self._discard_late(started)
            self.serial.write(frame + struct.pack("<H", crc16(frame)))
            fd = self.serial.fileno()
            held: tuple[Status, bytes | None] | None = None
            while True:
                status, reply = self._take(unit, pdu[0])
                if status is not None:
                    if status == Status.CRC_ERROR or not owed:
                        return status, reply
                    if held is not None:   # a second frame came: the one held answered an earlier request
                        self._count_late(held[1][0] & 0x7F, time.monotonic())
                    held = status, reply
                    continue
                left = deadline - time.monotonic()
                if left <= 0.0 or not select.select((fd,), (), (), left)[0]:
                    break
                self._buffer += self.serial.read(self.serial.in_waiting or 1)
        except self._errors:
            self.close()
            return Status.DISCONNECTED, None
        if held is not None:   # the last frame of the budget is this request's; the line is in step again
            owed.clear()
            return held
        owed.append((pdu[0], deadline))
        return Status.TIMEOUT, None

    def _discard_late(self, now: float) -> None:
        """Whole frames in the buffer before a request is sent: late replies; anything else is line noise, dropped."""
        buffer = self._buffer
        while (length := rtu_reply_length(buffer)) is not None and len(buffer) >= length:
            frame = bytes(buffer[:length])
            del buffer[:length]
            if crc16(frame[:-2]) != struct.unpack("<H", frame[-2:])[0]:
                break
            self._count_late(frame[1] & 0x7F, now)
        buffer.clear()

    def _count_late(self, function: int, now: float) -> None:
        owed = self._owed
        due = owed.popleft()[1] if owed else 0.0
        self._late(f"FC{function}", now - due if due else 0.0)

    def _take(self, unit: int, function: int) -> tuple[Status | None, bytes | None]:
        buffer = self._buffer
        while (length := rtu_reply_length(buffer)) is not None and len(buffer) >= length:
            frame = bytes(buffer[:length])
            del buffer[:length]
            if crc16(frame[:-2]) != struct.unpack("<H", frame[-2:])[0]:
                buffer.clear()
                return Status.CRC_ERROR, None
            if frame[0] != unit or frame[1] & 0x7F != function:
                self._count_late(frame[1] & 0x7F, time.monotonic())   # an earlier request's answer
                continue
            pdu = frame[1:-2]
            return (Status.DEVICE_EXCEPTION if pdu[0] & 0x80 else Status.OK), pdu
        return None, None
