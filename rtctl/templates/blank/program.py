"""__NAME__'s program: the smallest complete one, a PI block from the set-point and ``y`` to ``u``.

Written with :mod:`rtctl.blocks` against :mod:`rtctl.api` only.  Add your
own logic in ``scan``: timers (``blocks.TON``), edges (``blocks.R_TRIG``),
latches, counters, limits; list every block in ``named_blocks`` so the HMI,
the dashboard and your tests can retune it as ``block.parameter``.
"""

from __future__ import annotations

from dataclasses import dataclass

from rtctl.api import ProcessImage, Program, option, quantity
from rtctl.api import blocks


@dataclass(frozen=True, kw_only=True)
class Params:
    """The loop's settings (profile: controllers.main.params)."""

    measurement: str = option("y", doc="input channel it controls")
    actuator: str = option("u", doc="output channel it drives")
    setpoint: float = quantity("1", 5.0, doc="where the measurement should be")
    gain: float = quantity("any", 1.0, minimum=0.0, exclusive_minimum=True, doc="actuator units per measurement unit")
    integral_time: float = quantity("s", 0.5, minimum=0.0, exclusive_minimum=True, doc="integral action time")
    low: float = quantity("any", 0.0, doc="lowest actuator value")
    high: float = quantity("any", 10.0, doc="highest actuator value")


class Main(blocks.BlockSet, Program):
    """A PI loop: your program starts here."""

    kind = "__NAME__-main"
    summary = "minimal PI loop"
    trace_names = ("error",)

    def __init__(self, params: Params) -> None:
        super().__init__()
        self.p = params
        self.pi = blocks.Pid(gain=params.gain, integral_time=params.integral_time,
                             output_low=params.low, output_high=params.high, name="pi")
        self.named_blocks = {"pi": self.pi}

    def bind(self, image: ProcessImage) -> None:
        self._y = image.input_index(self.p.measurement)
        self._u = image.output_index(self.p.actuator)

    def scan(self, t: float, dt: float, image: ProcessImage) -> str | None:
        y = image.inputs[self._y]
        image.outputs[self._u] = self.pi.update(self.p.setpoint, y, dt)
        self.trace[0] = self.p.setpoint - y
        return None


def make(params: Params, profile) -> Main:
    """The program factory the profile names (``kind: ./program.py:make``)."""
    return Main(params)
