"""Cost per call of rtctl's blocks beside a bare Python method call, and the PID beside simple-pid 2.x.

Side by side in one process, interleaved in rounds so host stalls hit all
alike.  Each figure is the time of a loop of calls over prepared inputs minus
the time of the same loop doing nothing (so the loop and the argument
unpacking are not counted), per call, the best (least disturbed) round:

* every timer, edge, latch and counter against a bare method call with the
  same arguments (``def update(self, a, b): return a``); target <= 3x;
* the PID block with output limits and anti-windup (clamping, and
  back-calculation) against simple-pid's ``PID`` with the same gains and
  output limits called as ``pid(y, dt=h)``; target >= 2x faster.

    python -m benchmarks.bench_blocks [--rounds 15] [--calls 20000]

Timings belong here, never in a test (tests/blocks asserts allocation, not time).
"""

from __future__ import annotations

import argparse
import math
import time

from rtctl.blocks import CTD, CTU, CTUD, F_TRIG, RS, SR, TOF, TON, TP, Pid, R_TRIG

H = 0.01


class Bare:
    """The baseline: a method that does nothing but return, one per arity."""

    __slots__ = ()

    def one(self, a):
        return a

    def two(self, a, b):
        return a

    def three(self, a, b, c):
        return a

    def four(self, a, b, c, d):
        return a


def _loop1(f, inputs):
    for (a,) in inputs:
        f(a)


def _loop2(f, inputs):
    for a, b in inputs:
        f(a, b)


def _loop3(f, inputs):
    for a, b, c in inputs:
        f(a, b, c)


def _loop4(f, inputs):
    for a, b, c, d in inputs:
        f(a, b, c, d)


def _empty1(f, inputs):
    for (a,) in inputs:
        pass


def _empty2(f, inputs):
    for a, b in inputs:
        pass


def _empty3(f, inputs):
    for a, b, c in inputs:
        pass


def _empty4(f, inputs):
    for a, b, c, d in inputs:
        pass


LOOPS = {1: _loop1, 2: _loop2, 3: _loop3, 4: _loop4}
EMPTY = {1: _empty1, 2: _empty2, 3: _empty3, 4: _empty4}


def cases(calls: int) -> dict[str, tuple[object, list[tuple]]]:
    """Name -> (callable, its argument tuples) for the logic blocks and both PIDs."""
    k = range(calls)
    square = [(i % 40 < 25, i * H) for i in k]
    clock = [(i % 6 < 3,) for i in k]
    latch = [(i % 7 == 0, i % 11 == 0) for i in k]
    count = [(i % 10 < 5, i % 5000 == 0) for i in k]  # a 10 Hz pulse train on a 10 ms scan, reset now and then
    return {
        "TON": (TON(0.2).update, square),
        "TOF": (TOF(0.2).update, square),
        "TP": (TP(0.2).update, square),
        "R_TRIG": (R_TRIG().update, clock),
        "F_TRIG": (F_TRIG().update, clock),
        "SR": (SR().update, latch),
        "RS": (RS().update, latch),
        "CTU": (CTU(30000).update, count),
        "CTD": (CTD(30000).update, count),
        "CTUD": (CTUD(30000).update, [(i % 10 < 5, i % 14 < 7, i % 5000 == 0, False) for i in k]),
        "CTUD, an edge every scan (worst)": (CTUD(30000).update,
                                              [(i % 2 == 0, i % 2 == 1, i % 5000 == 0, False) for i in k]),
    }


def pid_cases(calls: int):
    """The PID block (clamping, back-calculation) and simple-pid, same gains and limits, same measurements."""
    from simple_pid import PID as SimplePid

    kp, ki, kd, low, high = 2.0, 4.0, 0.05, -1.0, 1.0
    ys = [0.8 * math.sin(0.003 * i) for i in range(calls)]
    clamping = Pid(form="parallel", proportional_gain=kp, integral_gain=ki, derivative_gain=kd,
                   output_low=low, output_high=high, anti_windup="clamping")
    back = Pid(form="parallel", proportional_gain=kp, integral_gain=ki, derivative_gain=kd,
               output_low=low, output_high=high, anti_windup="back-calculation", tracking_time=0.25)
    simple = SimplePid(kp, ki, kd, setpoint=0.5, sample_time=None, output_limits=(low, high))
    args = [(0.5, y, H) for y in ys]
    return {
        "PID block, clamping": (clamping.update, args),
        "PID block, back-calculation": (back.update, args),
        "simple-pid 2.x": (simple, [(y, H) for y in ys]),  # pid(y, dt): its own call, no wrapper
    }


def time_loop(f, inputs, loops=LOOPS) -> int:
    loop = loops[len(inputs[0])]
    t0 = time.perf_counter_ns()
    loop(f, inputs)
    return time.perf_counter_ns() - t0


def measure(named: dict, rounds: int) -> dict[str, tuple[float, float, float]]:
    """Per callable: (net ns per call, net ns of the bare method call with its arity, ratio).

    Each loop (the block's, the bare call's, the empty one) is timed once per round, back to back; its
    best round is taken (on a shared machine a stall only ever adds time) and the empty loop's best is
    subtracted from the other two."""
    bare = Bare()
    baselines = {1: bare.one, 2: bare.two, 3: bare.three, 4: bare.four}
    best: dict[str, list[float]] = {name: [math.inf] * 3 for name in named}
    for _ in range(rounds):
        for name, (f, inputs) in named.items():
            loops = best[name]
            loops[0] = min(loops[0], time_loop(None, inputs, EMPTY))
            loops[1] = min(loops[1], time_loop(f, inputs))
            loops[2] = min(loops[2], time_loop(baselines[len(inputs[0])], inputs))
    figures = {}
    for name, (empty, block, base) in best.items():
        n = len(named[name][1])
        cost, base_cost = (block - empty) / n, (base - empty) / n
        figures[name] = (cost, base_cost, cost / base_cost)
    return figures


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=15)
    parser.add_argument("--calls", type=int, default=20000)
    args = parser.parse_args()
    logic = cases(args.calls)
    figures = measure(logic, args.rounds)
    print(f"ns per call, net of the loop; best of {args.rounds} interleaved rounds of {args.calls} calls "
          "(measured under the shared machine's load)")
    print(f"{'block':<34}{'ns/call':>9}{'bare ns':>9}{'ratio':>8}   target <= 3x")
    for name, (cost, base, ratio) in figures.items():
        print(f"{name:<34}{cost:>9.1f}{base:>9.1f}{ratio:>7.2f}x")
    print(f"largest ratio: {max(ratio for _, _, ratio in figures.values()):.2f}x")
    pids = pid_cases(args.calls)
    figures = measure(pids, args.rounds)
    simple = figures["simple-pid 2.x"][0]
    print()
    print(f"{'PID, output limits, dt passed in':<34}{'ns/call':>9}{'speed-up':>10}   target >= 2x")
    for name, (cost, _, _) in figures.items():
        print(f"{name:<34}{cost:>9.1f}{simple / cost:>9.2f}x")


if __name__ == "__main__":
    main()
