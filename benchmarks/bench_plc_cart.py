"""cp1h-cart's default flow per scan (swing-up rungs, zoning, two PID(190), sum, pulses), beside the seed's flow.

Both programs see the same recorded inputs: the angle words and cart
positions of a simulated 20 s run of the default flow from hanging (1.7 s of
swing-up, then balance), fed scan by scan in this process, interleaved in
rounds so host stalls hit both alike.  The seed's literal flow
(``plc-flow-seed``: one PID(190) per region) is the baseline; the ratio says
what the swing-up rungs and the second PID(190) cost.  The travel limit is
off in both (the recorded positions move no cart).

    python -m benchmarks.bench_plc_cart [--rounds 5]
    python -m benchmarks.bench_plc_cart --against DIR [--rounds 5] [--passes 10]

``--against DIR`` times the default flow of this tree beside the same flow of
another checkout (``git -C /work/main archive REV | tar -x -C DIR``): one
process per tree and round, alternating, on the same recorded inputs (a
warm-up pass, then ``--passes`` timed passes: one pass of 2,000 scans is
~10 ms, shorter than the host's own slow spells, which then decided a
process's whole figure), and reports both medians and their ratio (over every scan of every round; the
swing-up's and the balance's scans apart too), and the ratio round by round:
each round runs the two trees back to back, so that ratio is the one a host
slowing down between rounds moves least.

Budget: the 10 ms scan; a PLC-style program step should stay within ~10 µs median.
"""

from __future__ import annotations

import argparse
import inspect
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from rtctl.blocks.zoning import INVERTED
from rtctl.machines.cp1h_cart.cart_outcomes import HANGING
from rtctl.profile.loader import load_profile
from rtctl.scaling.linear import ChannelScaling
from rtctl.scan.runtime import build_program, new_image
from rtctl.scan.session import simulate


def recorded_inputs(profile) -> tuple[list[tuple[float, float]], int]:
    """(angle word, cart position m) per scan of a 20 s run of the default flow from hanging, as plain floats,
    and how many of those scans come before the catch (the swing-up's).

    The run's arrays hold numpy float64s (the cart positions); fed to a program they take CPython's generic,
    slower float operations at every step they reach (the in-process figures were ~1.5x those of
    ``--against``, whose workers have always read the inputs back from JSON as plain floats)."""
    result = simulate(profile, duration=20.0, initial=HANGING)
    channel = next(c for c in profile.io.inputs if c.name == "pendulum_angle")
    to_raw = ChannelScaling(channel.scaling, channel.name).to_raw
    inputs = [(float(to_raw(a)), float(x))
              for a, x in zip(result.inputs["pendulum_angle"], result.inputs["cart_position"])]
    return inputs, int(np.argmax(result.trace["region"] == INVERTED))


def prepared(profile, controller: str):
    program = build_program(profile, controller)
    image = new_image(profile)
    program.bind(image)
    program.input_rung.travel_limit = math.inf  # the recorded positions move no cart
    return program, image


def time_scans(program, image, inputs, dt) -> list[int]:
    raw, values = image.raw_inputs, image.inputs
    angle, position = program.angle_index, program.position_index
    scan, clock = program.scan, time.perf_counter_ns
    program.start(0.0)
    out = []
    t = 0.0
    for word, x in inputs:
        raw[angle] = word
        values[position] = x
        t0 = clock()
        scan(t, dt, image)
        out.append(clock() - t0)
        t += dt
    return out


#: what one process of one tree runs: this module's own prepared() and time_scans(), a warm-up pass, then
#: ``argv[2]`` timed passes; prints ns per scan, a list per pass (only rtctl APIs the previous tree has too)
_WORKER = "\n".join([
    "import json, math, sys, time",
    "from rtctl.profile.loader import load_profile",
    "from rtctl.scan.runtime import build_program, new_image",
    inspect.getsource(prepared), inspect.getsource(time_scans),
    "profile = load_profile('cp1h-cart')",
    "program, image = prepared(profile, 'plc-flow')",
    "inputs = json.load(open(sys.argv[1]))",
    "time_scans(program, image, inputs, profile.scan.period)",
    "ns = [time_scans(program, image, inputs, profile.scan.period) for _ in range(int(sys.argv[2]))]",
    "assert program.fault is None, program.fault",
    "print(json.dumps(ns))",
])


def against(profile, other: Path, rounds: int, passes: int) -> None:
    """The default flow of this tree and of ``other``, one process per tree and round, alternating, each timing
    ``passes`` passes over the recorded inputs."""
    here = Path(__file__).resolve().parents[1]
    trees = {"previous tree": other.resolve(), "this tree": here}
    times: dict[str, list[list[list[int]]]] = {name: [] for name in trees}   # per round, per pass, ns per scan
    inputs, swing = recorded_inputs(profile)
    with tempfile.TemporaryDirectory() as folder:
        recorded = Path(folder) / "inputs.json"
        recorded.write_text(json.dumps(inputs))
        for _ in range(rounds):
            for name, tree in trees.items():
                env = {**os.environ, "PYTHONPATH": str(tree)}
                result = subprocess.run([sys.executable, "-c", _WORKER, str(recorded), str(passes)], cwd=tree,
                                        env=env, capture_output=True, text=True, check=True)
                times[name].append(json.loads(result.stdout))
    print(f"cp1h-cart default flow (plc-flow) per scan, {rounds} alternating rounds per tree, {passes} passes over "
          f"the {len(inputs)} recorded scans in each (measured under the shared machine's load); swing-up: the "
          f"{swing} scans before the catch")
    print(f"{'tree':<34}{'median µs':>10}{'swing-up':>9}{'balance':>9}{'p99 µs':>9}{'max µs':>9}")
    rows = {name: figures([scans for round_ in runs for scans in round_], swing) for name, runs in times.items()}
    for name, (median, swung, balance, p99, worst) in rows.items():
        print(f"{name:<34}{median:>10.2f}{swung:>9.2f}{balance:>9.2f}{p99:>9.2f}{worst:>9.1f}   {trees[name]}")
    this, previous = rows["this tree"], rows["previous tree"]
    print(f"this / previous tree, median: {this[0] / previous[0]:.3f}x; swing-up scans' median: "
          f"{this[1] / previous[1]:.3f}x; balance scans' median: {this[2] / previous[2]:.3f}x")
    paired = sorted(figures(this_round, swing)[0] / figures(previous_round, swing)[0]
                    for this_round, previous_round in zip(times["this tree"], times["previous tree"]))
    print(f"round by round (each round's two processes back to back), this / previous median: "
          f"{statistics.median(paired):.3f}x median of {rounds}, {paired[0]:.3f}-{paired[-1]:.3f}x")


def figures(passes: list[list[int]], swing: int) -> tuple[float, float, float, float, float]:
    """Median, the swing-up scans' median (the first ``swing`` of each pass), the balance scans' median (the
    rest), p99 and max, µs."""
    ns = sorted(n for scans in passes for n in scans)
    swung = statistics.median(n for scans in passes for n in scans[:swing])
    balance = statistics.median(n for scans in passes for n in scans[swing:])
    return (statistics.median(ns) / 1e3, swung / 1e3, balance / 1e3, ns[min(len(ns) - 1, int(0.99 * len(ns)))] / 1e3,
            ns[-1] / 1e3)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--passes", type=int, default=10, help="with --against: timed passes per process")
    parser.add_argument("--against", type=Path, help="another checkout whose default flow to time beside this one")
    args = parser.parse_args()
    profile = load_profile("cp1h-cart")
    if args.against is not None:
        against(profile, args.against, args.rounds, args.passes)
        return
    inputs, swing = recorded_inputs(profile)
    dt = profile.scan.period
    programs = {name: prepared(profile, name) for name in ("plc-flow", "plc-flow-seed")}
    times: dict[str, list[list[int]]] = {name: [] for name in programs}
    for _ in range(args.rounds):
        for name, (program, image) in programs.items():
            times[name].append(time_scans(program, image, inputs, dt))
    for name, (program, _) in programs.items():
        assert program.fault is None, (name, program.fault)
    print(f"per scan, {args.rounds} x {len(inputs)} scans of a recorded swing-up + balance (measured under the "
          f"shared machine's load); swing-up: the {swing} scans before the catch")
    print(f"{'program':<34}{'median µs':>10}{'swing-up':>9}{'balance':>9}{'p99 µs':>9}{'max µs':>9}")
    rows = {name: figures(passes, swing) for name, passes in times.items()}
    for name, (median, swung, balance, p99, worst) in rows.items():
        print(f"{name:<34}{median:>10.2f}{swung:>9.2f}{balance:>9.2f}{p99:>9.2f}{worst:>9.1f}")
    ratio = rows["plc-flow"][0] / rows["plc-flow-seed"][0]
    print(f"default / seed flow, median: {ratio:.2f}x; budget 10 µs median of a 10 ms scan")


if __name__ == "__main__":
    main()
