"""Seed 002's five experiments (section IV-B) and the KBMs of its Table III, in simulation.

Every experiment balances the rod for ``DURATION`` s from the same start:
the rod released 3° off vertical, the arm at rest (seed: "setting up the rod
and letting it self-balance"); the references are ``θ = π`` and the arm's
initial angle ``α(0)`` (section II-C: "the arm's reference is its initial
position").  A start exactly upright would leave the noise-free simulated
plant at rest, and a mass change at rest (experiment 5) would then do
nothing.  Reference tracking is therefore the return to, and the holding of,
these references.

1. reference tracking: no disturbance;
2. impulse disruptions: −5 V for 100 ms added to V_m every 4 s from 2 s;
3. step disruption: −5 V added to V_m from 6 s;
4. sinusoidal disruption: d(t) = sin(20πt) V added to V_m (10 Hz, 1 V);
5. model uncertainty: +0.1 kg on the pendulum mass from 6 s.

Key benchmarking metrics (KBMs), computed from the run's logged signals: the
angles the program received (encoder-quantised, as a rig logs them), and the
motor voltage V_m: the program's command after the ±18 V limit plus the
disturbance injected into V_m (the seed injects it "in V_m(t)", and its V_p
values carry the sign of its −5 V disturbances).  Over the whole run unless
stated:

``e_theta_rms``  deg  RMS of e_θ = θ − π.
``e_alpha_rms``  deg  RMS of e_α = α − α(0).
``os_theta``     deg  |OS_θ|: per pulse, the largest |e_θ| between its onset and
                      the next onset; the mean over the pulses.
``t_set_theta``  s    t_set,θ: per pulse, the time from its onset until |e_θ|
                      last leaves ±``SETTLING_FRACTION`` (10 %) of that pulse's
                      peak (floor: two encoder counts) before the next onset;
                      the mean over the pulses.
``alpha_off``    deg  α_off: mean of e_α from the step onset to the end.
``alpha_pp``     deg  α_p-p: max − min of e_α from ``PP_DELAY`` (1 s) after the
                      step onset to the end (the fluctuation about the new
                      offset, the step transient excluded).
``msv``          V^2  MSV_m: mean of V_m^2.
``v_peak``       V    V_p: V_m of largest magnitude, signed, from the first
                      disturbance onset to the end.

A run that faults (the rod fell) is reported with its fall time; its KBMs
cover the run up to the fall.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial

import numpy as np

from rtctl.campaign.engine import run_trials
from rtctl.machine import ExperimentResult, SimOptions
from rtctl.profile.schema import Disturbance

DURATION = 20.0
INITIAL_TILT = math.radians(3.0)
SETTLING_FRACTION = 0.10
PP_DELAY = 1.0
PULSE_START = 2.0
PULSE_INTERVAL = 4.0
STEP_TIME = 6.0
CONTROLLERS = ("lqr", "fo-lqr", "afo-lqr")
_DEG = 180.0 / math.pi

EXPERIMENTS: dict[str, str] = {
    "1": "reference tracking: balance from 3 deg off vertical, no disturbance",
    "2": "impulse disruptions: -5 V, 100 ms pulses added to Vm every 4 s from 2 s",
    "3": "step disruption: -5 V added to Vm from 6 s",
    "4": "sinusoidal disruption: d(t) = sin(20 pi t) V added to Vm",
    "5": "model uncertainty: +0.1 kg on the pendulum from 6 s",
}

#: KBM key -> (symbol as in Table III, unit)
KBM_LABELS: dict[str, tuple[str, str]] = {
    "e_theta_rms": ("e_theta,RMS", "deg"),
    "os_theta": ("|OS_theta|", "deg"),
    "t_set_theta": ("t_set,theta", "s"),
    "e_alpha_rms": ("e_alpha,RMS", "deg"),
    "alpha_off": ("alpha_off", "deg"),
    "alpha_pp": ("alpha_p-p", "deg"),
    "msv": ("MSV_m", "V^2"),
    "v_peak": ("V_p", "V"),
}

#: seed 002 Table III: experiment -> KBM -> (LQR, FO-LQR, AFO-LQR)
SEED_TABLE_III: dict[str, dict[str, tuple[float, float, float]]] = {
    "1": {"e_theta_rms": (0.55, 0.42, 0.35), "e_alpha_rms": (13.34, 11.29, 9.44), "msv": (7.42, 6.57, 4.93)},
    "2": {"e_theta_rms": (0.71, 0.58, 0.38), "os_theta": (2.62, 2.24, 1.70), "t_set_theta": (0.81, 0.73, 0.51),
          "e_alpha_rms": (13.49, 10.34, 8.87), "msv": (9.81, 8.22, 6.16), "v_peak": (-9.73, -9.62, -7.25)},
    "3": {"e_theta_rms": (0.77, 0.62, 0.52), "e_alpha_rms": (30.97, 24.18, 18.27),
          "alpha_off": (-36.68, -29.71, -20.44), "alpha_pp": (29.05, 27.68, 19.18),
          "msv": (25.78, 20.35, 19.34), "v_peak": (-11.67, -10.93, -8.98)},
    "4": {"e_theta_rms": (0.54, 0.37, 0.30), "e_alpha_rms": (10.98, 9.33, 6.61), "msv": (10.91, 9.39, 7.33)},
    "5": {"e_theta_rms": (0.92, 0.84, 0.63), "e_alpha_rms": (15.46, 12.93, 9.32), "msv": (12.73, 9.97, 8.08)},
}


@dataclass(frozen=True)
class Scenario:
    """What one experiment does to the plant."""

    initial_tilt: float
    disturbances: tuple[Disturbance, ...]
    pulses: tuple[float, ...] = ()
    step_time: float | None = None
    disturbance_start: float = 0.0


def scenario(experiment: str, duration: float = DURATION) -> Scenario:
    """The initial tilt (rad) and disturbances of ``experiment`` ("1".."5")."""
    if experiment == "1":
        return Scenario(INITIAL_TILT, ())
    if experiment == "2":
        pulses = tuple(float(p) for p in np.arange(PULSE_START, duration - 1e-9, PULSE_INTERVAL))
        return Scenario(INITIAL_TILT, (Disturbance(kind="pulse", target="voltage", start=PULSE_START, amplitude=-5.0,
                                          width=0.1, interval=PULSE_INTERVAL),),
                        pulses=pulses, disturbance_start=PULSE_START)
    if experiment == "3":
        return Scenario(INITIAL_TILT, (Disturbance(kind="step", target="voltage", start=STEP_TIME, amplitude=-5.0),),
                        step_time=STEP_TIME, disturbance_start=STEP_TIME)
    if experiment == "4":
        return Scenario(INITIAL_TILT, (Disturbance(kind="sine", target="voltage", amplitude=1.0, frequency=10.0),))
    if experiment == "5":
        return Scenario(INITIAL_TILT, (Disturbance(kind="parameter", target="pendulum_mass", start=STEP_TIME,
                                          amplitude=0.1),), disturbance_start=STEP_TIME)
    raise KeyError(experiment)


def kbms(t: np.ndarray, alpha: np.ndarray, theta: np.ndarray, voltage: np.ndarray, scene: Scenario,
         resolution: float) -> dict[str, float]:
    """The KBMs of one run (see the module docstring); angles in rad, voltage in V, t in s."""
    e_alpha = (alpha - alpha[0]) * _DEG
    e_theta = np.remainder(theta - math.pi + math.pi, 2 * math.pi) * _DEG - 180.0
    result = {
        "e_theta_rms": float(np.sqrt(np.mean(e_theta ** 2))),
        "e_alpha_rms": float(np.sqrt(np.mean(e_alpha ** 2))),
        "msv": float(np.mean(voltage ** 2)),
    }
    after = t >= scene.disturbance_start - 1e-9
    if np.any(after):
        segment = voltage[after]
        result["v_peak"] = float(segment[np.argmax(np.abs(segment))])
    if scene.pulses:
        peaks, settles = [], []
        floor = 2.0 * resolution * _DEG
        for k, onset in enumerate(scene.pulses):
            end = scene.pulses[k + 1] if k + 1 < len(scene.pulses) else t[-1] + 1e-9
            window = (t >= onset - 1e-9) & (t < end)
            if not np.any(window):
                continue
            error = np.abs(e_theta[window])
            peak = float(error.max())
            outside = np.nonzero(error > max(SETTLING_FRACTION * peak, floor))[0]
            settle = float(t[window][outside[-1]] - onset) + (t[1] - t[0]) if len(outside) else 0.0
            peaks.append(peak)
            settles.append(settle)
        if peaks:
            result["os_theta"] = float(np.mean(peaks))
            result["t_set_theta"] = float(np.mean(settles))
    if scene.step_time is not None:
        after_step = t >= scene.step_time - 1e-9
        late = t >= scene.step_time + PP_DELAY - 1e-9
        if np.any(after_step):
            result["alpha_off"] = float(np.mean(e_alpha[after_step]))
        if np.any(late):
            result["alpha_pp"] = float(np.ptp(e_alpha[late]))
    return result


def _resolution(profile) -> float:
    for channel in profile.io.inputs:
        if channel.name == "pendulum_angle" and channel.scaling is not None:
            (r0, r1), (e0, e1) = channel.scaling.raw, channel.scaling.eng
            return abs((e1 - e0) / (r1 - r0))
    return 0.0


def motor_voltage(result, scene: Scenario) -> np.ndarray:
    """V_m of a run: the applied command plus the disturbances on the plant input ``voltage``."""
    from rtctl.plant.disturbances import DisturbanceSet

    from rtctl.plugins import resolve

    model = resolve("plant", result.profile.plant.model, result.profile.path)(result.profile.plant.params)
    offsets = DisturbanceSet([d for d in scene.disturbances if d.kind != "parameter"], model)
    index = model.input_names.index("voltage")
    out = [0.0] * len(model.input_names)
    disturbance = np.empty(len(result.t))
    for k, t in enumerate(result.t):
        offsets.input_offsets(float(t), out)
        disturbance[k] = out[index]
    return result.applied["voltage"] + disturbance


def run_one(profile, experiment: str, controller: str, seed: int = 0, duration: float | None = None):
    """Simulate one controller in one experiment; returns (SimulationResult, KBMs)."""
    from rtctl.scan.session import simulate

    duration = duration or DURATION
    scene = scenario(experiment, duration)
    result = simulate(profile, controller, duration=duration,
                      initial={"pendulum_angle": scene.initial_tilt}, disturbances=scene.disturbances,
                      seed=seed)
    values = kbms(result.t, result.inputs["arm_angle"], result.inputs["pendulum_angle"],
                  motor_voltage(result, scene), scene, _resolution(profile))
    return result, values


def _improvement(baseline: float, value: float) -> float:
    return 100.0 * (abs(baseline) - abs(value)) / abs(baseline) if baseline else math.nan


def run(profile, experiment: str, controllers: list[str] | None, options: SimOptions) -> ExperimentResult:
    """Run ``experiment`` for each controller and print Table III's KBMs beside the seed's."""
    names = list(controllers or CONTROLLERS)
    seed_rows = SEED_TABLE_III[experiment]
    measured: dict[str, dict[str, float]] = {}
    falls: dict[str, float | None] = {}
    series = {}
    runs = run_trials(partial(run_one, profile, experiment, seed=options.seed, duration=options.duration), names,
                      options.progress)
    for name, (result, values) in zip(names, runs):
        measured[name] = values
        falls[name] = float(result.t[-1]) if result.fault else None
        series[name] = result
    kinds = {name: profile.controller_config(name).kind for name in names}
    seed_columns = {name: CONTROLLERS.index(kinds[name]) for name in names if kinds[name] in CONTROLLERS}
    lines = [f"{'KBM':<13} {'unit':<4} " + " ".join(f"{n + ' sim':>12} {'seed':>7}" for n in names)]
    for key in seed_rows:
        symbol, unit = KBM_LABELS[key]
        cells = []
        for name in names:
            value = measured[name].get(key, math.nan)
            seed_value = seed_rows[key][seed_columns[name]] if name in seed_columns else math.nan
            cells.append(f"{value:>12.3f} {seed_value:>7.2f}")
        lines.append(f"{symbol:<13} {unit:<4} " + " ".join(cells))
    if "lqr" in measured:
        lines.append("")
        lines.append("improvement over LQR, % (sim / seed): positive = smaller magnitude than LQR")
        for name in names:
            if kinds[name] == "lqr" or name not in seed_columns:
                continue
            parts = []
            for key in seed_rows:
                sim = _improvement(measured["lqr"].get(key, math.nan), measured[name].get(key, math.nan))
                ref = _improvement(seed_rows[key][0], seed_rows[key][seed_columns[name]])
                parts.append(f"{KBM_LABELS[key][0]} {sim:+.1f}/{ref:+.1f}")
            lines.append(f"  {name}: " + ", ".join(parts))
    for name, fell in falls.items():
        if fell is not None:
            lines.append(f"  {name}: the rod FELL at t = {fell:.3f} s (KBMs up to the fall)")
    ok = all(f is None for f in falls.values())
    data = {"experiment": experiment, "description": EXPERIMENTS[experiment],
            "measured": measured, "fell_at": falls,
            "seed": {name: {k: v[seed_columns[name]] for k, v in seed_rows.items()}
                     for name in names if name in seed_columns}}
    return ExperimentResult(title=f"seed 002 experiment {experiment}: {EXPERIMENTS[experiment]}",
                            text="\n".join(lines), data=data, ok=ok, series=series)
