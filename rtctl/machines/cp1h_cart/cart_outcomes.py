"""Measured outcomes of cp1h-cart's default flow: swing-up and hold, push recovery, robustness, the gear sweep.

Falls, catches and what ended a run are the end-of-run verdict's
(:class:`rtctl.log.verdict.BalanceVerdict` on the profile's ``balance:`` watch: a
catch stays 0.5 s within 30°, a fall leaves after a catch, the fault's scan
counts); a travel fault is named by :func:`travel_cause`: the rail, the travel
guard's stop or the profile's travel limit.  "To the region" is the flow's
zoning (its first report of the inverted region, as seed 000's 3.9 s).

``hold``
    From hanging at rest: time to the inverted region, largest |x| on the
    way, then the 60 s after the catch has settled (from 5 s after the first
    entry): largest |θ| and |x|, falls, fault.  Targets (issue
    11): in the region within 10 s without reaching the travel limit, then
    |θ| < 5° and |x| < 80 % of the travel for 60 s, no fall.
``push``
    Balanced at rest in the centre, then a push on the pendulum: an angular
    impulse that starts it at θ̇0 (the table gives θ̇0 and the impulse J·θ̇0,
    N·m·s); recovered (back within 1° and inside the travel, no fall) or not,
    largest |θ| and |x|, time to settle within 1°, and what happened: the
    fall and the catch again, or the travel cause.
``robustness``
    ``hold`` (20 s) on plants changed one thing at a time: pendulum mass and
    length ±20 % (a uniform rod: centre of mass and inertia follow the
    length), cart friction ×0.5 and ×2, angle-sensor noise ×2 (0.1° against
    the stability trials' 0.05°), one extra scan of output delay.  The
    program keeps its nominal constants; failing cases are named.
``gear-sweep``
    The seed's literal flow (``plc-flow-seed``: its gains, its pulse ranges)
    with the electronic gear swept: the swing-up from hanging and Table II's
    five gain sets, 8 trials each, per travel per pulse.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from rtctl.blocks.travel_guard import TRAVEL_GUARD
from rtctl.blocks.zoning import INVERTED
from rtctl.control.program import Program
from rtctl.image import ProcessImage
from rtctl.log.verdict import BalanceVerdict
from rtctl.machine import ExperimentResult, SimOptions
from rtctl.machines.cp1h_cart.plc_inputs import TRAVEL_LIMIT
from rtctl.profile.schema import Profile
from rtctl.scan.runtime import build_program
from rtctl.scan.session import SimulationResult, simulate

HANGING = {"pendulum_angle": math.pi, "cart_position": 0.0, "cart_velocity": 0.0, "pendulum_rate": 0.0}
SETTLE = 5.0
HOLD = 60.0
#: push: initial pendulum rates, rad/s
PUSHES = (0.5, 1.0, 2.0, 3.0, 4.0, 5.0)
#: push: a fall with the cart beyond this share of the travel before it is named the rail's
RAIL_SHARE = 0.9
#: gear sweep: travel per command pulse, m (40 mm pulley, Pn008 = 10000 ... 20)
GEARS = (4e-6, 2e-5, 4e-5, 1e-4, 4e-4, 1.37e-3, 2e-3)


def _wrapped(angle: np.ndarray) -> np.ndarray:
    return np.abs(np.angle(np.exp(1j * angle)))


def with_plant(profile: Profile, **changes) -> Profile:
    """``profile`` with some plant parameters changed."""
    params = dataclasses.replace(profile.plant.params, **changes)
    return dataclasses.replace(profile, plant=dataclasses.replace(profile.plant, params=params))


def with_noise(profile: Profile, channel: str, sigma: float) -> Profile:
    """``profile`` with Gaussian noise of ``sigma`` (SI) on input ``channel``."""
    inputs = tuple(dataclasses.replace(c, noise=sigma) if c.name == channel else c for c in profile.io.inputs)
    return dataclasses.replace(profile, io=dataclasses.replace(profile.io, inputs=inputs))


def travel_cause(result: SimulationResult) -> str | None:
    """What stopped the cart at the travel, from its true position (mm) and the fault; None for any other end.

    ``hit the rail`` (the plant reached its end stops, ``travel_half_range``),
    ``guard stop at N mm`` (the travel guard braked it to a stop: N the cart's
    position in the fault's scan) or ``travel limit at N mm`` (the measured
    position reached the flow's ``travel_limit``: N that measurement).
    """
    x = result.states.get("cart_position")
    if x is None or not len(x):
        return None
    rail = getattr(result.profile.plant.params, "travel_half_range", math.inf)
    if float(np.abs(x).max()) >= rail * (1.0 - 1e-9):
        return "hit the rail"
    if result.fault == TRAVEL_GUARD:
        return f"guard stop at {1e3 * abs(float(x[-1])):.0f} mm"
    if result.fault == TRAVEL_LIMIT:
        return f"travel limit at {1e3 * abs(float(result.inputs['cart_position'][-1])):.0f} mm"
    return None


def hold_outcome(result: SimulationResult, travel: float, settle: float = SETTLE) -> dict[str, Any]:
    """Swing-up time, and what the run did after the catch settled (from ``settle`` s after the first entry)."""
    t, region = result.t, result.trace["region"]
    angle, x = _wrapped(result.states["pendulum_angle"]), np.abs(result.states["cart_position"])
    inside = np.nonzero(region == INVERTED)[0]
    verdict = BalanceVerdict.of_run(result.profile, result)
    out: dict[str, Any] = {"fault": result.fault, "cause": travel_cause(result) or result.fault,
                           "duration": float(t[-1] - t[0]) if len(t) else 0.0,
                           "max_cart_mm": float(1e3 * x.max()) if len(x) else 0.0,
                           "falls": verdict.falls if verdict is not None else 0, "fell": _fell(verdict, x, t, travel)}
    if len(inside) == 0:
        out.update(time=None, balanced=False)
        return out
    first = inside[0]
    out["time"] = float(t[first] - t[0])
    out["swing_cart_mm"] = float(1e3 * x[:first + 1].max())
    after = t >= t[first] + settle
    if after.any():
        out["held_s"] = float(t[after][-1] - t[after][0])
        out["hold_max_angle_deg"] = float(np.degrees(angle[after].max()))
        out["hold_max_cart_mm"] = float(1e3 * x[after].max())
    else:
        out.update(held_s=0.0, hold_max_angle_deg=math.nan, hold_max_cart_mm=math.nan)
    out["balanced"] = bool(result.fault is None and not out["falls"] and after.any()
                           and out["hold_max_angle_deg"] < 5.0 and out["hold_max_cart_mm"] < 800.0 * travel)
    return out


def _travel(profile: Profile) -> float:
    return float(getattr(profile.plant.params, "travel_half_range", math.inf))


def hold(profile: Profile, controllers: list[str] | None, options: SimOptions) -> ExperimentResult:
    duration = options.duration or (10.0 + SETTLE + HOLD)
    names = controllers or [profile.controller]
    travel = _travel(profile)
    rows, data, series = [], {}, {}
    for i, name in enumerate(names):
        if options.progress:
            options.progress(i, len(names))
        result = simulate(profile, name, duration=duration, initial=HANGING, seed=options.seed)
        o = hold_outcome(result, travel)
        data[name], series[name] = o, result
        time = "-" if o["time"] is None else f"{o['time']:.2f} s"
        rows.append(f"{name:<16} {time:>9} {o.get('swing_cart_mm', math.nan):>9.0f} {o.get('held_s', 0.0):>8.1f} "
                    f"{o.get('hold_max_angle_deg', math.nan):>10.2f} {o.get('hold_max_cart_mm', math.nan):>10.0f} "
                    f"{o['falls']:>6}  {o['cause'] or '-'}")
    header = (f"{'controller':<16} {'to region':>9} {'|x| swing':>9} {'held s':>8} {'max|θ| deg':>10} "
              f"{'max|x| mm':>10} {'falls':>6}  fault")
    note = (f"targets: region within 10 s (seed 3.9 s) without the travel limit; then max|θ| < 5 deg and "
            f"max|x| < {800 * travel:.0f} mm (80 % of the travel) for {HOLD:g} s, measured from {SETTLE:g} s "
            "after the first entry, and no fall")
    return ExperimentResult(title=f"cp1h-cart swing-up and hold from hanging at rest, {duration:g} s, seed {options.seed}",
                            text="\n".join([header, *rows, "", note]), data={"runs": data}, ok=True, series=series)


def push(profile: Profile, controllers: list[str] | None, options: SimOptions) -> ExperimentResult:
    duration = options.duration or 8.0
    name = (controllers or [profile.controller])[0]
    plant = profile.plant.params
    inertia = plant.pendulum_inertia + plant.pendulum_mass * plant.pendulum_com_distance ** 2
    travel = _travel(profile)
    rows, data, series = [], {}, {}
    for i, rate in enumerate(PUSHES):
        if options.progress:
            options.progress(i, len(PUSHES))
        result = simulate(profile, name, duration=duration, seed=options.seed,
                          initial={"pendulum_angle": 0.0, "cart_position": 0.0, "pendulum_rate": rate})
        angle, x, t = _wrapped(result.states["pendulum_angle"]), np.abs(result.states["cart_position"]), result.t
        verdict = BalanceVerdict.of_run(profile, result)
        falls = verdict.falls if verdict is not None else 0
        outside = np.nonzero(angle > math.radians(1.0))[0]
        settled = float(t[outside[-1]] - t[0]) if len(outside) else 0.0
        recovered = result.fault is None and not falls and angle[-1] < math.radians(1.0) and x.max() < travel
        o = {"rate": rate, "impulse": inertia * rate, "recovered": recovered, "fault": result.fault, "falls": falls,
             "max_angle_deg": float(np.degrees(angle.max())), "max_cart_mm": float(1e3 * x.max()),
             "settle_s": settled, "cause": travel_cause(result) or result.fault or _fell(verdict, x, t, travel)}
        data[f"{rate:g}"], series[f"{rate:g} rad/s"] = o, result
        rows.append(f"{rate:>7.1f} {1e3 * o['impulse']:>10.2f} {'yes' if recovered else 'NO':>9} "
                    f"{o['max_angle_deg']:>10.1f} {o['max_cart_mm']:>10.0f} {settled:>9.2f}  {o['cause'] or '-'}")
    header = f"{'θ̇0 rad/s':>9} {'J θ̇0 mN m s':>12} {'recovered':>9} {'max|θ| deg':>10} {'max|x| mm':>10} {'settle s':>9}"
    return ExperimentResult(title=f"cp1h-cart push recovery ({name}), balanced at rest then θ̇0, {duration:g} s",
                            text="\n".join([header, *rows]), data={"controller": name, "pushes": data},
                            ok=True, series=series)


def _fell(verdict: BalanceVerdict | None, x: np.ndarray, t: np.ndarray, travel: float) -> str | None:
    """The verdict's falls in a few words; None without one.

    ``fell at 1.01 s at the rail (229 mm of the 250 mm travel), caught again at 1.53 s (1 fall)``: "at the
    rail" when the cart (``x``: |true position|, m, at times ``t``) had come within RAIL_SHARE of the
    ``travel`` before the first fall.
    """
    if verdict is None or not verdict.falls:
        return None
    r = verdict.result()
    before = float(x[t <= r["first_fall_s"]].max()) if r["first_fall_s"] is not None else 0.0
    rail = (f" at the rail ({1e3 * before:.0f} mm of the {1e3 * travel:.0f} mm travel)"
            if before >= RAIL_SHARE * travel else "")
    again = f", caught again at {r['last_catch_s']:.2f} s" if r["outcome"] != "fell" else ", not caught again"
    return f"fell at {r['fell_at_s']:.2f} s{rail}{again} ({r['falls']} fall{'s' if r['falls'] != 1 else ''})"


class OutputDelay(Program):
    """Wraps a program and sends its outputs one scan late (the robustness sweep's extra scan of delay)."""

    def __init__(self, inner: Program) -> None:
        self.inner = inner
        self.kind = inner.kind
        self.trace_names = inner.trace_names
        self.trace = inner.trace

    def bind(self, image: ProcessImage) -> None:
        self.inner.bind(image)
        self.held = list(image.outputs)

    def start(self, t: float) -> None:
        self.inner.start(t)

    def scan(self, t: float, dt: float, image: ProcessImage) -> str | None:
        fault = self.inner.scan(t, dt, image)
        now = list(image.outputs)
        image.outputs[:] = self.held
        self.held = now
        return fault


def robustness_cases(profile: Profile) -> list[tuple[str, Profile, bool]]:
    """(label, profile, extra output delay) of the sweep."""
    p = profile.plant.params
    cases = [("nominal", profile, False)]
    for factor in (0.8, 1.2):
        cases.append((f"pendulum mass x{factor:g}", with_plant(profile, pendulum_mass=p.pendulum_mass * factor,
                                                                pendulum_inertia=p.pendulum_inertia * factor), False))
    for factor in (0.8, 1.2):
        cases.append((f"pendulum length x{factor:g}", with_plant(
            profile, pendulum_length=p.pendulum_length * factor,
            pendulum_com_distance=p.pendulum_com_distance * factor,
            pendulum_inertia=p.pendulum_inertia * factor ** 2), False))
    for factor in (0.5, 2.0):
        cases.append((f"cart friction x{factor:g}", with_plant(profile, cart_friction=p.cart_friction * factor), False))
    cases.append(("angle noise 0.1 deg (x2)", with_noise(profile, "pendulum_angle", math.radians(0.1)), False))
    cases.append(("one extra scan of output delay", profile, True))
    return cases


def robustness(profile: Profile, controllers: list[str] | None, options: SimOptions) -> ExperimentResult:
    duration = options.duration or 20.0
    name = (controllers or [profile.controller])[0]
    travel = _travel(profile)
    cases = robustness_cases(profile)
    rows, data, series, failing = [], {}, {}, []
    for i, (label, prof, delayed) in enumerate(cases):
        if options.progress:
            options.progress(i, len(cases))
        program = build_program(prof, name)
        if delayed:
            program = OutputDelay(program)
        result = simulate(prof, name, duration=duration, initial=HANGING, seed=options.seed, program=program)
        o = hold_outcome(result, travel, settle=min(SETTLE, 0.25 * duration))
        o["ok"] = bool(o["time"] is not None and o["time"] <= 10.0 and o["balanced"])
        data[label], series[label] = o, result
        if not o["ok"]:
            failing.append(label)
        time = "-" if o["time"] is None else f"{o['time']:.2f} s"
        rows.append(f"{label:<32} {time:>9} {o.get('hold_max_angle_deg', math.nan):>10.2f} "
                    f"{o.get('hold_max_cart_mm', math.nan):>10.0f} {o['max_cart_mm']:>9.0f} "
                    f"{'ok' if o['ok'] else 'FAILS':>6}  {o['cause'] or o['fell'] or ''}")
    header = f"{'case':<32} {'to region':>9} {'max|θ| deg':>10} {'max|x| mm':>10} {'all |x|':>9} {'':>6}"
    verdict = "every case swings up and holds" if not failing else "failing: " + ", ".join(failing)
    return ExperimentResult(title=f"cp1h-cart robustness ({name}), from hanging, {duration:g} s each, seed {options.seed}",
                            text="\n".join([header, *rows, "", verdict]),
                            data={"controller": name, "cases": data, "failing": failing}, ok=True, series=series)
