"""A PI set-point loop: the user's own program for the generic-machine examples, next to their profiles.

Written against ``rtctl.api`` only, as a user's program is.  Positional PI with
clamping anti-windup: the integral stops while the output sits at a limit and
the error would drive it further.
"""

from __future__ import annotations

from dataclasses import dataclass

from rtctl.api import ConfigError, ProcessImage, Program, option, quantity


@dataclass(frozen=True, kw_only=True)
class Params:
    measured: str = option(doc="input channel of the controlled signal (a level, a speed)")
    actuator: str = option(doc="output channel of the manipulated variable (a pump or motor voltage)")
    setpoint: float = quantity("any", doc="set-point, in the measured channel's unit")
    proportional_gain: float = quantity("any", minimum=0.0, doc="output per unit of error")
    integral_time: float = quantity("s", minimum=0.0, exclusive_minimum=True, doc="integral action time")
    low: float = quantity("any", doc="lowest output")
    high: float = quantity("any", doc="highest output")


class PILoop(Program):
    """PI control of one measured signal by one actuator."""

    kind = "pi-loop"
    summary = "PI set-point loop (positional, clamping anti-windup)"
    trace_names = ("setpoint", "error")
    Params = Params

    def __init__(self, params: Params, profile) -> None:
        super().__init__()
        if params.low >= params.high:
            raise ConfigError(f"pi-loop: expected low < high, found {params.low} >= {params.high}")
        self.p = params
        self.integral = 0.0

    def bind(self, image: ProcessImage) -> None:
        self.measured = image.input_index(self.p.measured)
        self.actuator = image.output_index(self.p.actuator)

    def start(self, t: float) -> None:
        self.integral = 0.0

    def scan(self, t: float, dt: float, image: ProcessImage) -> str | None:
        p = self.p
        error = p.setpoint - image.inputs[self.measured]
        u = p.proportional_gain * (error + self.integral / p.integral_time)
        if p.low < u < p.high or (u >= p.high and error < 0.0) or (u <= p.low and error > 0.0):
            self.integral += error * dt
        u = p.proportional_gain * (error + self.integral / p.integral_time)
        image.outputs[self.actuator] = p.low if u < p.low else p.high if u > p.high else u
        self.trace[0] = p.setpoint
        self.trace[1] = error
        return None
