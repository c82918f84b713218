"""Pipelined Modbus TCP requests to the operator server, as raw frames over a loopback socket.

Modbus TCP lets a client send several requests before the first answer (SCADA
masters do).  The server must answer each, in order, with its own transaction
id, however the requests are cut into TCP segments; a write in the stream is
applied before the requests after it are answered.  The real executor runs on
the wall clock with the HMI server (tests/hmi/harness.py).
"""

from __future__ import annotations

import dataclasses
import socket
import struct
import time

import pytest

from rtctl.hmi.server import HmiServer
from rtctl.profile.loader import load_profile
from tests.hmi.harness import PROFILE, Run, wait_for


def _frame(transaction: int, pdu: bytes, unit: int = 1) -> bytes:
    return struct.pack(">HHHB", transaction, 0, len(pdu) + 1, unit) + pdu


def _read(address: int, count: int, function: int = 3) -> bytes:
    return struct.pack(">BHH", function, address, count)


def _write(address: int, words: list[int]) -> bytes:
    return struct.pack(f">BHHB{len(words)}H", 16, address, len(words), 2 * len(words), *words)


def _float_words(value: float) -> list[int]:
    return list(struct.unpack(">HH", struct.pack(">f", value)))


def _replies(connection: socket.socket, count: int) -> list[tuple[int, bytes]]:
    """``count`` whole replies as (transaction id, PDU), in the order they arrived."""
    data, replies = b"", []
    while len(replies) < count:
        while len(data) >= 6 and len(data) >= 6 + struct.unpack(">H", data[4:6])[0]:
            size = 6 + struct.unpack(">H", data[4:6])[0]
            replies.append((struct.unpack(">H", data[:2])[0], data[7:size]))
            data = data[size:]
        if len(replies) >= count:
            break
        chunk = connection.recv(4096)
        if not chunk:
            raise AssertionError(f"connection closed after {len(replies)} of {count} replies: {replies}")
        data += chunk
    return replies


@pytest.fixture(scope="module")
def profile():
    return load_profile(str(PROFILE))


@pytest.fixture(scope="module")
def live(profile):
    # 32 reads of 12 bytes are more than one frame's 260 bytes in one segment
    server = HmiServer(dataclasses.replace(profile.hmi, max_outstanding=32), where=str(PROFILE))
    with Run([server], profile=profile) as run:
        wait_for(lambda: _state(server.port) == 1, 10.0, "status:state active on the server")
        yield run, server


def _state(port: int) -> int:
    with _connect(port) as connection:
        connection.sendall(_frame(1, _read(0, 1, 4)))
        return struct.unpack(">H", _replies(connection, 1)[0][1][2:4])[0]


def _connect(port: int) -> socket.socket:
    connection = socket.create_connection(("127.0.0.1", port), timeout=10)
    connection.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    return connection


def test_three_reads_in_one_segment_get_three_replies_with_their_own_ids(live):
    _, server = live
    with _connect(server.port) as connection:
        connection.sendall(_frame(21, _read(100, 2)) + _frame(22, _read(102, 1)) + _frame(23, _read(0, 1, 4)))
        replies = _replies(connection, 3)
    assert [transaction for transaction, _ in replies] == [21, 22, 23]
    assert replies[0][1] == bytes((3, 4)) + struct.pack(">HH", *_float_words(2.0))   # gain 2.0
    assert replies[1][1] == bytes((3, 2)) + struct.pack(">h", 0)                      # setpoint 0 mrad
    assert replies[2][1] == bytes((4, 2)) + struct.pack(">H", 1)                      # state: active


def test_a_write_between_requests_is_applied_answered_and_seen_by_the_read_after_it(live):
    run, server = live
    changes = len(server.changes)
    stream = (_frame(11, _write(100, _float_words(3.0)))          # FC16 gain 3.0
              + _frame(12, struct.pack(">BHH", 6, 102, 100))       # FC6 setpoint 0.1 rad
              + _frame(13, _read(100, 3)))                          # FC3 gain, setpoint
    try:
        with _connect(server.port) as connection:
            connection.sendall(stream)
            replies = _replies(connection, 3)
        assert [transaction for transaction, _ in replies] == [11, 12, 13]
        assert replies[0][1] == struct.pack(">BHH", 16, 100, 2)
        assert replies[1][1] == struct.pack(">BHH", 6, 102, 100)
        assert replies[2][1] == bytes((3, 6)) + struct.pack(">HHh", *_float_words(3.0), 100)
        assert run.program.values["gain"] == 3.0 and run.program.values["setpoint"] == pytest.approx(0.1)
        assert len(server.changes) == changes + 2, "both writes applied and logged"
    finally:
        with _connect(server.port) as connection:
            connection.sendall(_frame(1, _write(100, _float_words(2.0))) + _frame(2, struct.pack(">BHH", 6, 102, 0)))
            _replies(connection, 2)


def test_requests_split_across_segments_and_refusals_keep_their_place(live):
    _, server = live
    refused = server.figures()["refused"]
    stream = b"".join(_frame(100 + i, pdu) for i, pdu in enumerate(
        [_read(100, 2), _read(5000, 1), bytes.fromhex("2B 0E 01 00"), _read(0, 1, 4), _read(102, 1)]))
    with _connect(server.port) as connection:
        for at in range(0, len(stream), 5):          # segments of 5 bytes: every frame straddles two or more
            connection.sendall(stream[at:at + 5])
            time.sleep(0.002)
        replies = _replies(connection, 5)
    assert [transaction for transaction, _ in replies] == [100, 101, 102, 103, 104]
    assert [pdu[0] for _, pdu in replies] == [3, 0x83, 0xAB, 4, 3]
    assert replies[1][1] == bytes((0x83, 2)) and replies[2][1] == bytes((0xAB, 1))
    wait_for(lambda: server.figures()["refused"] == refused + 2, 10.0, "the two refusals counted")


def test_many_requests_in_one_segment_up_to_the_limit(live):
    _, server = live
    limit = server.config.max_outstanding
    with _connect(server.port) as connection:
        connection.sendall(b"".join(_frame(1000 + i, _read(i % 12, 1, 4)) for i in range(limit)))
        replies = _replies(connection, limit)
    assert [transaction for transaction, _ in replies] == [1000 + i for i in range(limit)]


def test_past_the_outstanding_limit_the_connection_is_closed_and_counted(profile):
    config = dataclasses.replace(profile.hmi, max_outstanding=4)
    server = HmiServer(config, where=str(PROFILE))
    with Run([server], profile=profile) as run:
        closed = server.figures()["connections_refused"]
        # 20 writes of the gain it already has: each waits for the scan, so they pile up past 4
        stream = b"".join(_frame(i, _write(100, _float_words(2.0))) for i in range(20))
        with _connect(server.port) as connection:
            connection.sendall(stream)
            data = b""
            while chunk := connection.recv(4096):
                data += chunk
        assert len(data) < 20 * 12, "not every request was answered: the connection was closed"
        wait_for(lambda: server.figures()["connections_refused"] == closed + 1, 10.0, "the closed connection counted")
        assert run.program.values["gain"] == 2.0
