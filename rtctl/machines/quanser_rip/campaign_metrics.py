"""Seed 002's figures of a campaign trial: the key behavioural measures (KBMs) of Table III.

Judged with the campaign's scenario (``experiment:``, whose pulses and step
time the KBMs are timed from), or with the trial's own disturbances when the
spec names none.
"""

from __future__ import annotations

from typing import Any

KBMS = ("e_theta_rms", "os_theta", "t_set_theta", "e_alpha_rms", "alpha_off", "alpha_pp", "msv", "v_peak")
COLUMNS = {f"kbm.{k}": "float" for k in KBMS}


def trial_metrics(result, setup, controller: str) -> dict[str, Any]:
    """``kbm.*`` of one trial (deg, s, V², V as in Table III)."""
    from rtctl.machines.quanser_rip import experiments as seed002

    scene = seed002.scenario(setup.experiment, setup.duration) if setup.experiment else seed002.Scenario(
        0.0, tuple(d for d in setup.disturbances if d.kind != "parameter"))
    values = seed002.kbms(result.t, result.inputs["arm_angle"], result.inputs["pendulum_angle"],
                          seed002.motor_voltage(result, scene), scene, seed002._resolution(result.profile))
    return {f"kbm.{k}": float(v) for k, v in values.items()}
