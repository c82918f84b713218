"""Modbus links under timing faults: what a slow drive and late replies cost, counted, side by side.

``rtctl hil serve`` (cp1h-cart's drive) with a timing fault and ``rtctl run
--io URL`` as processes on loopback, as in tests/hil/test_slow_drive.py, each
case with a fault-free run on the same link first as the baseline:

* ``slow``: every reply 20 ms late (``--latency 0.02``), a drive slower than
  the 5 ms (TCP) / 8 ms (RTU) I/O budget of the 10 ms scan;
* ``late``: every 10th reply 10 ms later than usual (``--late-every 10
  --late-by 0.01``), after the master's timeout.

Per run: bad I/O cycles of all cycles, the I/O counts (``late`` = replies
discarded because their request had timed out), the fault (if any), the
disable at close (confirmed or not) and the emulated drive's final state.
Figures are counts, not times.

    python -m benchmarks.bench_timing_faults [--duration 3] [--json FILE]
"""

from __future__ import annotations

import argparse
import json

from rtctl_hil.closed_loop import run_closed_loop
from rtctl_hil.faults import FaultPlan

CASES = {"none": FaultPlan(), "slow": FaultPlan(latency=0.02), "late": FaultPlan(late_every=10, late_by=0.01)}


def measure(link: str, case: str, duration: float) -> dict:
    loop = run_closed_loop("cp1h-cart", link, duration, CASES[case])
    stats = loop.stats
    return {"link": link, "case": case, "exit": loop.returncode, "cycles": stats.get("stats", {}).get("cycles"),
            "bad_io_cycles": stats.get("stats", {}).get("io_bad_cycles"), "io": stats.get("io_status"),
            "fault": stats.get("fault"), "disable": (stats.get("disable") or {}).get("text"),
            "confirmed": (stats.get("disable") or {}).get("confirmed"),
            "drive_enabled_after": loop.emulator.get("enabled"),
            "late_made": loop.emulator.get("faults", {}).get("late")}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=3.0)
    parser.add_argument("--json")
    args = parser.parse_args()
    rows = [measure(link, case, args.duration) for link in ("modbus-tcp", "modbus-rtu") for case in CASES]
    for row in rows:
        print(f"{row['link']:10} {row['case']:5} exit {row['exit']}  bad {row['bad_io_cycles']}/{row['cycles']}  "
              f"I/O {row['io']}  drive made late {row['late_made']}  fault: {row['fault']}  "
              f"disable confirmed: {row['confirmed']}  drive enabled after: {row['drive_enabled_after']}")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as handle:
            json.dump(rows, handle, indent=2)


if __name__ == "__main__":
    main()
