"""rtctl's Modbus master against raw frames: a late reply is late, a damaged one a CRC error, ours is ours.

The device side is a plain socket (TCP, 127.0.0.1) or the other end of a pty
(RTU), driven step by step by the test: each reply is sent only after the
master's call returned, so the order of events is fixed and no time is asserted.
"""

from __future__ import annotations

import os
import select
import socket
import struct
import threading

import pytest

from rtctl.transports.base import Status
from rtctl.transports.modbus_wire import LOOK_AGAIN, MBAP, RtuWire, TcpWire, crc16

from rtctl_hil.pty_pair import Pty

READ = struct.pack(">BHH", 3, 0, 2)   # FC3, 2 registers from 0


def _reply(words: tuple[int, int]) -> bytes:
    return struct.pack(">BBHH", 3, 4, *words)


@pytest.fixture
def tcp():
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(1)
    wire = TcpWire("127.0.0.1", listener.getsockname()[1], 2.0)
    device, _ = listener.accept()
    yield wire, device
    wire.close()
    device.close()
    listener.close()


def _request(device: socket.socket) -> int:
    """The transaction id of the next request the device receives."""
    return MBAP.unpack(device.recv(260)[:7])[0]


def test_tcp_a_reply_after_its_timeout_is_late_and_the_next_request_gets_its_own(tcp):
    wire, device = tcp
    assert wire.transact(1, READ, 0.01) == (Status.TIMEOUT, None)
    first = _request(device)

    def answer():
        # the late reply to the first request, then the second request's own, in one segment
        second = _request(device)
        device.sendall(MBAP.pack(first, 0, 7, 1) + _reply((1, 1)) + MBAP.pack(second, 0, 7, 1) + _reply((2, 2)))

    thread = threading.Thread(target=answer)
    thread.start()
    status, pdu = wire.transact(1, READ, 2.0)
    thread.join()
    assert status == Status.OK and pdu == _reply((2, 2)), (status, pdu)
    assert wire.late == 1 and wire.late_what == "FC3"


def test_tcp_a_damaged_header_is_a_crc_error_and_an_exception_is_named(tcp):
    wire, device = tcp

    def answer(frame_for):
        tid = _request(device)
        device.sendall(frame_for(tid))

    for frame_for, expected in ((lambda tid: MBAP.pack(tid, 7, 7, 1) + _reply((0, 0)), Status.CRC_ERROR),
                                (lambda tid: MBAP.pack(tid, 0, 3, 1) + bytes((0x83, 2)), Status.DEVICE_EXCEPTION),
                                (lambda tid: MBAP.pack(tid, 0, 7, 1) + _reply((3, 4)), Status.OK)):
        thread = threading.Thread(target=answer, args=(frame_for,))
        thread.start()
        status, _ = wire.transact(1, READ, 2.0)
        thread.join()
        assert status == expected
    assert wire.late == 0


def _answer_after_the_request(device: socket.socket, frame: bytes) -> threading.Thread:
    """A thread that sends ``frame`` once the next request has arrived."""
    thread = threading.Thread(target=lambda: (_request(device), device.sendall(frame)))
    thread.start()
    return thread


def test_tcp_a_reply_there_before_the_send_returns_and_one_that_comes_later_are_both_taken(tcp):
    # the wire looks for a reply as soon as its send returns while replies have been there, and waits first for
    # LOOK_AGAIN exchanges after a look found nothing: every order, over more than that many exchanges
    wire, device = tcp
    for tid in range(1, 3 * LOOK_AGAIN + 2):
        frame = MBAP.pack(tid, 0, 7, 1) + _reply((tid, 7))
        if tid % 4 == 0:   # the device answers only after the request came
            thread = _answer_after_the_request(device, frame)
            status, pdu = wire.transact(1, READ, 2.0)
            thread.join()
        else:   # the reply is in the socket before the request is sent
            device.sendall(frame)
            status, pdu = wire.transact(1, READ, 2.0)
            assert _request(device) == tid
        assert (status, pdu) == (Status.OK, _reply((tid, 7))), tid
    assert wire.late == 0


@pytest.mark.parametrize("first", [5, 9], ids=["part-of-the-header", "header-and-part-of-the-pdu"])
def test_tcp_a_reply_in_two_segments_is_taken_whole(tcp, first):
    wire, device = tcp
    frame = MBAP.pack(1, 0, 7, 1) + _reply((5, 6))
    device.sendall(frame[:first])   # there at the first look; the rest only after the request came
    thread = _answer_after_the_request(device, frame[first:])
    status, pdu = wire.transact(1, READ, 2.0)
    thread.join()
    assert (status, pdu) == (Status.OK, _reply((5, 6)))


def test_tcp_a_request_the_socket_cannot_take_within_the_budget_is_a_lost_link(tcp):
    # the device reads nothing: long requests time out unanswered until the socket buffers are full, and the
    # rest of the next one waits for room until its deadline
    wire, device = tcp
    wire.sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 4096)
    statuses = [wire.transact(1, bytes(65000), 0.001)[0] for _ in range(2000) if wire.connected]
    assert set(statuses[:-1]) == {Status.TIMEOUT} and statuses[-1] == Status.DISCONNECTED, statuses[-3:]
    assert not wire.connected


def _rtu(frame: bytes) -> bytes:
    return frame + struct.pack("<H", crc16(frame))


@pytest.fixture
def rtu():
    pty = Pty()
    wire = RtuWire(pty.path, 115200, "N", 1)
    yield wire, pty.master
    wire.close()
    pty.close()


def test_rtu_a_late_reply_between_transactions_is_late_not_taken_for_the_next(rtu):
    wire, device = rtu
    assert wire.transact(1, READ, 0.01) == (Status.TIMEOUT, None)
    os.read(device, 256)
    os.write(device, _rtu(bytes((1,)) + _reply((1, 1))))   # the late reply, on the line before the next request
    def answer():
        os.read(device, 256)
        os.write(device, _rtu(bytes((1,)) + _reply((2, 2))))

    # wait until the late reply is readable by the master, so it is on the line before it sends
    select.select((wire.serial.fileno(),), (), (), 2.0)
    thread = threading.Thread(target=answer)
    thread.start()
    status, pdu = wire.transact(1, READ, 0.5)
    thread.join()
    assert status == Status.OK and pdu == _reply((2, 2)), (status, pdu)
    assert wire.late == 1


def test_rtu_a_bad_crc_is_a_crc_error_another_address_is_late(rtu):
    wire, device = rtu
    def answer(reply):
        os.read(device, 256)
        os.write(device, reply)

    bad = bytearray(_rtu(bytes((1,)) + _reply((5, 5))))
    bad[-1] ^= 0xFF
    for reply, expected in ((bytes(bad), Status.CRC_ERROR),
                            (_rtu(bytes((2,)) + _reply((6, 6))) + _rtu(bytes((1,)) + _reply((7, 7))), Status.OK)):
        thread = threading.Thread(target=answer, args=(reply,))
        thread.start()
        status, pdu = wire.transact(1, READ, 0.5)
        thread.join()
        assert status == expected, (status, pdu)
    assert pdu == _reply((7, 7)) and wire.late == 1
