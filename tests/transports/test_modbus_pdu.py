"""rtctl's FC23 / FC16 / FC3 PDUs byte for byte against pymodbus's and pyModbusTCP's, and its reply decoding.

pymodbus builds its frames with its own request classes and socket framer;
pyModbusTCP's client is caught at ``_req_pdu`` (the PDU it would send, and
the reply PDU it is handed back), so no socket is needed.  Ranges and words
are drawn by Hypothesis inside the limits the protocol sets (FC23: 1-125
read, 1-121 written; FC16: 1-123; FC3: 1-125).
"""

from __future__ import annotations

import struct

from hypothesis import given, settings
from hypothesis import strategies as st
from pyModbusTCP.client import ModbusClient
from pymodbus.framer import FramerSocket
from pymodbus.pdu import DecodePDU
from pymodbus.pdu.register_message import (ReadHoldingRegistersRequest, ReadWriteMultipleRegistersRequest,
                                           WriteMultipleRegistersRequest)

from rtctl.transports.modbus_pdu import RegisterReply, WriteRequest, read_request
from rtctl.transports.modbus_wire import MBAP

WORD = st.integers(0, 0xFFFF)


def _start(count: int) -> st.SearchStrategy[int]:
    return st.integers(0, 0x10000 - count)


class _Caught(ModbusClient):
    """pyModbusTCP's client with the wire cut at ``_req_pdu``: records what it sends, answers with ``reply``."""

    def __init__(self, reply: bytes) -> None:
        super().__init__(auto_open=False)
        self.sent: bytes | None = None
        self.reply = reply

    def _req_pdu(self, tx_pdu, rx_min_len=2):
        self.sent = tx_pdu
        return self.reply


def _pymodbus_frame(pdu) -> bytes:
    pdu.transaction_id, pdu.dev_id = 7, 1
    return FramerSocket(DecodePDU(False)).buildFrame(pdu)


@settings(max_examples=60, deadline=None)
@given(data=st.data(), read_count=st.integers(1, 125), write_count=st.integers(1, 121))
def test_fc23_request_is_pymodbus_and_pymodbustcp_byte_for_byte(data, read_count, write_count):
    read_start, write_start = data.draw(_start(read_count)), data.draw(_start(write_count))
    words = data.draw(st.lists(WORD, min_size=write_count, max_size=write_count))
    request = WriteRequest(write_start, write_count, read_start, read_count)
    ours = bytes(request.pack([0] * write_count))   # a buffer reused: the second pack must overwrite the first
    ours = bytes(request.pack(words))
    frame = _pymodbus_frame(ReadWriteMultipleRegistersRequest(read_address=read_start, read_count=read_count,
                                                              write_address=write_start, write_registers=words))
    assert frame == MBAP.pack(7, 0, len(ours) + 1, 1) + ours
    client = _Caught(bytes((23, 2 * read_count)) + bytes(2 * read_count))
    assert client.write_read_multiple_registers(write_start, words, read_start, read_count) == [0] * read_count
    assert client.sent == ours


@settings(max_examples=60, deadline=None)
@given(data=st.data(), count=st.integers(1, 123))
def test_fc16_request_is_pymodbus_and_pymodbustcp_byte_for_byte(data, count):
    start = data.draw(_start(count))
    words = data.draw(st.lists(WORD, min_size=count, max_size=count))
    ours = bytes(WriteRequest(start, count).pack(words))
    assert _pymodbus_frame(WriteMultipleRegistersRequest(address=start, registers=words))[7:] == ours
    client = _Caught(struct.pack(">BHH", 16, start, count))
    assert client.write_multiple_registers(start, words)
    assert client.sent == ours


@settings(max_examples=60, deadline=None)
@given(data=st.data(), count=st.integers(1, 125))
def test_fc3_request_and_register_replies_decode_as_pymodbus_and_pymodbustcp_do(data, count):
    start = data.draw(_start(count))
    words = data.draw(st.lists(WORD, min_size=count, max_size=count))
    ours = read_request(start, count)
    assert _pymodbus_frame(ReadHoldingRegistersRequest(address=start, count=count))[7:] == ours
    reply = struct.pack(f">BB{count}H", 3, 2 * count, *words)
    client = _Caught(reply)
    assert client.read_holding_registers(start, count) == words == list(RegisterReply(count).unpack(reply))
    assert client.sent == ours
    assert DecodePDU(False).decode(reply).registers == words
    fc23_reply = bytes((23,)) + reply[1:]
    assert _Caught(fc23_reply).write_read_multiple_registers(0, [0], start, count) == words
    assert list(RegisterReply(count).unpack(fc23_reply)) == DecodePDU(False).decode(fc23_reply).registers


def test_a_reply_of_another_length_or_byte_count_is_refused():
    reply = RegisterReply(3)
    assert reply.unpack(bytes((3, 6, 0, 1, 0, 2, 0, 3))) == (1, 2, 3)
    assert reply.unpack(bytes((3, 6, 0, 1, 0, 2))) is None            # short
    assert reply.unpack(bytes((3, 4, 0, 1, 0, 2, 0, 3))) is None      # byte count says 2 registers
    assert reply.unpack(bytes((3, 8, 0, 1, 0, 2, 0, 3, 0, 4))) is None  # 4 registers where 3 were asked
