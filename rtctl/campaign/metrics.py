"""The figures of one trial, from its recorded run: one flat row of numbers (and a few labels).

For every trial:

``balanced``         no fault, the run reached its duration, and the balance state
                     (``balance.state``, the true plant angle) stayed within
                     ``balance.fall_angle`` of ``balance.upright`` from the catch on;
``caught_time``      s, the catch: 0 for a trial that starts inside that band, else
                     (a swing-up) its first sample inside it (NaN: never caught);
``fell_time``        s, when it first left that band after the catch or the run
                     faulted (NaN if balanced; the end of the run if never caught);
``fault``            the runtime's fault reason, if any;
``rms.STATE``        RMS of each plant state's error from its reference (the
                     balance state: wrapped angle from upright; others: from
                     ``references``, default 0), SI, from the catch on;
``peak.OUTPUT``      max |applied output|, SI, for each analogue output channel;
``saturated.OUTPUT`` s the output was held at its limit: the limits stage changed
                     the command, or the applied value is at the channel's
                     largest ``limits`` magnitude (controllers that clip themselves);
``overruns``, ``missed_slots``, ``io_bad_cycles``
                     of the simulated scan (link latency longer than the period
                     overruns it; lost samples are bad I/O cycles).

Where the profile's experiments define them: seed 000's S / MS / US score
(``score``, ``amplitude_deg``; programs with a zoning ``region`` trace), seed
001's Table II figures (``t2.*``) and whether Table I's objectives are met,
seed 002's KBMs (``kbm.*``, with the campaign's scenario).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from rtctl.plant import build

#: seed 001 Table II figures kept per trial: column -> (state label, figure)
TABLE_II = {"t2.t_settle_x": ("x", "settling_time"), "t2.t_rise_x": ("x", "rise_time"),
            "t2.os_x": ("x", "overshoot"), "t2.ess_x": ("x", "steady_state_error"),
            "t2.t_settle_theta": ("θ", "settling_time"), "t2.os_theta": ("θ", "overshoot")}
KBMS = ("e_theta_rms", "os_theta", "t_set_theta", "e_alpha_rms", "alpha_off", "alpha_pp", "msv", "v_peak")
SEED000_WINDOW = 3.0


def analogue_outputs(profile) -> list:
    """Output channels with a physical unit (pulse frequency, voltage), not direction bits."""
    return [c for c in profile.io.outputs if c.unit != "1"]


def columns(profile) -> dict[str, str]:
    """Every metric column a trial of ``profile`` can fill, with its type (``float``, ``bool``, ``str``)."""
    model = build(profile)
    out = {"balanced": "bool", "caught_time": "float", "fell_time": "float", "fault": "str"}
    out.update({f"rms.{s}": "float" for s in model.state_names})
    for channel in analogue_outputs(profile):
        out[f"peak.{channel.name}"] = "float"
        out[f"saturated.{channel.name}"] = "float"
    out.update({"overruns": "float", "missed_slots": "float", "io_bad_cycles": "float"})
    if profile.experiments == "seed000":
        out.update({"score": "str", "amplitude_deg": "float"})
    elif profile.experiments == "seed001":
        out.update({name: "float" for name in TABLE_II})
        out.update({"t2.mean_power": "float", "t1_objectives_met": "bool"})
    elif profile.experiments == "seed002":
        out.update({f"kbm.{k}": "float" for k in KBMS})
    return out


def wrap(angle: np.ndarray) -> np.ndarray:
    """Angles to (-π, π]."""
    return np.angle(np.exp(1j * angle))


def trial_metrics(result, setup, controller: str) -> dict[str, Any]:
    """The row of figures of one :class:`~rtctl.scan.session.SimulationResult`."""
    profile = result.profile
    balance = setup.balance
    t = result.t
    error = np.abs(wrap(result.states[balance.state] - balance.upright)) if len(t) else np.zeros(0)
    inside = np.nonzero(error <= balance.fall_angle)[0]
    catch = int(inside[0]) if len(inside) else len(t)  # 0 for a trial that starts inside the band
    outside = catch + np.nonzero(error[catch:] > balance.fall_angle)[0]
    complete = result.fault is None and len(t) and t[-1] >= setup.duration - 1.5 * profile.scan.period
    row: dict[str, Any] = {"fault": result.fault,
                           "caught_time": float(t[catch] - t[0]) if catch < len(t) else math.nan}
    if len(outside):
        row["fell_time"] = float(t[outside[0]])
    elif not complete or catch == len(t):
        row["fell_time"] = float(t[-1]) if len(t) else 0.0
    else:
        row["fell_time"] = math.nan
    row["balanced"] = bool(complete and catch < len(t) and not len(outside))
    references = dict(setup.references)
    for name, values in result.states.items():
        values = values[catch:]
        if not len(values):
            continue
        e = wrap(values - balance.upright) if name == balance.state else values - references.get(name, 0.0)
        row[f"rms.{name}"] = float(np.sqrt(np.mean(e ** 2)))
    period = profile.scan.period
    for channel in analogue_outputs(profile):
        applied, commanded = result.applied[channel.name], result.outputs[channel.name]
        if not len(applied):
            continue
        clipped = np.abs(commanded - applied) > 1e-9 * np.maximum(1.0, np.abs(commanded))
        if channel.limits is not None:
            bound = max(abs(channel.limits[0]), abs(channel.limits[1]))
            clipped |= np.abs(applied) >= bound * (1.0 - 1e-9)
        row[f"peak.{channel.name}"] = float(np.max(np.abs(applied)))
        row[f"saturated.{channel.name}"] = float(np.count_nonzero(clipped) * period)
    stats = result.stats
    row.update(overruns=float(stats["overruns"]), missed_slots=float(stats["missed_slots"]),
               io_bad_cycles=float(stats["io_bad_cycles"]))
    if len(t) > 1:
        row.update(_experiment_metrics(result, setup, controller))
    return row


def _experiment_metrics(result, setup, controller: str) -> dict[str, Any]:
    profile = result.profile
    if profile.experiments == "seed000" and "region" in result.trace:
        from rtctl.experiments import seed000

        score, amplitude = seed000.score(result, SEED000_WINDOW)
        return {"score": score, "amplitude_deg": math.degrees(amplitude)}
    if profile.experiments == "seed001":
        reference = getattr(profile.controllers[controller].params, "cart_reference", None)
        if reference is None:
            return {}
        from rtctl.experiments import seed001

        figures = seed001.evaluate(result, reference)
        row = {name: _number(figures["states"][label][key]) for name, (label, key) in TABLE_II.items()}
        row["t2.mean_power"] = float(figures["mean_power"])
        row["t1_objectives_met"] = all(all(m.values()) for m in seed001.objectives(figures).values())
        return row
    if profile.experiments == "seed002":
        from rtctl.experiments import seed002

        scene = seed002.scenario(setup.experiment, setup.duration) if setup.experiment else seed002.Scenario(
            0.0, tuple(d for d in setup.disturbances if d.kind != "parameter"))
        values = seed002.kbms(result.t, result.inputs["arm_angle"], result.inputs["pendulum_angle"],
                              seed002.motor_voltage(result, scene), scene, seed002._resolution(profile))
        return {f"kbm.{k}": float(v) for k, v in values.items()}
    return {}


def _number(value) -> float:
    return math.nan if value is None else float(value)
