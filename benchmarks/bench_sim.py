"""25 s of closed-loop 1 kHz simulation on the simulated clock, beside the same arithmetic in a plain Python loop.

Three variants in rotating rounds (each round starts with the next one), medians of the wall time
and of the process's CPU time (on a shared machine the wall time also holds other jobs' time slices):

- ``rtctl recorded``: :func:`rtctl.scan.session.simulate` (executor, program, sim
  transport, recorder), every signal of every cycle kept;
- ``rtctl not recorded``: the same run without the recorder;
- ``plain loop``: :func:`plain_loop`, one Python function doing the arithmetic
  of the default controller's closed loop and nothing else: the plant's RK4
  sub-steps, the encoders' quantisation, the input scaling, the Kalman rate
  estimators, the LQR law and its saturation, the output limits and the DAC's
  quantisation, recording the same signals.

The plain loop is checked against rtctl's recorded run sample for sample
(every recorded input, output, applied value and plant state; it prints the
largest difference, 0 when bit-identical) before anything is timed, so the
ratio compares the same work.  It covers the ``lqr`` kind of the rotary
pendulum (quanser-rip's default) balancing from its initial state without
sensor noise or disturbances; for another profile or controller only rtctl
is timed.

    python -m benchmarks.bench_sim [--profile quanser-rip] [--controller C] [--seconds 25] [--rounds 5]
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from array import array

import numpy as np

from rtctl.plant import build
from rtctl.profile.loader import load_profile
from rtctl.scaling.linear import ChannelScaling
from rtctl.scan.runtime import build_program
from rtctl.scan.session import simulate

#: the plain loop's recorded signals, named as in a SimulationResult (group, name)
SIGNALS = (("inputs", "arm_angle"), ("inputs", "pendulum_angle"), ("outputs", "voltage"), ("applied", "voltage"),
           ("states", "arm_angle"), ("states", "pendulum_angle"), ("states", "arm_rate"),
           ("states", "pendulum_rate"))


def baseline_refusal(profile, controller: str | None) -> str | None:
    """Why :func:`plain_loop` does not cover this run (None: it does)."""
    name = controller or profile.controller
    if profile.plant.model != "rotary-pendulum" or profile.controller_config(name).kind != "lqr":
        return f"{profile.name}/{name}: the plain loop covers the lqr kind on the rotary-pendulum plant only"
    if profile.plant.disturbances or any(channel.noise for channel in profile.io.inputs):
        return f"{profile.name}/{name}: the plain loop has no disturbances or sensor noise"
    if any(channel.limiter is not None for channel in profile.io.outputs):
        return f"{profile.name}/{name}: the plain loop has no output limiter"
    if not all(c.scaling is not None and c.scaling.clamp and c.scaling.round for c in profile.io.inputs + profile.io.outputs):
        return f"{profile.name}/{name}: the plain loop quantises clamped, rounded channels only"
    return None


def _channel(channel) -> tuple[float, float, float, float, float]:
    """(raw origin, engineering origin, engineering units per raw unit, raw low, raw high) of a clamped channel."""
    scaling = ChannelScaling(channel.scaling, channel.name)
    low, high = sorted((scaling.raw_low, scaling.raw_high))
    return scaling.raw_low, scaling.eng_low, scaling.gain, low, high


def plain_loop(profile, controller: str | None, seconds: float) -> dict[tuple[str, str], array]:
    """The closed loop of ``profile``'s lqr controller for ``seconds`` s as one plain loop: the recorded signals.

    The constants come from the same plant, controller and channels rtctl
    builds; the loop itself is local floats and one derivative function.
    """
    model = build(profile)
    program = build_program(profile, controller)
    # each channel's raw origin, engineering origin, gain and clamp range (all three clamp and round)
    (ar0, ae0, ag, alo, ahi), (pr0, pe0, pg, plo, phi) = (_channel(c) for c in profile.io.inputs)
    ((vr0, ve0, vg, vlo, vhi),) = (_channel(c) for c in profile.io.outputs)
    low, high = profile.io.outputs[0].limits or (-math.inf, math.inf)
    sin, cos, remainder, pi, two_pi = math.sin, math.cos, math.remainder, math.pi, 2.0 * math.pi
    j0, j2, hm, mgl, kv, bt = model._j0, model._j2, model._h, model._mgl, model._kv, model._bt
    kwb = model._kw + model._ba
    k0, k1, k2, k3 = program.gain
    vmin, vmax = program._voltage.minimum, program._voltage.maximum
    fall = program.params.fall_angle
    ka_arm, kr_arm, period = (program.arm_estimator.k_angle, program.arm_estimator.k_rate,
                              program.arm_estimator.period)
    ka_pen, kr_pen = program.pendulum_estimator.k_angle, program.pendulum_estimator.k_rate
    max_step = profile.plant.max_step
    x0, x1, x2, x3 = (float((profile.plant.initial or {}).get(name, 0.0)) for name in model.state_names)

    def accelerations(theta: float, ad: float, td: float, u: float) -> tuple[float, float]:
        s = sin(theta)
        c = cos(theta)
        m11 = j0 + j2 * s * s
        m12 = -hm * c
        f1 = kv * u - kwb * ad - 2.0 * j2 * s * c * ad * td - hm * s * td * td
        f2 = j2 * s * c * ad * ad + mgl * s - bt * td
        det = m11 * j2 - m12 * m12
        return (j2 * f1 - m12 * f2) / det, (m11 * f2 - m12 * f1) / det

    recorded = {signal: array("d") for signal in SIGNALS}
    rec = [recorded[signal].append for signal in SIGNALS]
    period_ns = int(round(profile.scan.period * 1e9))
    duration_ns = int(round(seconds * 1e9))
    dt = period_ns * 1e-9
    u = 0.0
    plant_t = 0.0
    wake = 0
    started = False
    while wake < duration_ns:
        t = wake * 1e-9
        span = t - plant_t
        if span > 0.0:                      # the plant's RK4 sub-steps from the last sample to this one
            n = int(span / max_step - 1e-9) + 1
            h = span / n
            half = 0.5 * h
            sixth = h / 6.0
            for _ in range(n):
                a1, b1 = accelerations(x1, x2, x3, u)
                y1, y2, y3 = x1 + half * x3, x2 + half * a1, x3 + half * b1
                a2, b2 = accelerations(y1, y2, y3, u)
                z1, z2, z3 = x1 + half * y3, x2 + half * a2, x3 + half * b2
                a3, b3 = accelerations(z1, z2, z3, u)
                w1, w2, w3 = x1 + h * z3, x2 + h * a3, x3 + h * b3
                a4, b4 = accelerations(w1, w2, w3, u)
                x0, x1, x2, x3 = (x0 + sixth * (x2 + 2.0 * y2 + 2.0 * z2 + w2),
                                  x1 + sixth * (x3 + 2.0 * y3 + 2.0 * z3 + w3),
                                  x2 + sixth * (a1 + 2.0 * a2 + 2.0 * a3 + a4),
                                  x3 + sixth * (b1 + 2.0 * b2 + 2.0 * b3 + b4))
            plant_t = t
        raw = ar0 + (x0 - ae0) / ag                                # the encoders: counts, rounded, clamped
        raw = alo if raw < alo else ahi if raw > ahi else raw
        raw = float(int(raw + 0.5)) if raw >= 0.0 else -float(int(-raw + 0.5))
        raw = alo if raw < alo else ahi if raw > ahi else raw     # the input scaling back to SI
        alpha = ae0 + (raw - ar0) * ag
        raw = pr0 + (x1 + pi - pe0) / pg
        raw = plo if raw < plo else phi if raw > phi else raw
        raw = float(int(raw + 0.5)) if raw >= 0.0 else -float(int(-raw + 0.5))
        raw = plo if raw < plo else phi if raw > phi else raw
        theta = pe0 + (raw - pr0) * pg
        if not started:
            reference, arm_angle, arm_rate, pendulum_angle, pendulum_rate = alpha, alpha, 0.0, theta, 0.0
            started = True
        if dt > period:
            raise ValueError("the plain loop runs at the design period only")
        predicted = arm_angle + period * arm_rate                # the steady-state Kalman rate estimators
        residual = alpha - predicted
        arm_angle = predicted + ka_arm * residual
        arm_rate += kr_arm * residual
        predicted = pendulum_angle + period * pendulum_rate
        residual = theta - predicted
        pendulum_angle = predicted + ka_pen * residual
        pendulum_rate += kr_pen * residual
        arm_error = alpha - reference
        pendulum_error = remainder(theta - pi, two_pi)
        if not abs(pendulum_error) <= fall:
            break
        v = -(k0 * arm_error + k1 * pendulum_error + k2 * arm_rate + k3 * pendulum_rate)
        v = vmax if v > vmax else vmin if v < vmin else v
        applied = low if v < low else high if v > high else v
        raw = vr0 + (applied - ve0) / vg                           # the DAC word, back to volts at the motor
        raw = vlo if raw < vlo else vhi if raw > vhi else raw
        raw = float(int(raw + 0.5)) if raw >= 0.0 else -float(int(-raw + 0.5))
        raw = vlo if raw < vlo else vhi if raw > vhi else raw
        u = ve0 + (raw - vr0) * vg
        for append, value in zip(rec, (alpha, theta, v, applied, x0, x1, x2, x3)):
            append(value)
        wake += period_ns
    return recorded


def check_match(result, recorded: dict[tuple[str, str], array]) -> str:
    """One line: how the plain loop's signals compare with rtctl's recorded run; raises when they differ."""
    worst = 0.0
    identical = True
    for group, name in SIGNALS:
        ours = getattr(result, group)[name]
        plain = np.frombuffer(recorded[group, name], dtype=float)
        if ours.shape != plain.shape:
            raise SystemExit(f"bench_sim: {group}.{name}: rtctl recorded {len(ours)} cycles, the plain loop "
                             f"{len(plain)}")
        identical = identical and ours.tobytes() == plain.tobytes()
        worst = max(worst, float(np.max(np.abs(ours - plain))) if len(ours) else 0.0)
    if worst > 1e-12:
        raise SystemExit(f"bench_sim: the plain loop differs from rtctl's run by up to {worst:g}")
    return (f"plain loop matches rtctl's recorded run sample for sample: {len(result.t)} cycles x "
            f"{len(SIGNALS)} signals, largest difference {worst:g}"
            + (" (bit-identical)" if identical else " (< 1e-12)"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--profile", default="quanser-rip")
    parser.add_argument("--controller")
    parser.add_argument("--seconds", type=float, default=25.0)
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    profile = load_profile(args.profile)
    refusal = baseline_refusal(profile, args.controller)
    variants = {
        "rtctl recorded": lambda: simulate(profile, controller=args.controller, duration=args.seconds, record=True),
        "rtctl not recorded": lambda: simulate(profile, controller=args.controller, duration=args.seconds,
                                               record=False),
    }
    result = variants["rtctl recorded"]()
    if refusal is None:
        print(check_match(result, plain_loop(profile, args.controller, args.seconds)))
        variants["plain loop"] = lambda: plain_loop(profile, args.controller, args.seconds)
    else:
        print(f"no plain-loop baseline: {refusal}")
    names = list(variants)
    walls: dict[str, list[float]] = {name: [] for name in names}
    cpus: dict[str, list[float]] = {name: [] for name in names}
    for r in range(args.rounds):
        for name in names[r % len(names):] + names[:r % len(names)]:
            c0, t0 = time.process_time(), time.perf_counter()
            variants[name]()
            walls[name].append(time.perf_counter() - t0)
            cpus[name].append(time.process_time() - c0)
    print(f"{profile.name}/{result.controller}: {args.seconds:g} s at {1 / profile.scan.period:g} Hz on the "
          f"simulated clock, median of {args.rounds} rotating rounds; fault: {result.fault}")
    cycles = max(len(result.t), 1)
    for kind, times in (("wall", walls), ("CPU", cpus)):
        medians = {name: statistics.median(values) for name, values in times.items()}
        for name, median in medians.items():
            ratio = f", {median / medians['plain loop']:.2f}x the plain loop" if "plain loop" in medians else ""
            print(f"  {kind:<4} {name:<20} {median:.3f} s (best {min(times[name]):.3f} s), "
                  f"{median / cycles * 1e6:.1f} µs per cycle, {args.seconds / median:.0f}x real time{ratio}")
        if "plain loop" in medians:
            ratios = [a / b for a, b in zip(times["rtctl recorded"], times["plain loop"])]
            print(f"rtctl recorded / plain loop, {kind} time: {medians['rtctl recorded'] / medians['plain loop']:.2f}x "
                  f"(per round {min(ratios):.2f}-{max(ratios):.2f}x; goal <= 2x)")


if __name__ == "__main__":
    main()
