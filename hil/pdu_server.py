"""The emulated drive's Modbus PDU server: a request PDU in, its reply PDU out, for the TCP and the RTU slave.

Served, on :class:`rtctl_hil.modbus_server.ModbusDrive`'s register image
(0-based register addresses, 16-bit words; Modbus Application Protocol
v1.1b3, sections 6.3, 6.6, 6.12, 6.17):

* FC 3, read holding registers, 1..125;
* FC 6, write single register;
* FC 16, write multiple registers, 1..123 (the byte count 2 x quantity and
  the PDU exactly that long);
* FC 23, read/write multiple registers, read 1..125, write 1..121 (the
  write is applied before the read, as the spec orders).

Any other function code is exception 1 (illegal function); a quantity,
byte count or PDU length outside these is exception 3 (illegal data value);
a range not wholly inside the image is exception 2 (illegal data address).
A request is checked whole before anything is applied (:meth:`PduServer.refusal`),
so a refused FC23 writes nothing, and a server that delays its replies
(a slow drive: the TCP slave) can delay only the requests the drive acts on.
The framing around a PDU (MBAP, RTU address and CRC) is the slaves' own.
"""

from __future__ import annotations

import struct

READ_LIMIT, WRITE_LIMIT, READ_WRITE_WRITE_LIMIT = 125, 123, 121
ILLEGAL_FUNCTION, ILLEGAL_ADDRESS, ILLEGAL_VALUE = 1, 2, 3

_RANGE = struct.Struct(">HH")            # FC 3: start, quantity; FC 6: address, value
_WRITE = struct.Struct(">HHB")           # FC 16: start, quantity, byte count
_READ_WRITE = struct.Struct(">HHHHB")    # FC 23: read start, read quantity, write start, write quantity, byte count


def exception(function: int, code: int) -> bytes:
    """The exception reply PDU: ``function | 0x80``, ``code``."""
    return bytes((function | 0x80, code))


class PduServer:
    """Answers request PDUs (``bytes`` or ``bytearray``, from the function code on) on ``drive``'s register image."""

    def __init__(self, drive) -> None:
        self.drive = drive
        #: n big-endian words (a write's values) and a read reply (function, byte count, n words), n = 1 .. 125
        self._words = [None, *(struct.Struct(f">{n}H") for n in range(1, READ_LIMIT + 1))]
        self._replies = [None, *(struct.Struct(f">BB{n}H") for n in range(1, READ_LIMIT + 1))]

    def refusal(self, pdu: bytes) -> bytes | None:
        """The exception reply for a request the drive does not act on; None for one it does."""
        function, size, holds = pdu[0], len(pdu), self.drive.holds
        if function == 23:
            if size < 10:
                return exception(function, ILLEGAL_VALUE)
            start, count, write_start, write_count, length = _READ_WRITE.unpack_from(pdu, 1)
            if (not 1 <= count <= READ_LIMIT or not 1 <= write_count <= READ_WRITE_WRITE_LIMIT
                    or length != 2 * write_count or size != 10 + length):
                return exception(function, ILLEGAL_VALUE)
            return None if holds(start, count) and holds(write_start, write_count) \
                else exception(function, ILLEGAL_ADDRESS)
        if function == 3 or function == 6:
            if size < 5:
                return exception(function, ILLEGAL_VALUE)
            start, count = _RANGE.unpack_from(pdu, 1)
            if function == 6:
                count = 1
            elif not 1 <= count <= READ_LIMIT:
                return exception(function, ILLEGAL_VALUE)
            return None if holds(start, count) else exception(function, ILLEGAL_ADDRESS)
        if function == 16:
            if size < 6:
                return exception(function, ILLEGAL_VALUE)
            start, count, length = _WRITE.unpack_from(pdu, 1)
            if not 1 <= count <= WRITE_LIMIT or length != 2 * count or size != 6 + length:
                return exception(function, ILLEGAL_VALUE)
            return None if holds(start, count) else exception(function, ILLEGAL_ADDRESS)
        return exception(function, ILLEGAL_FUNCTION)

    def arrived(self, pdu: bytes) -> None:
        """An accepted request arrived: the drive sees it (:meth:`ModbusDrive.arrived`), before or without :meth:`act`."""
        function = pdu[0]
        self.drive.arrived(function == 3 or function == 23)

    def act(self, pdu: bytes, write: bool = True, read: bool = True) -> bytes:
        """Apply a request :meth:`refusal` accepted and :meth:`arrived` announced; its reply PDU.

        FC23's two parts can be applied apart: ``read=False`` applies only its
        write (the reply is then b""), ``write=False`` only its read (a slow
        drive writes at once and reads when its latency has passed).
        """
        function, drive = pdu[0], self.drive
        if function == 23:
            start, count, write_start, write_count, _ = _READ_WRITE.unpack_from(pdu, 1)
            if write:
                drive.write(write_start, self._words[write_count].unpack_from(pdu, 10))
            return self._replies[count].pack(23, 2 * count, *drive.read(start, count)) if read else b""
        if function == 3:
            start, count = _RANGE.unpack_from(pdu, 1)
            return self._replies[count].pack(3, 2 * count, *drive.read(start, count))
        if function == 6:
            address, value = _RANGE.unpack_from(pdu, 1)
            drive.write(address, (value,))
        else:   # 16
            start, count, _ = _WRITE.unpack_from(pdu, 1)
            drive.write(start, self._words[count].unpack_from(pdu, 6))
        return bytes(pdu[:5])

    def answer(self, pdu: bytes) -> bytes:
        """The reply PDU to a request: its exception, or the request seen by the drive and applied."""
        refusal = self.refusal(pdu)
        if refusal is not None:
            return refusal
        self.arrived(pdu)
        return self.act(pdu)
