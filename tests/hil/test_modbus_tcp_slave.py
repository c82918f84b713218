"""The emulator's Modbus TCP slave (:mod:`rtctl_hil.modbus_tcp`) byte for byte, on loopback.

MBAP framing (transaction and unit id echoed, protocol 0, length), requests
pipelined in one segment and split over several, several clients, the
exception replies checked against pymodbus's own server on the same
register image (the server this one replaced), and the faults the slave
applies itself: latency (without holding up other clients), suppressed and
damaged replies, the planned link-down.  No time is asserted: a wait has a
timeout only so that a missing reply fails the test instead of hanging it.
"""

from __future__ import annotations

import asyncio
import socket
import struct
import threading

import pytest
from pymodbus.server import ModbusTcpServer
from pymodbus.simulator import DataType, SimData, SimDevice

from rtctl.profile.loader import load_profile
from rtctl.transports.link import link_params
from rtctl.transports.modbus import Params

from rtctl_hil.emulator import PlantEmulator
from rtctl_hil.faults import FaultPlan
from rtctl_hil.modbus_server import ModbusDrive, SlaveThread, free_port

WAIT = 5.0   # s a reply that must come may take
SILENCE = 0.3   # s after which a reply that must not come is taken as not sent


def _slave(plan: FaultPlan = FaultPlan()):
    profile = load_profile("cp1h-cart")
    drive = ModbusDrive(PlantEmulator(profile, faults=plan), link_params(profile, "modbus-tcp", Params, {}))
    return drive, SlaveThread(drive, "modbus-tcp")


@pytest.fixture
def slave():
    drive, thread = _slave()
    yield drive, thread
    thread.stop()


def _port(url: str) -> int:
    return int(url.rsplit(":", 1)[1])


def _connect(port: int) -> socket.socket:
    sock = socket.create_connection(("127.0.0.1", port), timeout=WAIT)
    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    return sock


def mbap(pdu: bytes, transaction: int = 0x1234, unit: int = 1, protocol: int = 0) -> bytes:
    return struct.pack(">HHHB", transaction, protocol, len(pdu) + 1, unit) + pdu


def _reply(sock: socket.socket) -> bytes:
    """One whole MBAP frame (header, then as many bytes as its length says)."""
    head = _exactly(sock, 7)
    return head + _exactly(sock, struct.unpack_from(">H", head, 4)[0] - 1)


def _exactly(sock: socket.socket, count: int) -> bytes:
    data = b""
    while len(data) < count:
        chunk = sock.recv(count - len(data))
        assert chunk, f"the slave closed the connection after {data.hex()}"
        data += chunk
    return data


def _silent(sock: socket.socket) -> bytes:
    """What arrives within SILENCE s (b"" when nothing)."""
    sock.settimeout(SILENCE)
    try:
        return sock.recv(4096)
    except TimeoutError:
        return b""
    finally:
        sock.settimeout(WAIT)


FC3 = struct.pack(">BHH", 3, 0, 6)
FC23 = struct.pack(">BHHHHB4H", 23, 0, 6, 10, 4, 8, 1000, 0, 1, 0x000F)


def test_fc23_reply_echoes_the_mbap_header_and_carries_the_image(slave):
    drive, thread = slave
    with _connect(_port(thread.url)) as sock:
        sock.sendall(mbap(FC23, transaction=0xBEEF))
        reply = _reply(sock)
    transaction, protocol, length, unit = struct.unpack_from(">HHHB", reply)
    assert (transaction, protocol, length, unit) == (0xBEEF, 0, 15, 1)
    assert reply[7:9] == bytes((23, 12))
    words = struct.unpack(">6H", reply[9:])
    assert words == tuple(drive._image[:6]) and words[4] == 0x0027, "status word: enabled by the write part"
    assert drive.emulator.commanded == (1000.0, 1.0)
    assert drive.requests == 1, "one read counted"


def test_pipelined_requests_in_one_segment_are_answered_in_order(slave):
    _, thread = slave
    requests = [mbap(FC3, 1), mbap(struct.pack(">BHH", 3, 2, 1), 2), mbap(bytes((0x41, 1, 2)), 3), mbap(FC23, 4)]
    with _connect(_port(thread.url)) as sock:
        sock.sendall(b"".join(requests))
        replies = [_reply(sock) for _ in requests]
    assert [struct.unpack_from(">H", r)[0] for r in replies] == [1, 2, 3, 4]
    assert [r[7] for r in replies] == [3, 3, 0xC1, 23]
    assert [len(r) for r in replies] == [7 + 2 + 12, 7 + 2 + 2, 7 + 2, 7 + 2 + 12]


def test_a_request_split_over_segments_is_answered_once_whole(slave):
    _, thread = slave
    frame = mbap(FC23, 7) + mbap(FC3, 8)
    with _connect(_port(thread.url)) as sock:
        for cut in (1, 5, 8):   # the header split, then the PDU
            sock.sendall(frame[:cut])
            frame = frame[cut:]
            assert _silent(sock) == b"", "a partial request is not answered"
        sock.sendall(frame[:20])   # the first request's end and the second's start in one segment
        first = _reply(sock)
        assert _silent(sock) == b""
        sock.sendall(frame[20:])
        second = _reply(sock)
    assert (first[:2], first[7], second[:2], second[7]) == (b"\x00\x07", 23, b"\x00\x08", 3)


def test_several_clients_are_served_side_by_side(slave):
    _, thread = slave
    port = _port(thread.url)
    with _connect(port) as a, _connect(port) as b:
        a.sendall(mbap(FC3, 1)[:5])
        b.sendall(mbap(FC3, 2))
        assert _reply(b)[:2] == b"\x00\x02", "b is not held up by a's partial request"
        a.sendall(mbap(FC3, 1)[5:])
        assert _reply(a)[:2] == b"\x00\x01"


#: requests the drive refuses, as pymodbus's server refused them on the same image (registers 0..20, unit 1)
REFUSED = {
    "unknown function code": mbap(bytes((0x41, 1, 2))),
    "FC3 quantity 0": mbap(struct.pack(">BHH", 3, 0, 0)),
    "FC3 quantity 126": mbap(struct.pack(">BHH", 3, 0, 126)),
    "FC3 outside the image": mbap(struct.pack(">BHH", 3, 100, 2)),
    "FC3 past the image's end": mbap(struct.pack(">BHH", 3, 20, 2)),
    "FC6 outside the image": mbap(struct.pack(">BHH", 6, 200, 0)),
    "FC16 quantity 0": mbap(struct.pack(">BHHB", 16, 10, 0, 0)),
    "FC16 quantity 124": mbap(struct.pack(">BHHB", 16, 10, 124, 248) + bytes(248)),
    "FC16 byte count not 2 x quantity": mbap(struct.pack(">BHHB4H", 16, 10, 4, 6, 0, 0, 0, 0)),
    "FC16 words short of the byte count": mbap(struct.pack(">BHHB3H", 16, 10, 4, 8, 0, 0, 0)),
    "FC16 outside the image": mbap(struct.pack(">BHHB2H", 16, 300, 2, 4, 0, 0)),
    "FC23 read quantity 0": mbap(struct.pack(">BHHHHB4H", 23, 0, 0, 10, 4, 8, 0, 0, 0, 0)),
    "FC23 read quantity 126": mbap(struct.pack(">BHHHHB4H", 23, 0, 126, 10, 4, 8, 0, 0, 0, 0)),
    "FC23 write quantity 122": mbap(struct.pack(">BHHHHB", 23, 0, 6, 10, 122, 244) + bytes(244)),
    "FC23 read outside the image": mbap(struct.pack(">BHHHHB4H", 23, 200, 6, 10, 4, 8, 0, 0, 0, 0)),
    "FC23 write outside the image": mbap(struct.pack(">BHHHHB4H", 23, 0, 6, 200, 4, 8, 0, 0, 0, 0)),
    "another unit id": mbap(FC3, unit=2),
    "broadcast unit id": mbap(FC3, unit=0),
}


@pytest.fixture(scope="module")
def pymodbus_port():
    """pymodbus's TCP server (what the emulator ran before) on a plain image of the drive's registers."""
    profile = load_profile("cp1h-cart")
    drive = ModbusDrive(PlantEmulator(profile), link_params(profile, "modbus-tcp", Params, {}))
    port = free_port("127.0.0.1")
    device = SimDevice(id=drive.params.device_id,
                       simdata=[SimData(address=drive.start, values=[0] * drive.count, datatype=DataType.REGISTERS)])
    listening, running = threading.Event(), {}

    async def main() -> None:
        running["loop"], running["stop"] = asyncio.get_running_loop(), asyncio.Event()
        server = ModbusTcpServer(device, address=("127.0.0.1", port))
        await server.serve_forever(background=True)
        listening.set()
        await running["stop"].wait()
        await server.shutdown()

    thread = threading.Thread(target=asyncio.run, args=(main(),), daemon=True)
    thread.start()
    assert listening.wait(WAIT), "pymodbus's server did not start"
    yield port
    running["loop"].call_soon_threadsafe(running["stop"].set)
    thread.join(WAIT)


@pytest.mark.parametrize("case", REFUSED)
def test_refused_requests_are_answered_as_pymodbus_answered_them(case, slave, pymodbus_port):
    _, thread = slave
    answers = []
    for port in (_port(thread.url), pymodbus_port):
        with _connect(port) as sock:
            sock.sendall(REFUSED[case] + mbap(FC3, 0x0077))   # and the connection serves on
            answers.append((_reply(sock), _reply(sock)[:2]))
    ours, theirs = answers
    assert ours == theirs
    assert ours[0][7] & 0x80 and ours[1] == b"\x00\x77"


def test_a_header_that_is_not_modbus_is_discarded_without_a_reply(slave, pymodbus_port):
    _, thread = slave
    for port in (_port(thread.url), pymodbus_port):
        with _connect(port) as sock:
            sock.sendall(mbap(FC3, protocol=1) + mbap(FC3, 9))
            assert _silent(sock) == b"", "protocol id 1: what came with it is discarded too"
            sock.sendall(mbap(FC3, 10))
            assert _reply(sock)[:2] == b"\x00\x0a"


def test_a_slow_drive_holds_its_reply_without_holding_up_other_clients():
    drive, thread = _slave(FaultPlan(latency=2.0))
    try:
        port = _port(thread.url)
        with _connect(port) as slow, _connect(port) as other:
            slow.sendall(mbap(FC23, 1))
            other.sendall(mbap(bytes((0x41,)), 2))   # refused: the drive does not act on it, so it is not delayed
            assert _reply(other)[7] == 0xC1
            assert _silent(slow) == b"", "the slow drive's reply is still held"
            assert drive.emulator.commanded == (1000.0, 1.0), "FC23's write part is applied at once"
            assert drive.requests == 1, "counted when it arrived"
            assert drive.emulator.watchdog.last_request > 0.0, "the watchdog fed when it arrived"
            assert _reply(slow)[7] == 23
            assert drive.requests == 1
            slow.sendall(mbap(struct.pack(">BHHB2H", 16, 10, 2, 4, 2000, 0), 3))
            assert _silent(slow) == b"" and drive.emulator.commanded == (1000.0, 1.0), \
                "a slow drive takes its time before it acts"
            assert _reply(slow)[7] == 16 and drive.emulator.commanded == (2000.0, 1.0)
        assert drive.emulator.faults.counts["delayed"] == 2
    finally:
        thread.stop()


def test_suppressed_and_damaged_replies(slave):
    drive, thread = slave
    faults = drive.emulator.faults
    with _connect(_port(thread.url)) as sock:
        faults.silent = True
        sock.sendall(mbap(FC3, 1))
        assert _silent(sock) == b""
        faults.silent, faults.corrupt_all = False, True
        sock.sendall(mbap(FC3, 2))
        damaged = _exactly(sock, 7)
        assert damaged[:4] == b"\x00\x02\x00\x00" and damaged[4:6] != b"\x00\x0f", "the MBAP length is damaged"
    assert faults.counts["silent"] == 1 and faults.counts["corrupted"] == 1


def test_the_link_down_closes_every_socket_then_listens_again_on_the_same_port(slave):
    drive, thread = slave
    faults = drive.emulator.faults
    port = _port(thread.url)
    with _connect(port) as sock:
        faults.link_changed.clear()
        faults.down = True
        assert faults.link_changed.wait(WAIT) and faults.link_is_down
        assert sock.recv(16) == b"", "the connection is closed"
    with pytest.raises(ConnectionRefusedError):
        _connect(port)
    faults.link_changed.clear()
    faults.down = False
    assert faults.link_changed.wait(WAIT) and not faults.link_is_down
    with _connect(port) as sock:
        sock.sendall(mbap(FC3, 3))
        assert _reply(sock)[:2] == b"\x00\x03"
