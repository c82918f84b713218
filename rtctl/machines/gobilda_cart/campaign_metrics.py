"""Seed 001's figures of a campaign trial: Table II's step figures, the mean power, Table I's objectives.

Filled for controllers with a ``cart_reference`` (the step a Table II run
makes); a figure the seed leaves undefined (a rise time of a state whose
final value is 0) is NaN.
"""

from __future__ import annotations

import math
from typing import Any

#: Table II figures kept per trial: column -> (state label, figure)
TABLE_II = {"t2.t_settle_x": ("x", "settling_time"), "t2.t_rise_x": ("x", "rise_time"),
            "t2.os_x": ("x", "overshoot"), "t2.ess_x": ("x", "steady_state_error"),
            "t2.t_settle_theta": ("θ", "settling_time"), "t2.os_theta": ("θ", "overshoot")}
COLUMNS = {**{name: "float" for name in TABLE_II}, "t2.mean_power": "float", "t1_objectives_met": "bool"}


def trial_metrics(result, setup, controller: str) -> dict[str, Any]:
    """Table II's figures (s, m, rad, W) of one trial and whether Table I's objectives are met."""
    reference = getattr(result.profile.controllers[controller].params, "cart_reference", None)
    if reference is None:
        return {}
    from rtctl.machines.gobilda_cart import experiments

    figures = experiments.evaluate(result, reference)
    row = {name: _number(figures["states"][label][key]) for name, (label, key) in TABLE_II.items()}
    row["t2.mean_power"] = float(figures["mean_power"])
    row["t1_objectives_met"] = all(all(m.values()) for m in experiments.objectives(figures).values())
    return row


def _number(value) -> float:
    return math.nan if value is None else float(value)
