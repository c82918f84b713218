"""A PI level controller for the tank-level example: the user's own program, next to its profile.

Written against ``rtctl.api`` only, as a user's program is.  Positional PI with
clamping anti-windup: the integral stops while the output sits at a limit and
the error would drive it further.
"""

from __future__ import annotations

from dataclasses import dataclass

from rtctl.api import ConfigError, ProcessImage, Program, option, quantity


@dataclass(frozen=True, kw_only=True)
class Params:
    level: str = option("level", doc="input channel of the measured level (m)")
    pump: str = option("pump", doc="output channel of the pump voltage (V)")
    setpoint: float = quantity("m", doc="level set-point")
    proportional_gain: float = quantity("any", minimum=0.0, doc="V per m of error")
    integral_time: float = quantity("s", minimum=0.0, exclusive_minimum=True, doc="integral action time")
    low: float = quantity("V", 0.0, doc="lowest pump voltage")
    high: float = quantity("V", 10.0, doc="highest pump voltage")


class TankPI(Program):
    """PI level control of a tank by its pump voltage."""

    kind = "tank-pi"
    summary = "PI level control (positional, clamping anti-windup)"
    trace_names = ("setpoint", "error")
    Params = Params

    def __init__(self, params: Params, profile) -> None:
        super().__init__()
        if params.low >= params.high:
            raise ConfigError(f"tank-pi: expected low < high, found {params.low} >= {params.high}")
        self.p = params
        self.integral = 0.0

    def bind(self, image: ProcessImage) -> None:
        self.level = image.input_index(self.p.level)
        self.pump = image.output_index(self.p.pump)

    def start(self, t: float) -> None:
        self.integral = 0.0

    def scan(self, t: float, dt: float, image: ProcessImage) -> str | None:
        p = self.p
        error = p.setpoint - image.inputs[self.level]
        u = p.proportional_gain * (error + self.integral / p.integral_time)
        if p.low < u < p.high or (u >= p.high and error < 0.0) or (u <= p.low and error > 0.0):
            self.integral += error * dt
        u = p.proportional_gain * (error + self.integral / p.integral_time)
        image.outputs[self.pump] = p.low if u < p.low else p.high if u > p.high else u
        self.trace[0] = p.setpoint
        self.trace[1] = error
        return None
