"""Cost of one plant derivative and one RK4 step per model, beside a baseline in the same process.

The baseline is the same call with the model's body replaced by returning a
fixed list of four floats (the cost of the Python call and list alone), and a
numpy formulation of the rotary pendulum's derivative (small-array numpy, what
the architecture says not to do in the hot path).  The generic plants run with
four states each: a dense 4x4 state space, a fourth-order transfer function and
a block diagram of a lag, a rate limiter and two integrators behind a dead time
(its sampled parts cost an ``after_step`` per RK4 step).

    python -m benchmarks.bench_plant [--calls 200000]
"""

from __future__ import annotations

import argparse
import math
import timeit

import numpy as np

from rtctl.plant.block_diagram import BlockDiagram
from rtctl.plant.block_diagram_params import Block, Params as BlockParams
from rtctl.plant.model import rk4_step
from rtctl.plant.motor_cart_pole import MotorCartPole
from rtctl.plant.rotary_pendulum import RotaryPendulum
from rtctl.plant.servo_cart_pole import ServoCartPole
from rtctl.plant.state_space import Params as StateSpaceParams
from rtctl.plant.state_space import StateSpace
from rtctl.plant.transfer_function import Params as TransferParams
from rtctl.plant.transfer_function import Path, TransferFunction


def _baseline(t, x, u):
    return [x[2], x[3], 0.0, 0.0]


def _numpy_rotary(model: RotaryPendulum):
    """The rotary pendulum's derivative with a 2x2 numpy solve, for comparison."""
    j0, j2, h, mgl, kv, kw = model._j0, model._j2, model._h, model._mgl, model._kv, model._kw

    def derivatives(t, x, u):
        s, c = math.sin(x[1]), math.cos(x[1])
        mass = np.array([[j0 + j2 * s * s, -h * c], [-h * c, j2]])
        rhs = np.array([kv * u[0] - kw * x[2] - 2 * j2 * s * c * x[2] * x[3] - h * s * x[3] ** 2,
                        j2 * s * c * x[2] ** 2 + mgl * s])
        acc = np.linalg.solve(mass, rhs)
        return [x[2], x[3], float(acc[0]), float(acc[1])]

    return derivatives


def generic_plants() -> list:
    """(model, input) of each generic plant with four states."""
    names = ("a", "b", "c", "d")
    state_space = StateSpace(StateSpaceParams(
        states=names, inputs=("u",), outputs=("a",), a=((0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1), (-1, -4, -6, -4)),
        b=((0,), (0,), (0,), (1,)), c=((1, 0, 0, 0),)))
    transfer = TransferFunction(TransferParams(inputs=("u",), outputs=("y",), paths=(
        Path(input="u", output="y", numerator=(1.0, 2.0), denominator=(1.0, 4.0, 6.0, 4.0, 1.0)),)))
    blocks = BlockDiagram(BlockParams(inputs=("u",), outputs=("level",), blocks=tuple(Block(**b) for b in (
        {"name": "ramp", "type": "rate_limit", "input": "u", "params": {"rising": 40, "falling": 40}},
        {"name": "flow", "type": "lag", "input": "ramp", "params": {"time_constant": 0.3, "gain": 4e-4}},
        {"name": "out", "type": "gain", "input": "level", "params": {"gain": 2e-3}},
        {"name": "net", "type": "sum", "inputs": ["flow", "-out"]},
        {"name": "level", "type": "integrator", "input": "net", "params": {"gain": 100, "low": 0, "high": 1.2}},
        {"name": "reading", "type": "dead_time", "input": "level", "params": {"delay": 0.02}},
        {"name": "mixed", "type": "integrator", "input": "reading"}))))
    return [(state_space, [1.0]), (transfer, [1.0]), (blocks, [1.0])]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=200_000)
    args = parser.parse_args()
    x = [0.01, 0.05, 0.1, -0.2]
    cases = [
        ("baseline (call + list)", _baseline, [0.0]),
        ("servo-cart-pole", ServoCartPole().derivatives, [1000.0, 0.0]),
        ("motor-cart-pole", MotorCartPole().derivatives, [1.0]),
        ("rotary-pendulum", RotaryPendulum().derivatives, [1.0]),
        ("rotary-pendulum, numpy solve", _numpy_rotary(RotaryPendulum()), [1.0]),
    ]
    base = None
    print(f"{'derivatives(t, x, u)':32s} {'µs/call':>9s} {'× baseline':>11s}")
    for name, f, u in cases:
        seconds = min(timeit.repeat(lambda: f(0.0, x, u), number=args.calls, repeat=3)) / args.calls
        base = base or seconds
        print(f"{name:32s} {seconds * 1e6:9.3f} {seconds / base:11.2f}")
    print(f"\n{'rk4_step (1 ms)':32s} {'µs/step':>9s}")
    for model, u in ((ServoCartPole(), [1000.0, 0.0]), (MotorCartPole(), [1.0]), (RotaryPendulum(), [1.0]),
                     *generic_plants()):
        steps = args.calls // 4
        clock = iter(range(1, 10**9))   # advancing time: a sampled plant sees one step after another
        seconds = min(timeit.repeat(lambda: rk4_step(model, next(clock) * 1e-3, x, u, 1e-3), number=steps,
                                    repeat=3)) / steps
        print(f"{model.model:32s} {seconds * 1e6:9.3f}")


if __name__ == "__main__":
    main()
