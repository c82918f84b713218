"""The scan's Modbus PDUs: FC23 / FC16 requests packed in place, FC3 requests prebuilt, register replies unpacked.

A link sends the same request every scan with new output words, so each
request is one preallocated ``bytearray`` whose header is packed once; a scan
rewrites only its words (``struct.pack_into``) and hands the same buffer to
the wire.  A register reply (FC3 and FC23 answer alike: function, byte count,
words) is checked and unpacked by one precompiled ``struct.Struct``.  No
object is made per request.  Byte layouts follow the Modbus Application
Protocol v1.1b3, sections 6.3, 6.12 and 6.17; addresses are 0-based register
numbers, counts are 16-bit registers, words are uint16.
"""

from __future__ import annotations

import struct


class WriteRequest:
    """FC16 (write multiple registers) or, with a read range, FC23 (read/write multiple registers).

    ``pdu`` is the request's buffer; :meth:`pack` writes ``words`` into it and
    returns it (the same object every call: the wire must not keep it).
    """

    def __init__(self, write_start: int, write_count: int, read_start: int | None = None, read_count: int = 0) -> None:
        if read_start is None:
            header = struct.pack(">BHHB", 16, write_start, write_count, 2 * write_count)
        else:
            header = struct.pack(">BHHHHB", 23, read_start, read_count, write_start, write_count, 2 * write_count)
        self._offset = len(header)
        self.pdu = bytearray(header) + bytearray(2 * write_count)
        self._words = struct.Struct(f">{write_count}H")

    def pack(self, words: list[int]) -> bytearray:
        """The request carrying ``words`` (uint16 each, ``write_count`` of them)."""
        self._words.pack_into(self.pdu, self._offset, *words)
        return self.pdu


def read_request(start: int, count: int) -> bytes:
    """FC3 (read holding registers) of ``count`` registers from ``start``."""
    return struct.pack(">BHH", 3, start, count)


class RegisterReply:
    """Unpacks an FC3 / FC23 reply of ``count`` registers."""

    def __init__(self, count: int) -> None:
        self.count = count
        self.length = 2 + 2 * count
        self._words = struct.Struct(f">{count}H")

    def unpack(self, reply: bytes | bytearray) -> tuple[int, ...] | None:
        """The register words, or None when the reply's length or byte count is not ``count`` registers'."""
        if len(reply) != self.length or reply[1] != self.length - 2:
            return None
        return self._words.unpack_from(reply, 2)
