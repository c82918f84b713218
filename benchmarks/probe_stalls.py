"""Who held the scan up: per-thread scheduler figures of a running ``rtctl run`` at each stall of its scan.

An outside observer, so the run under test keeps its threads: this process
raises itself to SCHED_FIFO ``--priority`` (above the scan's 80) and every
``--sample`` s reads, for every thread of process ``PID``,
``/proc/PID/task/TID/schedstat`` (CPU time and run-queue wait, ns), the state
from ``stat`` and, while the scan is stalled, the kernel function it sleeps in
(``wchan``: ``futex_*`` is a wait for the interpreter lock, ``*nanosleep`` the
scan's own sleep), plus the host's steal time (/proc/stat).  The scan is
the main thread (TID = PID), SCHED_FIFO while its loop runs; it runs every period, so ``--stall`` s
without any CPU time of it while it is SCHED_FIFO is a stall.  For each stall it prints one line: its length,
the scan's states and wait channels, the steal time, and each other thread's
CPU time, run-queue wait and states during it.  With ``--dump``, a stall still
going after 20 ms starts ``py-spy dump --native --nonblocking`` on the run
(SCHED_FIFO 70, below the scan) and prints which thread holds the GIL.

    python -m benchmarks.probe_stalls PID [--stall 0.005] [--sample 0.001] [--dump] [--names]

Threads are looked for again every 0.2 s (the run starts its own after a while); ``--names`` names them
from a ``py-spy dump``, else they are shown by TID.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import time
from pathlib import Path

from rtctl.scan.stats import StealMeter

#: the venv's py-spy beside this interpreter, else the one on PATH
PY_SPY = next((str(p) for p in (Path(sys.executable).with_name("py-spy"),) if p.exists()), "py-spy")


def _pread(fd: int) -> bytes:
    return os.pread(fd, 512, 0)


class Task:
    """One thread of the observed process: its open /proc files and the last reading."""

    def __init__(self, pid: int, tid: int, name: str) -> None:
        base = f"/proc/{pid}/task/{tid}/"
        self.tid, self.name = tid, name
        self.sched = os.open(base + "schedstat", os.O_RDONLY)
        self.stat = os.open(base + "stat", os.O_RDONLY)
        self.wchan = os.open(base + "wchan", os.O_RDONLY)
        self.run_ns = self.wait_ns = 0

    def read(self) -> tuple[int, int, str, int, int]:
        """CPU time (ns), run-queue wait (ns), state letter, CPU it last ran on, scheduling policy (1: FIFO)."""
        run, wait, _ = _pread(self.sched).split()
        fields = _pread(self.stat).rsplit(b")", 1)[1].split()
        return int(run), int(wait), fields[0].decode(), int(fields[36]), int(fields[38])

    def channel(self) -> str:
        return _pread(self.wchan).decode(errors="replace") or "-"

    def close(self) -> None:
        for fd in (self.sched, self.stat, self.wchan):
            os.close(fd)


def thread_names(pid: int) -> dict[int, str]:
    """TID -> Python thread name, from ``py-spy dump`` (its ``Thread TID (state): "name"`` lines)."""
    out = subprocess.run([PY_SPY, "dump", "--pid", str(pid), "--nonblocking"], capture_output=True, text=True,
                         timeout=30).stdout
    return {int(tid, 0): name for tid, name in re.findall(r'Thread (0x[0-9A-Fa-f]+|\d+) \([^)]*\): "([^"]*)"', out)}


def gil_holder(pid: int) -> str:
    """The ``py-spy dump --native`` lines naming the thread that holds the GIL, and their top frames."""
    out = subprocess.run(["chrt", "-f", "70", PY_SPY, "dump", "--pid", str(pid), "--native", "--nonblocking"],
                         capture_output=True, text=True, timeout=30).stdout
    blocks = out.split("\nThread ")
    held = [b for b in blocks if "gil" in b.split("\n", 1)[0]]
    lines = (" / ".join(line.strip() for line in block.splitlines()[:4]) for block in held)
    return " | ".join(lines) or "no thread holds the GIL"


def _refresh(pid: int, tasks: dict[int, Task], names: bool) -> None:
    """Add the threads started since the last look (named by py-spy when ``names``), drop the ended ones."""
    current = {int(entry) for entry in os.listdir(f"/proc/{pid}/task")}
    for tid in set(tasks) - current:
        tasks.pop(tid).close()
    new = current - set(tasks)
    known = thread_names(pid) if names and new - {pid} else {}
    for tid in new:
        try:
            tasks[tid] = Task(pid, tid, "scan" if tid == pid else known.get(tid, str(tid)))
        except OSError:
            pass


def _read_all(tasks: dict[int, Task]) -> dict[int, tuple[int, int, str, int, int]]:
    readings = {}
    for tid, task in tasks.items():
        try:
            readings[tid] = task.read()
        except (OSError, ValueError):
            pass                                      # a thread that just ended
    return readings


def observe(pid: int, stall_s: float, sample_s: float, dump: bool, names: bool, out=sys.stdout) -> int:
    """Sample until the process ends; one line per stall; returns the number of stalls."""
    tasks: dict[int, Task] = {}
    _refresh(pid, tasks, names)
    last_run, last_progress, looked = -1, time.monotonic_ns(), 0
    steal = StealMeter()
    stall = None          # (start ns, steal at start, {tid: (run, wait)} at start, {tid: states}, scan channels)
    stalls = 0
    dumped = None
    while True:
        readings = _read_all(tasks)
        if pid not in readings:
            break                                     # the run ended
        now = time.monotonic_ns()
        run = readings[pid][0]
        if run != last_run or readings[pid][4] != os.SCHED_FIFO:   # progress, or not in the real-time loop
            if stall is not None and now - stall[0] >= stall_s * 1e9:
                stalls += 1
                out.write(_stall_line(pid, stall, now, readings, tasks, dumped, steal.read_ns() or 0.0) + "\n")
                out.flush()
            stall, dumped = None, None
            last_run, last_progress = run, now
            if now - looked > 2e8:
                _refresh(pid, tasks, names)
                looked = time.monotonic_ns()
        elif now - last_progress >= 2e6:            # 2 ms without scan CPU time: watch closely
            if stall is None:
                stall = (last_progress, steal.read_ns() or 0.0, {t: r[:2] for t, r in readings.items()}, {}, set())
            for tid, reading in readings.items():
                stall[3].setdefault(tid, set()).add(reading[2])
            stall[4].add(tasks[pid].channel())
            if dump and dumped is None and now - last_progress >= 20e6:
                dumped = gil_holder(pid)
        time.sleep(sample_s)
    for task in tasks.values():
        task.close()
    steal.close()
    return stalls


def _stall_line(pid: int, stall, now: int, readings: dict, tasks: dict, dumped: str | None, steal_now: float) -> str:
    start, steal0, before, states, channels = stall
    scan_wait = (readings[pid][1] - before[pid][1]) / 1e6
    parts = [f"stall {(now - start) / 1e6:7.1f} ms  scan {'/'.join(sorted(states[pid]))} in "
             f"{','.join(sorted(channels))} on CPU {readings[pid][3]}, run-queue {scan_wait:.1f} ms  "
             f"steal {(steal_now - steal0) / 1e6:.0f} ms"]
    for tid, task in tasks.items():
        if tid == pid or tid not in before or tid not in readings:
            continue
        run = (readings[tid][0] - before[tid][0]) / 1e6
        wait = (readings[tid][1] - before[tid][1]) / 1e6
        if run > 0.05 or wait > 0.05:
            parts.append(f"{task.name}: cpu {run:.1f} ms, run-queue {wait:.1f} ms, {'/'.join(sorted(states[tid]))} "
                         f"on CPU {readings[tid][3]}")
    if dumped:
        parts.append(f"GIL (py-spy): {dumped}")
    return "; ".join(parts)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("pid", type=int)
    parser.add_argument("--stall", type=float, default=0.005, help="report stalls at least this long, s")
    parser.add_argument("--sample", type=float, default=0.001, help="sampling interval, s")
    parser.add_argument("--priority", type=int, default=90, help="this probe's SCHED_FIFO priority")
    parser.add_argument("--dump", action="store_true", help="py-spy dump of the GIL holder in stalls over 20 ms")
    parser.add_argument("--names", action="store_true", help="thread names from py-spy dump at the start")
    args = parser.parse_args(argv)
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(args.priority))
    except OSError as exc:
        print(f"probe_stalls: SCHED_FIFO {args.priority} refused ({exc.strerror}); sampling may miss stalls")
    print(f"probe_stalls: {observe(args.pid, args.stall, args.sample, args.dump, args.names)} stalls", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
