"""A gravity-drained tank filled by a pump: the level follows Torricelli's law."""

from __future__ import annotations

import math
from dataclasses import dataclass

from rtctl.api import ConfigError, PlantModel, number, quantity


@dataclass(frozen=True, kw_only=True)
class Params:
    """The tank's physical constants (SI)."""

    area: float = number(0.005, minimum=0.0, exclusive_minimum=True, doc="tank cross-section, m^2")
    outlet_coefficient: float = number(2.0e-4, minimum=0.0, doc="outflow = c * sqrt(level), m^2.5/s")
    pump_gain: float = number(1.0e-4, minimum=0.0, exclusive_minimum=True, doc="inflow per pump volt, m^3/(s*V)")
    height: float = quantity("m", 1.0, minimum=0.0, exclusive_minimum=True, doc="level at which the tank overflows")

    def __post_init__(self) -> None:
        if self.outlet_coefficient * math.sqrt(self.height) > self.pump_gain * 10.0:
            raise ConfigError(f"tank: a full tank drains {self.outlet_coefficient * math.sqrt(self.height):.3g} m^3/s, "
                              f"more than the pump fills at 10 V ({self.pump_gain * 10.0:.3g} m^3/s)")


class Tank(PlantModel):
    """Pump-filled tank draining through an outlet (Torricelli)."""

    model = "tank"
    state_names = ("level",)
    input_names = ("pump_voltage",)
    output_names = ("level",)
    Params = Params

    def __init__(self, params: Params) -> None:
        self.params = params
        self.area = params.area
        self.outlet = params.outlet_coefficient
        self.pump_gain = params.pump_gain
        self.height = params.height

    def derivatives(self, t, x, u):
        level = x[0] if x[0] > 0.0 else 0.0
        voltage = u[0] if u[0] > 0.0 else 0.0       # the pump does not run backwards
        return [(self.pump_gain * voltage - self.outlet * math.sqrt(level)) / self.area]

    def measure(self, x, u):
        return [x[0]]

    def constrain(self, x):
        level = x[0]
        return [0.0 if level < 0.0 else (self.height if level > self.height else level)]

    def parameter(self, name: str) -> float:
        return float(getattr(self.params, name))
