"""Least cart excursion with which ANY controller recovers a push on cp1h-cart (issue 25, the 3 rad/s row).

The question: with the rod upright at rest in the centre and given θ̇0 (rad/s)
at t = 0, how far from the centre (max |x|, mm) must the cart go, at the
least, to bring the rod back upright and the cart to rest, on this plant with
its real limits?  Whatever a controller does, it sends one speed command per
scan, so the answer is the optimum over every sequence of commands:

* **Plant**: :class:`~rtctl.machines.cp1h_cart.servo_cart_pole.ServoCartPole`
  with the profile's parameters (its velocity loop, τ = 5 ms, its 150 N force
  limit and its 2 m/s speed limit), integrated with RK4 at 0.5 ms (the
  profile's ``max_step`` is 1 ms).
* **Command**: piecewise constant over each 10 ms scan, |v| ≤ the flow's
  ``frequency_max`` × ``travel_per_pulse`` (2 m/s).  The pulse output's
  quantisation (one Hz = 40 µm/s) is applied afterwards: the optimum's
  commands rounded to whole Hz and rerun (``--check``).
* **What a controller can know**: the scan at t = 0 reads the rod upright
  (the push has not moved it yet), so its command is the balanced 0 m/s; the
  push is first seen at the scan at 10 ms (θ has moved θ̇0 · 10 ms = 1.7° at
  3 rad/s, 20 counts of the 12-bit word, whose count is 0.088°: the rate from
  one difference is known to ±0.09°/10 ms = ±0.15 rad/s).  ``--delay 0`` drops
  that scan (an omniscient controller), ``--rate`` moves θ̇0 to bracket the
  word's ±0.15 rad/s.
* **Recovered**: at the end of the horizon (``--horizon``, s) the rod within
  ``--angle`` (default 1°) of upright and at rest (|θ̇| ≤ 0.02 rad/s) and the
  cart at rest (|ẋ| ≤ 5 mm/s): an equilibrium, held from there by any
  stabilising loop without moving the cart further.

Direct transcription: the commands u_1..u_N and the bound z are the
variables of scipy's SLSQP, minimising z subject to -z ≤ x(t) ≤ z at every
integration step and the end conditions; the Jacobian comes from one
vectorised simulation of every perturbed sequence (forward differences).

The linear check printed beside it: with acceleration as the input, the
upright rod is the linear inverted pendulum of length L_eq = J / (m l)
(167 mm for Table I's rod), ω0 = sqrt(g / L_eq) = 7.672 rad/s; its divergent
component θ + θ̇/ω0 starts at θ̇0 / ω0 (0.39 rad at 3 rad/s), and the point
p = x + L_eq θ obeys p̈ = ω0² (p − x): the cart has to reach the capture point
ξ = p + ṗ/ω0 (L_eq θ̇0/ω0 = 65 mm at the push) before it can stop, and ξ runs
away at ω0 (ξ − x) until it does.  At the speed limit V, starting after the
delay d, it gets there at x* = V τ with e^{ω0 τ} = (V/ω0) / (V/ω0 − ξ(d))
(:func:`linear_estimate`, no drive lag).  The nonlinear optimum beats that
figure: its command chatters at ±2 m/s once the cart is near the capture point
(the drive's 5 ms loop and 150 N make the rod feel the cart's back-and-forth,
a vibrating-pivot effect the linear model has not got); run with the plant's
linearisation the same optimisation gives the linear figure plus the drive lag.
The optimum is SLSQP's local one: the least excursion is at most the figure
printed (a sequence that reaches it exists); it is a bound on what any
controller can achieve in that sense, not a proof that nothing does better.

    .venv/bin/python scripts/push_bound.py [--rate 3] [--delay 1] [--horizon 0.6] [--check] [--linear]

Prints one line per case: the least max |x| (mm), the end state, the
commands' largest speed, and the max |x| of the optimiser's start (a discrete
LQR on the speed command, Q = diag(3000, 1, 30, 0.3), R = 1: a feedback law
that recovers the push, for comparison).  Deterministic; takes about a minute per case on one core.
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from scipy.optimize import minimize

from rtctl.machines.cp1h_cart.servo_cart_pole import ServoCartPole
from rtctl.profile.loader import load_profile

SCAN = 0.01  #: s, the flow's scan
STEP = 0.0005  #: s, RK4 step
SUB = int(round(SCAN / STEP))


def plant_of(profile_name: str) -> tuple[ServoCartPole, float]:
    """The profile's ServoCartPole and the flow's largest speed command (m/s)."""
    profile = load_profile(profile_name)
    plant = ServoCartPole(profile.plant.params)
    flow = profile.controllers[profile.controller].params
    return plant, min(flow.frequency_max * flow.travel_per_pulse, plant.speed_limit)


def _derivatives(plant: ServoCartPole, s: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Vectorised ServoCartPole.derivatives for states s (B, 4) and speed commands v (B,), m/s."""
    p = plant
    force = np.clip(p.drive_gain * (v - s[:, 2]), -p._fmax, p._fmax)
    theta, xd, td = s[:, 1], s[:, 2], s[:, 3]
    sn, c = np.sin(theta), np.cos(theta)
    mlc = p._ml * c
    r1 = force - p._gamma * xd + p._ml * sn * td * td
    r2 = p._mgl * sn - p._bp * td
    det = p._mt * p._j - mlc * mlc
    return np.stack([xd, td, (p._j * r1 - mlc * r2) / det, (p._mt * r2 - mlc * r1) / det], axis=1)


def _linear_derivatives(plant: ServoCartPole, s: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The same with eqs. (17a)-(17b) linearised about upright (ServoCartPole.force_linear_model), drive as above."""
    a, b = plant.force_linear_model()
    force = np.clip(plant.drive_gain * (v - s[:, 2]), -plant._fmax, plant._fmax)
    return s @ a.T + force[:, None] * b[:, 0][None, :]


#: the model simulate() integrates (--linear: _linear_derivatives)
MODEL = {"derivatives": _derivatives}


def simulate(plant: ServoCartPole, rate: float, commands: np.ndarray,
             start: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Run a batch of command sequences (B, N) from upright at rest with θ̇0 = rate (rad/s).

    ``start`` (B, 4) replaces that initial state.  Returns the cart position at every RK4 step
    (B, N·SUB) and the end states (B, 4).  The end stops are ignored (the bound is far inside them).
    """
    batch, n = commands.shape
    if start is None:
        s = np.zeros((batch, 4))
        s[:, 3] = rate
    else:
        s = start.copy()
    xs = np.empty((batch, n * SUB))
    h = STEP
    derivatives = MODEL["derivatives"]
    for k in range(n):
        v = commands[:, k]
        for j in range(SUB):
            k1 = derivatives(plant, s, v)
            k2 = derivatives(plant, s + 0.5 * h * k1, v)
            k3 = derivatives(plant, s + 0.5 * h * k2, v)
            k4 = derivatives(plant, s + h * k3, v)
            s = s + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
            xs[:, k * SUB + j] = s[:, 0]
    return xs, s


def linear_estimate(plant: ServoCartPole, rate: float, speed: float, delay: float) -> tuple[float, float]:
    """Capture point L_eq θ̇0/ω0 (m) and the cart's reach of it at the speed limit after ``delay`` s (m)."""
    omega = math.sqrt(plant._mgl / plant._j)
    length = plant._j / plant._ml
    capture = length * rate / omega
    # ξ = p + ṗ/ω0 of the bob point p = x + L_eq θ; with x = 0 until the delay: ξ(d) = capture·e^{ω0 d};
    # then x = V (t - d): ξ - x = (ξ(d) - V/ω0) e^{ω0 (t-d)} + V/ω0 reaches 0 at e^{ω0 τ} = (V/ω0) / (V/ω0 - ξ(d))
    start = capture * math.exp(omega * delay)
    if start >= speed / omega:
        return capture, math.inf
    tau = math.log((speed / omega) / (speed / omega - start)) / omega
    return capture, speed * tau


def warm_start(plant: ServoCartPole, rate: float, speed: float, delay_scans: int, n: int) -> np.ndarray:
    """A feasible-looking start for the optimiser: a discrete LQR on the speed command, run on the plant (m/s per scan)."""
    from scipy.linalg import expm, solve_discrete_are
    a, b = plant.linear_model()
    b = b * plant.speed_per_hz ** -1  # input in m/s
    m = expm(np.block([[a, b], [np.zeros((1, 5))]]) * SCAN)
    ad, bd = m[:4, :4], m[:4, 4:]
    q, r = np.diag([3e3, 1.0, 30.0, 0.3]), np.array([[1.0]])
    p = solve_discrete_are(ad, bd, q, r)
    gain = np.linalg.solve(r + bd.T @ p @ bd, bd.T @ p @ ad)
    s = np.zeros((1, 4))
    s[0, 3] = rate
    commands = np.zeros((1, n))
    for k in range(n):
        if k >= delay_scans:
            commands[0, k] = np.clip(-(gain @ s[0])[0], -speed, speed)
        _, s = simulate(plant, 0.0, commands[:, k:k + 1], start=s)
    return commands[0]


def bound(plant: ServoCartPole, rate: float, speed: float, delay_scans: int, horizon: float,
          angle_tol: float) -> tuple[float, np.ndarray, np.ndarray]:
    """The least max |x| (m), the commands (m/s per scan) and the end state, by SLSQP."""
    n = int(round(horizon / SCAN))
    free = n - delay_scans

    def full(u: np.ndarray) -> np.ndarray:
        c = np.zeros((u.shape[0], n))
        c[:, delay_scans:] = u
        return c

    cache: dict[bytes, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = {}
    eps = 1e-6

    def evaluate(w: np.ndarray):
        key = w.tobytes()
        if key not in cache:
            u = w[:free]
            batch = np.vstack([u, u + eps * np.eye(free)])
            xs, end = simulate(plant, rate, full(batch))
            xs = xs[:, 1::2]  # every 1 ms
            cache.clear()
            cache[key] = (xs[0], end[0], (xs[1:] - xs[0]) / eps, (end[1:] - end[0]) / eps)
        return cache[key]

    def ineq(w):
        xs, end, _, _ = evaluate(w)
        z = w[free]
        tol = np.array([angle_tol, 0.02, 0.005])
        e = end[[1, 3, 2]]
        return np.concatenate([z - xs, z + xs, tol - e, tol + e])

    def ineq_jac(w):
        xs, end, dxs, dend = evaluate(w)
        m = xs.size
        jac = np.zeros((2 * m + 6, free + 1))
        jac[:m, :free] = -dxs.T
        jac[m:2 * m, :free] = dxs.T
        jac[:2 * m, free] = 1.0
        de = dend[:, [1, 3, 2]].T
        jac[2 * m:2 * m + 3, :free] = -de
        jac[2 * m + 3:, :free] = de
        return jac

    w0 = np.concatenate([warm_start(plant, rate, speed, delay_scans, n)[delay_scans:], [0.3]])
    bounds = [(-speed, speed)] * free + [(0.0, 1.0)]
    result = minimize(lambda w: w[free], w0, jac=lambda w: np.eye(free + 1)[free], method="SLSQP",
                      bounds=bounds, constraints=[{"type": "ineq", "fun": ineq, "jac": ineq_jac}],
                      options={"maxiter": 300, "ftol": 1e-7})
    u = result.x[:free]
    xs, end = simulate(plant, rate, full(u[None, :]))
    if min(ineq(result.x)) < -1e-4:
        raise SystemExit(f"push_bound: SLSQP found no feasible sequence for {rate:g} rad/s ({result.message})")
    return float(np.abs(xs[0]).max()), full(u[None, :])[0], end[0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--profile", default="cp1h-cart")
    parser.add_argument("--rate", type=float, action="append", help="θ̇0, rad/s (repeatable; default 2, 3, 3.15)")
    parser.add_argument("--delay", type=int, default=1, help="scans at 0 m/s before the push is seen (default 1)")
    parser.add_argument("--horizon", type=float, default=0.6, help="s")
    parser.add_argument("--angle", type=float, default=1.0, help="end angle tolerance, deg")
    parser.add_argument("--check", action="store_true", help="rerun with the commands rounded to whole Hz")
    parser.add_argument("--linear", action="store_true", help="the plant linearised about upright (the check)")
    args = parser.parse_args()
    if args.linear:
        MODEL["derivatives"] = _linear_derivatives
    plant, speed = plant_of(args.profile)
    per_pulse = plant.speed_per_hz
    print(f"plant: {args.profile}, speed limit {speed:g} m/s, scan {SCAN * 1e3:g} ms, RK4 {STEP * 1e3:g} ms, "
          f"delay {args.delay} scan(s), {'linearised' if args.linear else 'nonlinear'} model, "
          f"horizon {args.horizon:g} s, end within {args.angle:g} deg and at rest")
    for rate in args.rate or [2.0, 3.0, 3.15]:
        capture, reach = linear_estimate(plant, rate, speed, args.delay * SCAN)
        least, commands, end = bound(plant, rate, speed, args.delay, args.horizon, math.radians(args.angle))
        line = (f"θ̇0 {rate:5.2f} rad/s: least max|x| {1e3 * least:6.1f} mm (linear: capture point "
                f"{1e3 * capture:.1f} mm, reached at the speed limit at {1e3 * reach:.1f} mm); end θ "
                f"{math.degrees(end[1]):+.2f} deg, θ̇ {end[3]:+.3f} rad/s, ẋ {1e3 * end[2]:+.1f} mm/s, "
                f"x {1e3 * end[0]:+.1f} mm; largest command {np.abs(commands).max():.2f} m/s")
        start = warm_start(plant, rate, speed, args.delay, commands.size)
        line += f"; the optimiser's start, a discrete LQR on the speed command: max|x| " \
                f"{1e3 * np.abs(simulate(plant, rate, start[None, :])[0]).max():.1f} mm"
        if args.check:
            rounded = np.round(np.abs(commands) / per_pulse) * per_pulse * np.sign(commands)
            xs, end_r = simulate(plant, rate, rounded[None, :])
            line += (f"; whole Hz: max|x| {1e3 * np.abs(xs).max():.1f} mm, end θ {math.degrees(end_r[0, 1]):+.2f} deg")
        print(line, flush=True)


if __name__ == "__main__":
    main()
