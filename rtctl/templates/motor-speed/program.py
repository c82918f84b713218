"""__NAME__'s program: hold the motor's speed at its set-point through the drive voltage.

Written with :mod:`rtctl.blocks` against :mod:`rtctl.api` only.  Every scan::

    setpoint ──► RAMP (acceleration) ──► PID (clamping anti-windup, +-24 V) ──► voltage
    TON(voltage at its limit and speed below 10 % of the set-point, stall_delay) ──► fault: stalled
    |speed| > overspeed ──► fault: overspeed

Online parameters: ``setpoint`` and ``speed.gain``, ``speed.integral_time``,
``speed.derivative_time``, ``ramp.rise_rate``, ``stall.preset_time`` ...
"""

from __future__ import annotations

from dataclasses import dataclass

from rtctl.api import ProcessImage, Program, number, option, quantity
from rtctl.api import blocks

STALLED = "motor stalled: full voltage and no speed for stall_delay"
OVERSPEED = "overspeed: |speed| above the overspeed limit"
_SETPOINT = blocks.Range(unit="rad/s")


@dataclass(frozen=True, kw_only=True)
class Params:
    """The speed loop's settings (profile: controllers.speed.params)."""

    speed: str = option("speed", doc="input channel of the measured speed (rad/s)")
    voltage: str = option("voltage", doc="output channel of the drive voltage (V)")
    setpoint: float = quantity("rad/s", 100.0, doc="speed set-point")
    acceleration: float = number(500.0, minimum=0.0, exclusive_minimum=True,
                                 doc="the set-point's ramp, rad/s per s")
    gain: float = quantity("any", 0.05, minimum=0.0, exclusive_minimum=True, doc="V per rad/s of speed error")
    integral_time: float = quantity("s", 0.04, minimum=0.0, exclusive_minimum=True, doc="integral action time")
    derivative_time: float = quantity("s", 0.0, minimum=0.0, doc="derivative time (on the measurement)")
    derivative_filter: float = quantity("1", 10.0, minimum=0.0, exclusive_minimum=True,
                                        doc="N: the derivative's filter time is derivative_time / N")
    voltage_limit: float = quantity("V", 24.0, minimum=0.0, exclusive_minimum=True, doc="largest |voltage|")
    stall_delay: float = quantity("s", 1.0, minimum=0.0, doc="full voltage without speed this long: stalled")
    overspeed: float = quantity("rad/s", 250.0, minimum=0.0, exclusive_minimum=True, doc="trip above this |speed|")


class SpeedControl(blocks.BlockSet, Program):
    """PID speed control of a DC motor by its voltage."""

    kind = "__NAME__-speed"
    summary = "PID speed control (acceleration ramp, stall and overspeed trips)"
    trace_names = ("setpoint", "error")

    def __init__(self, params: Params) -> None:
        super().__init__()
        self.p = params
        self.setpoint = params.setpoint
        self.ramp = blocks.Ramp(params.acceleration, name="ramp")
        self.speed = blocks.Pid(gain=params.gain, integral_time=params.integral_time,
                                derivative_time=params.derivative_time, derivative_filter=params.derivative_filter,
                                output_low=-params.voltage_limit, output_high=params.voltage_limit,
                                anti_windup="clamping", name="speed")
        self.stall = blocks.TON(params.stall_delay, name="stall")
        self.named_blocks = {"ramp": self.ramp, "speed": self.speed, "stall": self.stall}

    def bind(self, image: ProcessImage) -> None:
        self._speed = image.input_index(self.p.speed)
        self._voltage = image.output_index(self.p.voltage)

    def start(self, t: float) -> None:
        self.ramp.reset(0.0)             # from standstill

    def scan(self, t: float, dt: float, image: ProcessImage) -> str | None:
        speed = image.inputs[self._speed]
        target = self.ramp.update(self.setpoint, dt)
        voltage = self.speed.update(target, speed, dt)
        image.outputs[self._voltage] = voltage
        self.trace[0] = target
        self.trace[1] = target - speed
        limit = self.p.voltage_limit
        stalled = abs(voltage) >= limit and abs(speed) < 0.1 * abs(target)
        if self.stall.update(stalled, t):
            return STALLED
        return OVERSPEED if abs(speed) > self.p.overspeed else None

    def parameters(self) -> dict[str, float]:
        return {"setpoint": self.setpoint, **super().parameters()}

    def set_parameter(self, name: str, value: float) -> None:
        if name == "setpoint":
            self.setpoint = _SETPOINT.check(self.kind, name, value)
        else:
            super().set_parameter(name, value)


def make(params: Params, profile) -> SpeedControl:
    """The program factory the profile names (``kind: ./program.py:make``)."""
    return SpeedControl(params)
