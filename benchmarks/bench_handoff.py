"""The scan's per-cycle hand-off with the log, the HMI and the dashboard on: today's keepers against the ring.

Side by side in one process, on quanser-rip's own program and process image,
rounds alternated (best of each):

``keepers``   what the scan called per cycle before the housekeeping process:
              ``Recorder.on_cycle`` (every column, one pack into its ring; its
              drain thread running), ``HmiServer.on_cycle`` (the test map's
              mapped values under a sequence counter) and ``WebDashboard.on_cycle``
              (7 trend signals into its FeedRing), as bare housekeepers with
              their rings, without their processes;
``handoff``   :class:`rtctl.scan.handoff.Handoff`'s ``on_cycle`` with a live
              housekeeping process reading the ring: one ``struct.pack_into``
              of the row (every input, output, trace signal, written value, the
              cycle's figures), the compare of the stats' change count (the
              counters, GC figures and online parameters go to the changes ring
              only in a cycle they changed in: none here), the request compare,
              and every 100th cycle the heartbeat check;
``nothing``   a housekeeper whose on_cycle does nothing: the loop's own cost, for
              the net figures (each mode minus it).

    python -m benchmarks.bench_handoff [--calls 200000] [--rounds 3] [--cpu]

``--cpu`` times the benchmark thread's CPU time instead of wall time: on a
host loaded by other jobs it leaves out the time they took the CPU away (the
reader's cache traffic on the other core still counts).
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

from rtctl.log.recorder import Recorder
from rtctl.profile.loader import load_profile
from rtctl.scaling.linear import InputStage, OutputStage
from rtctl.scan.clock import MonotonicClock
from rtctl.scan.executor import Executor
from rtctl.scan.handoff import Handoff
from rtctl.scan.runtime import build_program, new_image
from rtctl.web.dashboard import WebDashboard
from rtctl.web.feed import ROW_HEAD, FeedRing


def _executor(profile):
    program, image = build_program(profile), new_image(profile)
    program.bind(image)
    return Executor(period_s=profile.scan.period, clock=MonotonicClock(), transport=None, program=program,
                    image=image, input_stage=InputStage(profile.io.inputs), output_stage=OutputStage(profile.io.outputs))


def _keepers(executor, workdir: Path) -> list:
    """The log, HMI and web housekeepers' scan-side parts, as the scan process ran them."""
    from rtctl.hmi.server import HmiServer

    recorder = Recorder(workdir / "bench.rlog")
    recorder.start(executor)
    hmi = HmiServer.__new__(HmiServer)          # the hand-off alone: no endpoint, no bridge
    values = executor.image.inputs + executor.image.outputs
    hmi._seq, hmi._slots = 0, tuple((executor.image.inputs, i) for i in range(len(executor.image.inputs)))
    hmi._snapshot = [0.0] * len(hmi._slots)
    web = WebDashboard.__new__(WebDashboard)
    web.ring, web._executor = FeedRing(len(ROW_HEAD) + 7, 4096), executor
    web._slots = tuple((values, i % len(values)) for i in range(7))
    return [recorder, hmi, web]


class _Nothing:
    def on_cycle(self, n, t, image, program) -> None:
        pass


def _per_cycle(calls: int, image, program, keepers, clock=time.perf_counter_ns) -> float:
    """ns per cycle (of ``clock``) of calling every keeper's on_cycle."""
    start = clock()
    for n in range(calls):
        t = n * 1e-3
        for keeper in keepers:
            keeper.on_cycle(n, t, image, program)
    return (clock() - start) / calls


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=200_000)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--cpu", action="store_true", help="time the thread's CPU time, not wall time")
    args = parser.parse_args(argv)
    clock = time.thread_time_ns if args.cpu else time.perf_counter_ns
    profile = load_profile("quanser-rip")
    with tempfile.TemporaryDirectory() as tmp:
        old = _executor(profile)
        keepers = _keepers(old, Path(tmp))
        new = _executor(profile)
        link = Handoff(dataclasses.replace(profile, hmi=None, web=None), {"controller": profile.controller})
        link.start(new)
        best = {"keepers": float("inf"), "handoff": float("inf"), "nothing": float("inf")}
        try:
            for _ in range(args.rounds):
                best["keepers"] = min(best["keepers"], _per_cycle(args.calls, old.image, old.program, keepers, clock))
                best["handoff"] = min(best["handoff"], _per_cycle(args.calls, new.image, new.program, [link], clock))
                best["nothing"] = min(best["nothing"], _per_cycle(args.calls, new.image, new.program, [_Nothing()],
                                                                  clock))
            width, lost = link.ring.width, link.ring.header[0] - link.ring.header[1]
        finally:
            link.stop()
            keepers[0].stop()
    print(f"quanser-rip ({len(old.image.inputs)} inputs, {len(old.image.outputs)} outputs, "
          f"{len(old.program.trace)} trace signals), best of {args.rounds} x {args.calls} cycles, "
          f"ns per cycle ({'thread CPU' if args.cpu else 'wall'} time):")
    net = {mode: best[mode] - best["nothing"] for mode in ("keepers", "handoff")}
    print(f"  keepers (Recorder + HmiServer + WebDashboard on_cycle): {best['keepers']:7.0f}  net {net['keepers']:6.0f}")
    print(f"  handoff (one {width}-column row into shared memory):   {best['handoff']:7.0f}  net {net['handoff']:6.0f}"
          f"   net ratio {net['handoff'] / net['keepers']:.2f}")
    print(f"  nothing (the loop alone):                               {best['nothing']:7.0f}"
          f"   (rows not yet taken by the housekeeping process at the end: {lost})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
