"""A user's own PI level program on plain floats."""

from __future__ import annotations

from dataclasses import dataclass

from rtctl.api import Program, quantity


@dataclass(frozen=True, kw_only=True)
class Params:
    setpoint: float = quantity("m", 0.5, doc="level setpoint")
    proportional_gain: float = quantity("1", 20.0, doc="V per m")
    integral_time: float = quantity("s", 20.0, minimum=0.0, exclusive_minimum=True)


class LevelPi(Program):
    kind = "level-pi"
    summary = "PI on the tank level"
    trace_names = ("error",)

    def __init__(self, params: Params) -> None:
        super().__init__()
        self.p = params
        self.integral = 0.0

    def bind(self, image) -> None:
        self._level = image.input_index("level")
        self._pump = image.output_index("pump_voltage")

    def scan(self, t, dt, image):
        error = self.p.setpoint - image.inputs[self._level]
        self.integral += error * dt / self.p.integral_time
        image.outputs[self._pump] = self.p.proportional_gain * (error + self.integral)
        self.trace[0] = error
        return None


def make(params: Params, profile) -> LevelPi:
    return LevelPi(params)
