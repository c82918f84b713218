"""Executor overhead per cycle, excluding the program, beside a bare loop doing the same I/O calls.

Both run a no-op program against a no-op transport on the simulated clock, in
this process, so the difference is what the executor's bookkeeping costs:
scaling stages, statistics, overrun policy, watchdog, housekeeping.

    python -m benchmarks.bench_executor [--cycles 200000]
"""

from __future__ import annotations

import argparse
import statistics
import time

from rtctl.control.program import Program
from rtctl.image import ProcessImage
from rtctl.profile.schema import Channel
from rtctl.scaling.linear import InputStage, OutputStage
from rtctl.scan.clock import SimulatedClock
from rtctl.scan.executor import Executor
from rtctl.transports.base import Status, Transport


class NullTransport(Transport):
    name = "null"

    def _open(self):
        pass

    def _close(self):
        pass

    def _read(self, t, raw_inputs):
        return Status.OK

    def _write(self, t, raw_outputs):
        return Status.OK


class NullProgram(Program):
    kind = "null"

    def bind(self, image):
        pass

    def scan(self, t, dt, image):
        return None


def executor_run(cycles: int) -> tuple[float, float]:
    """(wall, process CPU) µs per cycle (on the simulated clock the executor keeps no cycle CPU histogram)."""
    names_in, names_out = ["a", "b", "c", "d"], ["u"]
    transport = NullTransport(names_in, names_out)
    executor = Executor(period_s=1e-3, clock=SimulatedClock(), transport=transport, program=NullProgram(),
                        image=ProcessImage(names_in, names_out),
                        input_stage=InputStage([Channel(name=n) for n in names_in]),
                        output_stage=OutputStage([Channel(name="u", limits=(-1.0, 1.0))]), max_cycles=cycles)
    transport.open()
    c0, t0 = time.process_time(), time.perf_counter()
    executor.run()
    return (time.perf_counter() - t0) / cycles * 1e6, (time.process_time() - c0) / cycles * 1e6


def bare_loop(cycles: int) -> tuple[float, float]:
    """The same read / program / write calls with no bookkeeping: (wall, process CPU) µs per cycle."""
    names_in, names_out = ["a", "b", "c", "d"], ["u"]
    transport = NullTransport(names_in, names_out)
    transport.open()
    program = NullProgram()
    image = ProcessImage(names_in, names_out)
    clock = SimulatedClock()
    c0, t0 = time.process_time(), time.perf_counter()
    for n in range(cycles):
        clock.sleep_until_ns(n * 1_000_000)
        transport.read(n * 1e-3, image.raw_inputs)
        program.scan(n * 1e-3, 1e-3, image)
        transport.write(n * 1e-3, image.raw_outputs)
    return (time.perf_counter() - t0) / cycles * 1e6, (time.process_time() - c0) / cycles * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=200_000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    walls, bare = [], []
    for _ in range(args.repeats):  # alternating, so load from other jobs spreads over both
        walls.append(executor_run(args.cycles))
        bare.append(bare_loop(args.cycles))
    for i, kind in enumerate(("wall", "CPU")):
        ours = statistics.median(w[i] for w in walls)
        theirs = statistics.median(b[i] for b in bare)
        print(f"{kind}: executor {ours:.2f} µs/cycle (target <= 5 µs), bare loop (same I/O calls, no bookkeeping) "
              f"{theirs:.2f} µs/cycle; bookkeeping {ours - theirs:.2f} µs/cycle, ratio {ours / theirs:.2f}")


if __name__ == "__main__":
    main()
