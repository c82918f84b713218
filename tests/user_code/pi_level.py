"""A PI level controller with anti-windup by conditional integration."""

from __future__ import annotations

from dataclasses import dataclass

from rtctl.api import ConfigError, Program, number, option, quantity

OVERFLOW = "tank level above the high alarm"


@dataclass(frozen=True, kw_only=True)
class Params:
    """Set point, gains and the pump's range."""

    setpoint: float = quantity("m", 0.5, minimum=0.0, doc="level set point")
    proportional_gain: float = number(100.0, minimum=0.0, doc="pump volts per metre of level error, V/m")
    integral_time: float = quantity("s", 3.0, minimum=0.0, exclusive_minimum=True, doc="reset time")
    output_low: float = quantity("V", 0.0, doc="lowest pump voltage")
    output_high: float = quantity("V", 10.0, doc="highest pump voltage")
    high_alarm: float = quantity("m", 0.95, doc="level that trips the program's fault")
    level: str = option("level", doc="input channel of the level")
    pump: str = option("pump_voltage", doc="output channel of the pump voltage")


class PiLevel(Program):
    """PI level loop: pump voltage from the level error, integral held while the pump saturates."""

    kind = "pi-level"
    summary = "PI level controller with conditional-integration anti-windup"
    trace_names = ("error", "integral")

    def __init__(self, params: Params) -> None:
        super().__init__()
        if params.output_high <= params.output_low:
            raise ConfigError(f"pi-level: output_high {params.output_high} V must exceed output_low "
                              f"{params.output_low} V")
        self.params = params
        self.kp = params.proportional_gain
        self.ti = params.integral_time
        self.low, self.high = params.output_low, params.output_high
        self.setpoint = params.setpoint
        self.alarm = params.high_alarm
        self.integral = 0.0

    def bind(self, image) -> None:
        self.level_index = image.input_index(self.params.level)
        self.pump_index = image.output_index(self.params.pump)

    def start(self, t: float) -> None:
        self.integral = 0.0

    def scan(self, t, dt, image):
        level = image.inputs[self.level_index]
        if level > self.alarm:
            return OVERFLOW
        error = self.setpoint - level
        u = self.kp * (error + self.integral / self.ti)
        if self.low < u < self.high or (u >= self.high and error < 0.0) or (u <= self.low and error > 0.0):
            self.integral += error * dt
        u = self.high if u > self.high else (self.low if u < self.low else u)
        image.outputs[self.pump_index] = u
        trace = self.trace
        trace[0] = error
        trace[1] = self.integral
        return None

    def parameters(self):
        return {"setpoint": self.setpoint}

    def set_parameter(self, name, value):
        if name != "setpoint" or not 0.0 <= value < self.alarm:
            raise ConfigError(f"pi-level: setpoint must be in [0, {self.alarm}) m, found {name}={value}")
        self.setpoint = float(value)


def make(params: Params, profile) -> PiLevel:
    """PI level controller (a factory, as rtctl calls it: params and the profile)."""
    return PiLevel(params)
