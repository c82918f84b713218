"""A user's own plant: a gravity-drained tank filled by a pump (the test of a campaign on a loop that is not a pendulum)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from rtctl.api import PlantModel, quantity


@dataclass(frozen=True, kw_only=True)
class Params:
    area: float = quantity("1", 0.5, minimum=0.0, exclusive_minimum=True, doc="tank cross-section, m^2")
    pump_gain: float = quantity("1", 0.004, minimum=0.0, doc="pump flow per volt, m^3/s/V")
    outflow_coefficient: float = quantity("1", 0.02, minimum=0.0, doc="drain, m^2.5/s: q_out = c sqrt(level)")


class Tank(PlantModel):
    """Level of a tank with a pump and a gravity drain: A dh/dt = k_p V - c sqrt(h)."""

    model = "tank"
    state_names = ("level",)
    input_names = ("pump_voltage",)
    output_names = ("level",)
    Params = Params

    def __init__(self, params: Params) -> None:
        self.params = params

    def derivatives(self, t, x, u):
        level = x[0] if x[0] > 0.0 else 0.0
        return [(self.params.pump_gain * u[0] - self.params.outflow_coefficient * math.sqrt(level)) / self.params.area]

    def measure(self, x, u):
        return [x[0]]

    def constrain(self, x):
        return [x[0] if x[0] > 0.0 else 0.0]

