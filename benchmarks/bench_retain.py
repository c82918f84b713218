"""What writing the retain file at every online change costs the scan: wake-up latency at 1 kHz, side by side.

Two modes, alternated (A B A B) in this process so that drift of the shared VM
spreads over both: the HMI server with a client process that writes the gain
as fast as the server forwards writes (50 a second), without a retain section
(``plain``) and with one (``retain``: every applied change is written, fsync
and rename included, by the HMI bridge thread before the client is answered).
Reported: wake-up latency median / p99 / p99.9 / max, overruns, changes
applied and retain writes per run, each latency figure of ``retain`` as a
ratio to ``plain``; and, apart from the scan, the cost of one write
(:meth:`RetainStore.save`) in wall time and in CPU time of the writing thread
(the part that may hold the interpreter lock: fsync and rename release it).

    python -m benchmarks.bench_retain [--seconds 4] [--rounds 2]
"""

from __future__ import annotations

import argparse
import logging
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from rtctl.hmi.server import HmiServer
from rtctl.profile.loader import load_profile
from rtctl.retain.store import RetainStore
from tests.hmi.harness import PROFILE, ProportionalProgram, Run, wait_for

ROOT = Path(__file__).resolve().parents[1]
NAMES = ["gain", "setpoint", "enable"]
#: the operator's client: writes the gain back and forth until its time is up, prints the writes answered
WRITER = """
import sys, time
from pymodbus.client import ModbusTcpClient
client = ModbusTcpClient("127.0.0.1", port=int(sys.argv[1]), timeout=5)
client.connect()
end, n = time.monotonic() + float(sys.argv[2]), 0
while time.monotonic() < end:
    words = ModbusTcpClient.convert_to_registers(3.0 + n % 2, ModbusTcpClient.DATATYPE.FLOAT32)
    n += not client.write_registers(100, words).isError()
    time.sleep(0.02)
print(n)
"""


def one_run(profile, mode: str, seconds: float, state: Path) -> dict:
    program = ProportionalProgram()
    server = HmiServer(profile.hmi, where="bench")
    server.audit = open(os.devnull, "w")
    run = Run([server], profile=profile, program=program, duration=seconds)
    store = RetainStore(profile, "hold", program) if mode == "retain" else None
    with run:
        if store is not None:
            store.attach(run.executor)
        wait_for(lambda: server.port is not None, what="server")
        writer = subprocess.run([sys.executable, "-c", WRITER, str(server.port), str(seconds - 0.5)],
                                capture_output=True, text=True, cwd=ROOT, timeout=120)
        run.thread.join(seconds + 30)
    server.audit.close()
    stats = run.executor.stats
    return {"mode": mode, "cycles": stats.cycles, "overruns": stats.overruns,
            **{k: stats.latency.percentile(p) / 1e3 for k, p in (("p50", 50), ("p99", 99), ("p99.9", 99.9))},
            "max": stats.latency.maximum / 1e3, "changes": int(writer.stdout.strip() or 0),
            "writes": store.writes if store is not None else 0}


def write_cost(profile, count: int = 200) -> tuple[float, float]:
    """Median wall and thread-CPU time of one retain write, µs (no scan running)."""
    program = ProportionalProgram()
    store = RetainStore(profile, "hold", program)
    walls, cpus = [], []
    for n in range(count):
        program.values["gain"] = 3.0 + n % 2
        w0, c0 = time.perf_counter_ns(), time.thread_time_ns()
        store.save(program, n, "online change")
        cpus.append((time.thread_time_ns() - c0) / 1e3)
        walls.append((time.perf_counter_ns() - w0) / 1e3)
    return statistics.median(walls), statistics.median(cpus)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=4.0)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--period", default="1 ms")
    args = parser.parse_args(argv)
    logging.getLogger("rtctl.hmi").setLevel(logging.ERROR)
    with tempfile.TemporaryDirectory() as state:
        os.environ["RTCTL_STATE_DIR"] = state
        profile = load_profile(str(PROFILE), overrides={"scan": {"period": args.period},
                                                        "retain": {"names": NAMES}})
        results: dict[str, list[dict]] = {"plain": [], "retain": []}
        for _ in range(args.rounds):
            for mode in results:
                results[mode].append(one_run(profile, mode, args.seconds, Path(state)))
        wall, cpu = write_cost(profile)
    print(f"wake-up latency at {profile.scan.period * 1e3:g} ms with an HMI client writing the gain, "
          f"{args.rounds} x {args.seconds:g} s per mode (µs)")
    print(f"{'mode':<8}{'median':>9}{'p99':>9}{'p99.9':>9}{'max':>9}{'overruns':>10}{'changes':>9}{'writes':>8}")
    for mode, runs in results.items():
        for r in runs:
            print(f"{mode:<8}{r['p50']:>9.1f}{r['p99']:>9.1f}{r['p99.9']:>9.1f}{r['max']:>9.1f}"
                  f"{r['overruns']:>10d}{r['changes']:>9d}{r['writes']:>8d}")
    base = {k: statistics.median(r[k] for r in results["plain"]) for k in ("p50", "p99", "p99.9", "max")}
    mine = {k: statistics.median(r[k] for r in results["retain"]) for k in base}
    print("retain / plain (median of the rounds): " + "  ".join(
        f"{k} {mine[k] / base[k]:.2f}x" for k in base if base[k] > 0))
    print(f"one retain write, no scan running (median of 200): {wall:.0f} µs wall, {cpu:.0f} µs CPU of the writer")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
