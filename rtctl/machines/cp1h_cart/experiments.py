"""Seed 000's experiments on the simulated ``cp1h-cart``: swing-up time and the stability trials (Table II).

``swing-up``
    From hanging at rest (θ = 180°), the time until the zoning first reports
    the inverted region (seed: 3.9 s, Fig. 6), and what happens next: *held*
    (still inverted at the end), *fell back* (left the inverted region), or
    what stopped the cart at the travel (:func:`~rtctl.machines.cp1h_cart.cart_outcomes.travel_cause`:
    *hit the rail*, the end stops; *guard stop at N mm*, the travel guard
    braked it to a stop; *travel limit at N mm*, the measured position reached
    the flow's ``travel_limit``), or another fault by its reason.  The fault's
    scan counts.  The profile's default flow and the seed's literal flow
    (``plc-flow-seed``) run on the profile's plant.

``stability-trials``
    The five inverted-region gain sets {Kp, Ti, Td} of eqs. (36)-(37) —
    {1,1,1}, {1,1,2}, {1,2,1}, {2,1,2}, {3,1,2}, Kp in the PLC's counts per
    count, Ti and Td in s — each run ``trials`` times (default 8) with the
    seed's program (``plc-flow-seed``), plus the profile's default flow
    (``plc-flow``, its own designed gains) as the last row.  Each trial starts inside the
    inverted region with random initial conditions and sensor noise (seeded,
    reproducible: trial i of every set uses the same draw):
    θ0 ~ U(-5°, 5°), θ̇0 ~ U(-0.2, 0.2) rad/s, x0 ~ U(-50, 50) mm, angle
    sensor noise σ = 0.05°.  Scores, over ``duration`` (default 10 s), by
    seed 000's own rule, not the end-of-run verdict's catches and falls (it
    judges the flow's zoning, |θ| < 45°, and the true angle's amplitude; a
    trial starts inside the region, so there is no catch to find):

    * **S**  — never left the inverted region, no fault, and the angle
      amplitude max|θ| over the last ``window`` s (default 3 s) below 1°;
    * **MS** — never left the inverted region, no fault, amplitude ≥ 1°;
    * **US** — left the inverted region (fell) or any fault (the travel
      guard's stop, the travel limit, the rail ...).
"""

from __future__ import annotations

import dataclasses
import math
import random
from typing import Any

import numpy as np

from rtctl.campaign.engine import run_trials
from rtctl.campaign.runner import simulate_run
from rtctl.blocks.zoning import INVERTED
from rtctl.machine import ExperimentResult, SimOptions
from rtctl.machines.cp1h_cart import cart_outcomes
from rtctl.machines.cp1h_cart.cart_outcomes import GEARS, travel_cause
from rtctl.machines.cp1h_cart.cart_outcomes import with_noise as _with_noise, with_plant as _with_plant
from rtctl.machines.cp1h_cart.plc_flow import with_region_gains
from rtctl.profile.schema import ControllerConfig, Profile
from rtctl.scan.session import SimulationResult, simulate

EXPERIMENTS = {
    "swing-up": "from hanging at rest: time to the inverted region (seed 3.9 s) and what follows",
    "stability-trials": "Table II: five gain sets x 8 randomised trials, scored S / MS / US",
    "hold": "default flow from hanging: swing-up time, then 60 s of balance (max |theta|, max |x|)",
    "push": "default flow balanced, then a push on the pendulum: recovered or not",
    "robustness": "default flow from hanging on changed plants (mass, length, friction, noise, delay)",
    "gear-sweep": "the seed's literal flow with the electronic gear swept: swing-up and Table II",
}

SEED_SWING_UP = 3.9
#: eqs. (36), (37a)-(37d): {Kp, Ti, Td}
GAIN_SETS = ((1.0, 1.0, 1.0), (1.0, 1.0, 2.0), (1.0, 2.0, 1.0), (2.0, 1.0, 2.0), (3.0, 1.0, 2.0))
#: seed 000 Table II, as printed
SEED_TABLE = {
    (1.0, 1.0, 1.0): "S US S US S US US US",
    (1.0, 1.0, 2.0): "S MS S S US US US S",
    (1.0, 2.0, 1.0): "S US US US S US US S",
    (2.0, 1.0, 2.0): "US S US S S US MS S",
    (3.0, 1.0, 2.0): "S S MS S S MS S S",
}
SEED_PROGRAM = "plc-flow-seed"
DEFAULT_PROGRAM = "plc-flow"
ANGLE_NOISE = math.radians(0.05)
S_AMPLITUDE = math.radians(1.0)


def run(profile: Profile, experiment: str, controllers: list[str] | None, options: SimOptions) -> ExperimentResult:
    if experiment == "swing-up":
        return swing_up(profile, controllers, options)
    if experiment == "stability-trials":
        return stability_trials(profile, options)
    if experiment == "gear-sweep":
        return gear_sweep(profile, options)
    if experiment in ("hold", "push", "robustness"):
        return getattr(cart_outcomes, experiment)(profile, controllers, options)
    raise KeyError(experiment)


# -- helpers ----------------------------------------------------------------------------
def _plc_controllers(profile: Profile, wanted: list[str] | None) -> list[str]:
    names = [n for n, c in profile.controllers.items() if c.kind.startswith("plc-")]
    return [n for n in names if not wanted or n in wanted]


def _with_controller(profile: Profile, name: str, config: ControllerConfig) -> Profile:
    controllers = dict(profile.controllers)
    controllers[name] = config
    return dataclasses.replace(profile, controllers=controllers)


def swing_up_outcome(result: SimulationResult) -> dict[str, Any]:
    """Time to the first inverted-region entry and what followed, from one run."""
    region = result.trace["region"]
    inverted = np.nonzero(region == INVERTED)[0]
    angle = result.states["pendulum_angle"]
    hanging = np.abs(np.angle(np.exp(1j * (angle - math.pi))))
    out: dict[str, Any] = {"fault": result.fault, "duration": result.duration,
                           "transitions": int(result.trace["transitions"][-1]) if len(region) else 0,
                           "max_swing_deg": float(np.degrees(hanging.max())) if len(angle) else 0.0,
                           "max_cart_mm": float(1e3 * np.abs(result.states["cart_position"]).max())}
    if len(inverted) == 0:
        out.update(time=None, next=travel_cause(result) or result.fault or "never reached the inverted region")
        return out
    first = inverted[0]
    out["time"] = float(result.t[first] - result.t[0])
    after = region[first:]
    if np.any(after != INVERTED):
        out["next"] = "fell back"
        out["held_for"] = float(result.t[first + int(np.argmax(after != INVERTED))] - result.t[first])
    elif result.fault:
        out["next"] = travel_cause(result) or result.fault
        out["held_for"] = float(result.t[-1] - result.t[first])
    else:
        out["next"] = "held"
        out["held_for"] = float(result.t[-1] - result.t[first])
    return out


def score(result: SimulationResult, window: float) -> tuple[str, float]:
    """S / MS / US and the angle amplitude over the last ``window`` s (rad)."""
    region = result.trace["region"]
    angle = np.abs(np.angle(np.exp(1j * result.states["pendulum_angle"])))
    t = result.t
    tail = angle[t >= t[-1] - window] if len(t) else angle
    amplitude = float(tail.max()) if len(tail) else math.inf
    if result.fault or len(region) == 0 or np.any(region != INVERTED):
        return "US", amplitude
    return ("S" if amplitude < S_AMPLITUDE else "MS"), amplitude


# -- swing-up -----------------------------------------------------------------------------
def swing_up(profile: Profile, controllers: list[str] | None, options: SimOptions) -> ExperimentResult:
    duration = options.duration or 20.0
    cases = [(name, name, profile) for name in _plc_controllers(profile, controllers)]
    rows, data, series = [], {}, {}
    for i, (label, controller, prof) in enumerate(cases):
        if options.progress:
            options.progress(i, len(cases))
        result = simulate(prof, controller=controller, duration=duration,
                          initial={"pendulum_angle": math.pi, "cart_position": 0.0}, seed=options.seed)
        outcome = swing_up_outcome(result)
        data[label] = outcome
        series[label] = result
        time = "-" if outcome["time"] is None else f"{outcome['time']:.2f} s"
        held = f" ({outcome['held_for']:.2f} s)" if "held_for" in outcome else ""
        rows.append(f"{label:<44} {time:>9}   {outcome['next']}{held}; max swing "
                    f"{outcome['max_swing_deg']:.0f} deg, max |x| {outcome['max_cart_mm']:.0f} mm")
    text = "\n".join([f"{'program':<44} {'to region':>9}   then (seed: 3.9 s, then held)", *rows])
    return ExperimentResult(title=f"Seed 000 swing-up from hanging at rest, {duration:g} s, seed {options.seed}",
                            text=text, data={"seed_time": SEED_SWING_UP, "runs": data}, ok=True, series=series)


# -- stability trials ---------------------------------------------------------------------------
def trial_conditions(n: int, seed: int) -> list[dict[str, float]]:
    """The random initial states of trials 0..n-1 (the same for every gain set)."""
    rng = random.Random(seed)
    return [{"pendulum_angle": math.radians(rng.uniform(-5.0, 5.0)), "pendulum_rate": rng.uniform(-0.2, 0.2),
             "cart_position": rng.uniform(-0.05, 0.05)} for _ in range(n)]


def stability_trials(profile: Profile, options: SimOptions, trials: int = 8, window: float = 3.0,
                     gain_sets=GAIN_SETS, reference: bool = True) -> ExperimentResult:
    duration = options.duration or 10.0
    noisy = _with_noise(profile, "pendulum_angle", ANGLE_NOISE)
    starts = trial_conditions(trials, options.seed)
    rows: list[tuple[str, str]] = []
    cases = []
    base = profile.controller_config(SEED_PROGRAM)
    for kp, ti, td in gain_sets:
        params = with_region_gains(base.params, "inverted", proportional_gain=kp, integral_time=ti,
                                   derivative_time=td)
        cases.append((f"{{{kp:g},{ti:g},{td:g}}}", (kp, ti, td), dataclasses.replace(base, params=params)))
    if reference and DEFAULT_PROGRAM in profile.controllers:
        cases.append((f"default ({DEFAULT_PROGRAM})", None, profile.controller_config(DEFAULT_PROGRAM)))
    data: dict[str, Any] = {"criteria": {"S": "inverted region throughout, no fault, max|θ| < 1° over the last "
                                              f"{window:g} s", "MS": "inverted throughout, no fault, max|θ| >= 1°",
                                         "US": "left the inverted region or faulted (travel guard, travel "
                                               "limit or any other)"},
                            "duration": duration, "trials": trials, "seed": options.seed,
                            "initial": starts, "angle_noise_deg": math.degrees(ANGLE_NOISE), "sets": {}}
    done = 0
    series = {}
    runs = run_trials(simulate_run, [dict(profile=_with_controller(noisy, "trial", config), controller="trial",
                                          duration=duration, initial=start, seed=options.seed * 1000 + i)
                                     for _, _, config in cases for i, start in enumerate(starts)], options.progress)
    for label, gains, config in cases:
        scores, amplitudes, faults = [], [], []
        for i, start in enumerate(starts):
            result = runs[done]
            s, amplitude = score(result, window)
            scores.append(s)
            amplitudes.append(math.degrees(amplitude))
            faults.append(result.fault)
            if i == 0:
                series[label] = result
            done += 1
        data["sets"][label] = {"scores": scores, "amplitude_deg": amplitudes, "faults": faults,
                               "seed_scores": SEED_TABLE.get(gains, "").split() if gains else None}
        rows.append((label, " ".join(f"{x:<2}" for x in scores)))
    width = max(14, *(len(label) + 1 for label, _ in rows))
    header = f"{'Gains/Trial':<{width}} " + " ".join(f"{i + 1:<2}" for i in range(trials))
    lines = ["simulated:", header]
    lines += [f"{label:<{width}} {cells}" for label, cells in rows]
    lines += ["", "seed 000 Table II (experiment):", "Gains/Trial    1  2  3  4  5  6  7  8"]
    lines += [f"{'{%g,%g,%g}' % g:<14} " + " ".join(f"{x:<2}" for x in SEED_TABLE[g].split()) for g in GAIN_SETS]
    counts = {label: sum(1 for x in d["scores"] if x in ("S", "MS")) for label, d in data["sets"].items()}
    seed_sets = [label for label, gains, _ in cases if gains is not None]
    best = max((counts[label] for label in seed_sets), default=0)
    winners = [label for label in seed_sets if counts[label] == best]
    if best == 0:
        verdict = "no seed gain set kept the pendulum up in any trial: {3,1,2} is not better than the others"
    elif winners == ["{3,1,2}"]:
        verdict = f"{{3,1,2}} comes out best ({best}/{trials} S or MS)"
    else:
        verdict = (f"{{3,1,2}} is {'tied for best' if '{3,1,2}' in winners else 'NOT best'}: "
                   f"best S+MS count {best}/{trials} by {', '.join(winners)}")
    lines += ["", "S+MS per set: " + ", ".join(f"{k} {v}/{trials}" for k, v in counts.items()), verdict]
    data["verdict"] = verdict
    data["s_or_ms"] = counts
    return ExperimentResult(
        title=(f"Seed 000 Table II, simulated: {trials} trials x {len(cases)} sets, {duration:g} s, "
               f"noise {math.degrees(ANGLE_NOISE):g} deg, seed {options.seed}"),
        text="\n".join(lines), data=data, ok=True, series=series)


# -- gear sweep ----------------------------------------------------------------------------------
def gear_sweep(profile: Profile, options: SimOptions, gears=GEARS, trials: int = 8) -> ExperimentResult:
    """The seed's literal flow per travel per pulse: swing-up outcome and S / MS / US counts of Table II's sets."""
    travel = profile.plant.params.travel_per_rev
    rows, data = [], {}
    for i, per_pulse in enumerate(gears):
        if options.progress:
            options.progress(i, len(gears))
        prof = _with_plant(profile, pulses_per_rev=travel / per_pulse)
        swing = swing_up(prof, [SEED_PROGRAM], SimOptions(seed=options.seed, duration=20.0)).data["runs"][SEED_PROGRAM]
        table = stability_trials(prof, SimOptions(seed=options.seed), trials=trials, reference=False).data["sets"]
        counts = {label: {k: d["scores"].count(k) for k in ("S", "MS", "US")} for label, d in table.items()}
        data[f"{per_pulse:g}"] = {"travel_per_pulse": per_pulse, "pulses_per_rev": travel / per_pulse,
                                  "swing_up": swing, "trials": counts}
        time = "-" if swing["time"] is None else f"{swing['time']:.2f} s"
        cells = "  ".join(f"{c['S']}/{c['MS']}/{c['US']}" for label, c in counts.items() if label.startswith("{"))
        rows.append(f"{per_pulse * 1e6:>8.0f} {travel / per_pulse:>8.0f} {7500 * per_pulse:>7.3f} {time:>8}  "
                    f"{swing['next'][:22]:<22} {cells}")
    header = (f"{'um/pulse':>8} {'Pn008':>8} {'7.5kHz':>7} {'swing':>8}  {'then':<22} "
              + "  ".join(f"{'{%g,%g,%g}' % g:>7}" for g in GAIN_SETS))
    note = ("S/MS/US counts of 8 trials per set; 7.5kHz = the inverted region's full-scale speed, m/s; "
            f"{travel * 1e3:g} mm per motor revolution; seed: swing-up 3.9 s, {{3,1,2}} best (6 S, 2 MS)")
    return ExperimentResult(title=f"Seed 000's literal flow, electronic gear swept, seed {options.seed}",
                            text="\n".join([header, *rows, "", note]), data={"gears": data}, ok=True)
