"""Seed 001's comparison on ``gobilda-cart``: Table II for LQR, PD and MPC.

``rtctl sim --profile gobilda-cart [--controller lqr|pd|mpc ...]``: each
controller runs 25 s from rest towards ``r_x = 0.5 m``, ``r_θ = 0`` on the
simulated plant (the real executor, the limits stage with the saturation
rule, the simulated clock).  The table gives the metrics of
:mod:`rtctl.machines.gobilda_cart.performance` for x, θ, ẋ, θ̇, the average electrical power,
the cost of transport and the controller's own compute time over the run,
beside the seed's Table II, with the Table I objectives marked.
"""

from __future__ import annotations

import math

import numpy as np

from rtctl.machine import ExperimentResult, SimOptions
from rtctl.machines.gobilda_cart import performance as metrics

EXPERIMENTS = {
    "table-ii": "Table II: 25 s from rest to r_x = 0.5 m; settling, rise, OS, e_ss, power, COT, compute time",
}

DURATION = 25.0
CONTROLLERS = ("lqr", "pd", "mpc")
STATES = (("x", "cart_position"), ("θ", "pendulum_angle"), ("ẋ", "cart_velocity"), ("θ̇", "pendulum_rate"))
#: the seed's initial condition: all states 0 (the profile's own initial tilt is overridden)
FROM_REST = {name: 0.0 for _, name in STATES}

#: seed 001 Table II as printed: (t_settle, t_rise, OS, e_ss, COT) per state, then P̄ and t_comp
SEED_TABLE_II = {
    "lqr": {"x": (15.3, 10.6, 0.02, 0.02, 80.0), "θ": (3.8, None, 0.04, 0.005, 20.1),
            "ẋ": (0.2, None, 0.05, -0.001, 1.04), "θ̇": (1.4, None, 0.06, -0.002, 7.4),
            "power": 18.0, "compute": 0.12},
    "pd": {"x": (15.4, 10.6, 0.008, 0.008, 32.6), "θ": (11.1, None, 0.05, 0.004, 22.9),
           "ẋ": (0.1, None, 0.05, 0.00, 0.5), "θ̇": (3.2, None, 0.05, -0.001, 6.5),
           "power": 7.05, "compute": 0.33},
    "mpc": {"x": (7.2, 4.8, 0.0, 0.00, 30.3), "θ": (0.2, None, 0.005, 0.00, 0.7),
            "ẋ": (3.6, None, 0.2, 0.00, 15.2), "θ̇": (0.47, None, 0.4, 0.00, 2.0),
            "power": 14.4, "compute": 76.9},
}

#: seed 001 Table I: upper bounds on t_settle, t_rise, OS and |e_ss| (None: no objective)
OBJECTIVES = {"x": (16.0, 10.0, 0.1, 0.02), "θ": (10.0, None, 0.1, 0.05)}


def evaluate(run, cart_reference: float) -> dict:
    """Table II figures of one :class:`~rtctl.scan.session.SimulationResult`."""
    plant = run.profile.plant
    from rtctl.plugins import resolve

    model = resolve("plant", plant.model, run.profile.path)(plant.params)
    t = run.t
    names = model.state_names
    states = np.column_stack([run.states[n] for n in names])
    voltage = run.applied["voltage"]
    power = np.fromiter((model.electrical_power(x, (u,)) for x, u in zip(states, voltage)),
                        dtype=float, count=len(t))
    mean_power = metrics.average_power(t, power)
    params = plant.params
    # eq. (47) as printed: ω = ẋ / r_m, the output-shaft speed, no gear ratio in the back-EMF
    literal_current = (voltage - params.back_emf_constant * run.states["cart_velocity"] / params.pulley_radius) \
        / params.winding_resistance
    literal_power = metrics.average_power(t, voltage * literal_current)
    total_mass = params.cart_mass + params.pendulum_mass
    rows = {}
    for label, name in STATES:
        y = run.states[name]
        final = cart_reference if name == "cart_position" else 0.0
        settle = metrics.settling_time(t, y, final)
        rows[label] = {
            "settling_time": settle,
            "rise_time": metrics.rise_time(t, y, final),
            "overshoot": metrics.overshoot(y, final),
            "steady_state_error": metrics.steady_state_error(y, final),
            "cost_of_transport": metrics.cost_of_transport(mean_power, total_mass, params.gravity,
                                                           abs(cart_reference), settle),
        }
    return {"states": rows, "mean_power": mean_power, "mean_power_eq47_literal": literal_power, "compute": float(np.sum(run.compute)),
            "compute_median": float(np.median(run.compute)) if len(run.compute) else 0.0,
            "peak_voltage": float(np.max(np.abs(voltage))), "fault": run.fault,
            "status": {k: (v if isinstance(v, (int, float, str)) else float(v))
                       for k, v in run.program.status().items()}}


def objectives(figures: dict) -> dict[str, dict[str, bool]]:
    """Table I: which objectives each state meets (``True`` met, ``False`` missed)."""
    marks = {}
    for label, bounds in OBJECTIVES.items():
        row = figures["states"][label]
        values = (row["settling_time"], row["rise_time"], row["overshoot"], abs(row["steady_state_error"]))
        keys = ("settling_time", "rise_time", "overshoot", "steady_state_error")
        marks[label] = {k: (v is not None and v <= b) for k, v, b in zip(keys, values, bounds) if b is not None}
    return marks


def _fmt(value, digits: int = 3) -> str:
    if value is None:
        return "-"
    if isinstance(value, float) and math.isinf(value):
        return "inf"
    return f"{value:.{digits}g}"


def _mark(marks: dict, label: str, key: str) -> str:
    if label not in marks or key not in marks[label]:
        return " "
    return "+" if marks[label][key] else "!"


def format_table(results: dict[str, dict]) -> str:
    """Table II as text: measured | seed, with Table I marks (+ met, ! missed)."""
    header = (f"{'':4}{'':3} {'t_settle s':>17} {'t_rise s':>17} {'OS':>19} {'e_ss':>19} "
              f"{'COT':>15} {'P W':>13} {'t_comp s':>16}")
    lines = [header, f"{'':8}{'(measured | seed; + meets Table I, ! misses it)':>60}"]
    for name, figures in results.items():
        seed = SEED_TABLE_II.get(name, {})
        marks = objectives(figures)
        for i, (label, _) in enumerate(STATES):
            row = figures["states"][label]
            s = seed.get(label, (None,) * 5)
            cells = [
                f"{_fmt(row['settling_time']):>6}{_mark(marks, label, 'settling_time')}| {_fmt(s[0]):>6}",
                f"{_fmt(row['rise_time']):>6}{_mark(marks, label, 'rise_time')}| {_fmt(s[1]):>6}",
                f"{_fmt(row['overshoot'], 2):>8}{_mark(marks, label, 'overshoot')}| {_fmt(s[2], 2):>6}",
                f"{_fmt(row['steady_state_error'], 2):>8}{_mark(marks, label, 'steady_state_error')}| {_fmt(s[3], 2):>6}",
                f"{_fmt(row['cost_of_transport']):>6} | {_fmt(s[4]):>5}",
            ]
            tail = ""
            if i == 0:
                tail = (f" {_fmt(figures['mean_power']):>5} | {_fmt(seed.get('power')):>4}"
                        f" {_fmt(figures['compute'], 2):>6} | {_fmt(seed.get('compute')):>5}")
            lines.append(f"{name.upper() if i == 0 else '':4}{label:3} " + "  ".join(cells) + tail)
        lines.append(f"{'':8}P with eq. (47) as printed (omega = xdot / r_m, no gear ratio): "
                     f"{_fmt(figures['mean_power_eq47_literal'])} W; peak |u| applied "
                     f"{_fmt(figures['peak_voltage'])} V")
        if figures["fault"]:
            lines.append(f"    fault: {figures['fault']}")
    return "\n".join(lines)


def run(profile, experiment: str, controllers: list[str] | None, options: SimOptions) -> ExperimentResult:
    """Run ``table-ii`` for ``controllers`` (default lqr, pd, mpc) and build the table."""
    from rtctl.errors import ConfigError
    from rtctl.scan.session import simulate

    if experiment not in EXPERIMENTS:
        raise ConfigError(f"experiment {experiment!r}: {profile.name} has {', '.join(EXPERIMENTS)}")
    names = list(controllers) if controllers else [c for c in CONTROLLERS if c in profile.controllers]
    duration = options.duration if options.duration is not None else DURATION
    results, series = {}, {}
    for i, name in enumerate(names):
        if options.progress is not None:
            options.progress(i, len(names))
        reference = profile.controller_config(name).params.cart_reference
        run_ = simulate(profile, name, duration=duration, seed=options.seed, initial=FROM_REST)
        results[name] = evaluate(run_, reference)
        results[name]["objectives"] = objectives(results[name])
        series[name] = run_
    if options.progress is not None:
        options.progress(len(names), len(names))
    text = format_table(results)
    ok = all(r["fault"] is None for r in results.values())
    title = f"Seed 001 Table II on {profile.name}: {duration:g} s from rest, r_x = 0.5 m, r_θ = 0"
    return ExperimentResult(title=title, text=text, data={"controllers": results, "seed": SEED_TABLE_II},
                            ok=ok, series=series)
