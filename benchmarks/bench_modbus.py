"""One Modbus TCP FC23 exchange, side by side: the raw-socket floor, rtctl's client, pyModbusTCP's client.

Loopback only (127.0.0.1).  Each server is its own process; this process is
the client side.  Measured in one run, in interleaved blocks whose order
rotates by one variant per block (so every variant sees the same host
conditions and each position equally often), one FC23 request per exchange, the
cp1h-cart register map (read 6 registers, write 4):

(a) floor: a raw socket sends prebuilt FC23 request bytes and reads the
    reply from the raw server, a minimal process that answers every request
    with prebuilt reply bytes (only the transaction id copied in);
(b) rtctl's client against the raw server: the real transport's exchange
    (``read`` + ``write`` of one scan, as ``rtctl run --io`` builds it);
(c) pyModbusTCP's client against the raw server
    (``write_read_multiple_registers``);
(d) rtctl's client against the emulator (``rtctl hil serve``: its own
    synchronous Modbus TCP slave, ``hil/modbus_tcp.py``, and the plant);
(e) pyModbusTCP's client against the emulator.

Ratios (of medians): (b)/(a) the client's cost over the floor, (d)/(e) rtctl
against pyModbusTCP on the emulator, (d)/(b) the emulator against the raw
server with the same client, and (d)/(a) the emulator path against the floor.

    python -m benchmarks.bench_modbus [--exchanges 3000] [--blocks 10] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import socket
import struct
import subprocess
import sys
import time

from benchmarks.bench_links import _relaxed, _serve, _summary
from rtctl.commands.arguments import whole
from rtctl.profile.loader import load_profile
from rtctl.scan.runtime import build_transport

#: the raw server: one process, select over its connections, each request answered with the prebuilt reply for
#: its function code (argv[1]: JSON {function code: reply hex}); prints "READY port"
RAW_SERVER = r"""
import json, select, socket, sys
replies = {int(k): bytes.fromhex(v) for k, v in json.loads(sys.argv[1]).items()}
listener = socket.socket()
listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
listener.bind(("127.0.0.1", 0))
listener.listen()
print("READY", listener.getsockname()[1], flush=True)
buffers = {}
while True:
    for sock in select.select([listener, *buffers], [], [])[0]:
        if sock is listener:
            conn = listener.accept()[0]
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            buffers[conn] = b""
            continue
        data = sock.recv(4096)
        if not data:
            del buffers[sock]
            sock.close()
            continue
        data = buffers[sock] + data
        while len(data) >= 8 and len(data) >= 6 + int.from_bytes(data[4:6], "big"):
            n = 6 + int.from_bytes(data[4:6], "big")
            sock.sendall(data[:2] + replies[data[7]][2:])
            data = data[n:]
        buffers[sock] = data
"""


def _frames(transport) -> tuple[bytes, dict[int, bytes]]:
    """The FC23 request the transport sends each scan and the raw server's reply per function code (MBAP included)."""
    rb, wb = transport.read_block, transport.write_block
    unit = transport.params.device_id

    def mbap(pdu: bytes) -> bytes:
        return struct.pack(">HHHB", 1, 0, len(pdu) + 1, unit) + pdu

    request = mbap(transport._fc23())
    replies = {23: mbap(bytes((23, 2 * rb.count)) + bytes(2 * rb.count)),
               16: mbap(struct.pack(">BHH", 16, wb.start, wb.count)),
               3: mbap(struct.pack(">BBH", 3, 2, 0x0021)),   # the status word read at close: disabled
               6: b""}
    timeout = transport.params.comm_timeout
    if timeout is not None:
        replies[6] = mbap(struct.pack(">BHH", 6, timeout.address, timeout.counts()))
    return request, replies


def _raw_server(replies: dict[int, bytes]) -> tuple[subprocess.Popen, int]:
    argument = json.dumps({str(k): v.hex() for k, v in replies.items() if v})
    process = subprocess.Popen([sys.executable, "-c", RAW_SERVER, argument], stdout=subprocess.PIPE, text=True)
    line = process.stdout.readline()
    if not line.startswith("READY "):
        process.kill()
        raise RuntimeError(f"raw server did not start: {line!r}")
    return process, int(line.split()[1])


def _raw_client(port: int, request: bytes, reply_length: int):
    """(a): prebuilt request bytes out, the reply read into a preallocated buffer; returns the timed loop."""
    sock = socket.create_connection(("127.0.0.1", port))
    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    buffer = memoryview(bytearray(reply_length))

    def loop(count: int) -> list[float]:
        clock, times, send, recv_into = time.perf_counter, [], sock.sendall, sock.recv_into
        for _ in range(count):
            t0 = clock()
            send(request)
            got = 0
            while got < reply_length:
                got += recv_into(buffer[got:])
            times.append(clock() - t0)
        return times

    return loop, sock.close


def _rtctl_client(profile, url: str):
    """(b), (d): the transport ``rtctl run --io URL`` builds; one exchange is one scan's read + write."""
    transport = build_transport(profile, url + "?stale_cycles=1000000000")
    transport.open()
    raw_in = [0.0] * len(profile.io.inputs)
    from rtctl.scaling.linear import OutputStage

    raw_out = OutputStage(profile.io.outputs).safe_raw()

    def loop(count: int) -> list[float]:
        clock, times, read, write = time.perf_counter, [], transport.read, transport.write
        for k in range(count):
            t0 = clock()
            read(k * 1e-3, raw_in)
            write(k * 1e-3, raw_out)
            times.append(clock() - t0)
        return times

    return loop, transport


def _pymodbustcp_client(port: int, transport):
    """(c), (e): pyModbusTCP's FC23, same registers and values as rtctl's request."""
    from pyModbusTCP.client import ModbusClient

    client = ModbusClient(host="127.0.0.1", port=port, unit_id=transport.params.device_id, auto_open=True,
                          timeout=1.0)
    rb, wb = transport.read_block, transport.write_block
    words = list(transport._words)

    def loop(count: int) -> list[float]:
        clock, times, call = time.perf_counter, [], client.write_read_multiple_registers
        for _ in range(count):
            t0 = clock()
            if call(wb.start, words, rb.start, rb.count) is None:
                raise RuntimeError(f"pyModbusTCP: FC23 failed on port {port}: {client.last_error_as_txt}")
            times.append(clock() - t0)
        return times

    return loop, client.close


def run(exchanges: int, blocks: int) -> dict:
    profile = _relaxed(load_profile("cp1h-cart"))
    emulator, emulator_url = _serve("cp1h-cart", "modbus-tcp")
    emulator_port = int(emulator_url.rsplit(":", 1)[1].split("?")[0])
    closers = []
    raw = None
    try:
        rtctl_emulator, transport = _rtctl_client(profile, emulator_url)
        closers.append(transport.close)
        # the transport's own request after connect (its words: the enable), the one (a) and (c) send too
        request, replies = _frames(transport)
        raw, raw_port = _raw_server(replies)
        rtctl_raw, raw_transport = _rtctl_client(profile, f"modbus-tcp://127.0.0.1:{raw_port}")
        closers.append(raw_transport.close)
        loops = {"a": _raw_client(raw_port, request, len(replies[23])), "b": (rtctl_raw, None),
                 "c": _pymodbustcp_client(raw_port, transport), "d": (rtctl_emulator, None),
                 "e": _pymodbustcp_client(emulator_port, transport)}
        closers += [c for _, c in loops.values() if c is not None]
        for loop, _ in loops.values():
            loop(200)   # warm up
        for t in (transport, raw_transport):
            t.counts[:] = [0] * len(t.counts)
        times = {key: [] for key in loops}
        keys = list(loops)
        for block in range(blocks):
            # each block starts one variant later: the first variant on a server after the others' blocks pays for
            # its pause (with a fixed order (d) always followed the raw-server variants: d/e 1.03-1.09 against
            # 0.94-0.98 with (e) first, same tree)
            for key in keys[block % len(keys):] + keys[:block % len(keys)]:
                times[key] += loops[key][0](exchanges // blocks)
    finally:
        for close in closers:
            close()
        for process in (raw, emulator):
            if process is not None:
                process.terminate()
                process.wait(timeout=10)
        # rtctl's non-OK scans (a host stall beyond the 5 ms budget is a timeout), counted after the warm-up
        counts = {"b": raw_transport.counts, "d": transport.counts}
    summary = {key: _summary(values, counts.get(key, [0])) for key, values in times.items()}
    p50 = {key: s["p50_us"] for key, s in summary.items()}
    return {"exchanges": summary,
            "ratios": {"rtctl_raw_over_floor (b/a)": p50["b"] / p50["a"],
                       "pyModbusTCP_raw_over_floor (c/a)": p50["c"] / p50["a"],
                       "rtctl_over_pyModbusTCP_on_emulator (d/e)": p50["d"] / p50["e"],
                       "emulator_over_raw_server_rtctl_client (d/b)": p50["d"] / p50["b"],
                       "emulator_over_floor (d/a)": p50["d"] / p50["a"]}}


LABELS = {"a": "(a) raw client -> raw server (floor)", "b": "(b) rtctl -> raw server",
          "c": "(c) pyModbusTCP -> raw server", "d": "(d) rtctl -> emulator", "e": "(e) pyModbusTCP -> emulator"}


def format_table(result: dict) -> str:
    lines = [f"{'FC23 exchange, loopback, servers in their own processes':<44}{'p50 µs':>9}{'p99 µs':>9}{'max µs':>10}"]
    for key, s in result["exchanges"].items():
        status = " ".join(f"{k}={v}" for k, v in s["status"].items())
        lines.append(f"{LABELS[key]:<44}{s['p50_us']:>9.1f}{s['p99_us']:>9.1f}{s['max_us']:>10.0f}  {status}")
    lines += [f"{name}: {ratio:.2f} (p50)" for name, ratio in result["ratios"].items()]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--exchanges", type=whole(1), default=3000, help="per variant, in --blocks interleaved blocks")
    parser.add_argument("--blocks", type=whole(1), default=10)
    parser.add_argument("--json", metavar="FILE")
    args = parser.parse_args()
    if args.exchanges < args.blocks:
        parser.error(f"--exchanges {args.exchanges} is fewer than --blocks {args.blocks}: every block needs one")
    result = run(args.exchanges, args.blocks)
    print(format_table(result))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as handle:
            json.dump(result, handle, indent=2)


if __name__ == "__main__":
    main()
