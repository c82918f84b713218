"""__NAME__'s program: hold the tank level at its set-point with the inflow pump.

Written with :mod:`rtctl.blocks` against :mod:`rtctl.api` only, as any
program of yours can be.  Every scan (the executor passes ``t`` and ``dt``)::

    level ──► setpoint RAMP ──► PID (PI, clamping anti-windup, 0..10 V) ──► pump
          └─► TON(level > high_level, alarm_delay) ──► high_alarm (trace)
          └─► level > trip_level ──► fault: safe outputs (pump off)

Online parameters (the HMI map, the dashboard, ``rtctl.testing``'s
``set_parameters``): ``setpoint`` and every block's, as ``block.parameter``:
``level.gain``, ``level.integral_time``, ``setpoint_ramp.rise_rate``,
``high_level.preset_time`` ...
"""

from __future__ import annotations

from dataclasses import dataclass

from rtctl.api import ProcessImage, Program, option, quantity
from rtctl.api import blocks

#: fault reasons: constants, never formatted in the scan
OVERFLOW = "tank overflow: level above trip_level"
_SETPOINT = blocks.Range(0.0, unit="m")


@dataclass(frozen=True, kw_only=True)
class Params:
    """The level loop's settings (profile: controllers.level.params)."""

    level: str = option("level", doc="input channel of the measured level (m)")
    pump: str = option("pump", doc="output channel of the pump voltage (V)")
    setpoint: float = quantity("m", 0.5, minimum=0.0, doc="level set-point")
    setpoint_rate: float = quantity("m/s", 0.2, minimum=0.0, exclusive_minimum=True,
                                    doc="fastest set-point change (a new set-point is ramped)")
    gain: float = quantity("any", 40.0, minimum=0.0, exclusive_minimum=True, doc="V per m of level error")
    integral_time: float = quantity("s", 2.0, minimum=0.0, exclusive_minimum=True, doc="integral action time")
    pump_low: float = quantity("V", 0.0, doc="lowest pump voltage")
    pump_high: float = quantity("V", 10.0, doc="highest pump voltage")
    high_level: float = quantity("m", 1.0, doc="the high-level alarm's threshold")
    alarm_delay: float = quantity("s", 2.0, minimum=0.0, doc="the level must stay high this long to alarm")
    trip_level: float = quantity("m", 1.15, doc="above this the runtime faults (pump off)")


class LevelControl(blocks.BlockSet, Program):
    """PI level control of a tank by its pump voltage."""

    kind = "__NAME__-level"
    summary = "PI level control (ramped set-point, high-level alarm, overflow trip)"
    trace_names = ("setpoint", "error", "high_alarm")

    def __init__(self, params: Params) -> None:
        super().__init__()
        self.p = params
        self.setpoint = params.setpoint
        self.setpoint_ramp = blocks.Ramp(params.setpoint_rate, name="setpoint_ramp")
        self.level = blocks.Pid(gain=params.gain, integral_time=params.integral_time,
                                output_low=params.pump_low, output_high=params.pump_high,
                                anti_windup="clamping", name="level")
        self.high_level = blocks.TON(params.alarm_delay, name="high_level")
        self.named_blocks = {"setpoint_ramp": self.setpoint_ramp, "level": self.level,
                             "high_level": self.high_level}

    def bind(self, image: ProcessImage) -> None:
        self._level = image.input_index(self.p.level)
        self._pump = image.output_index(self.p.pump)

    def start(self, t: float) -> None:
        self.setpoint_ramp.reset()       # the ramp starts at the first set-point it is given

    def scan(self, t: float, dt: float, image: ProcessImage) -> str | None:
        level = image.inputs[self._level]
        target = self.setpoint_ramp.update(self.setpoint, dt)
        image.outputs[self._pump] = self.level.update(target, level, dt)
        alarm = self.high_level.update(level > self.p.high_level, t)
        trace = self.trace
        trace[0] = target
        trace[1] = target - level
        trace[2] = 1.0 if alarm else 0.0
        return OVERFLOW if level > self.p.trip_level else None

    def parameters(self) -> dict[str, float]:
        return {"setpoint": self.setpoint, **super().parameters()}

    def set_parameter(self, name: str, value: float) -> None:
        if name == "setpoint":
            self.setpoint = _SETPOINT.check(self.kind, name, value)
        else:
            super().set_parameter(name, value)


def make(params: Params, profile) -> LevelControl:
    """The program factory the profile names (``kind: ./program.py:make``)."""
    return LevelControl(params)
