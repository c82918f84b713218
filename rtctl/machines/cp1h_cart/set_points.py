"""The two PID(190) set-value words of the plc-flow as engineering set points, for operators.

The SV word of a PID(190) block is a PV count (0..65535 over the loop's PV
range), so its word range is the sensor's range, not what the machine can
hold: SV 0 on the angle loop asks for the pendulum at -180°.  The HMI and the
dashboard write ``setpoint.angle`` (rad, 0 = upright) and ``setpoint.cart``
(m, 0 = centre) instead, an SCL rung each way: the value through the loop's PV
scaling onto the SV word (rounded, as the rung stores it), and the word back.
The profile's ``hmi`` map states the safe range (``minimum``/``maximum``,
checked against ``balance`` and ``travel`` at load) and the ``max_step`` of
each.
"""

from __future__ import annotations

from collections.abc import Mapping

from rtctl.blocks.block import Block, Range
from rtctl.blocks.pid190 import Pid190
from rtctl.blocks.scl import LinearScale
from rtctl.errors import ConfigError

#: SI unit of each loop's set point
UNITS = {"angle": "rad", "cart": "m"}


class SetPoints(Block):
    """``angle`` (rad) and ``cart`` (m): each PID(190) block's SV word through its PV scaling.

    Parameters
    ----------
    pids
        The PID(190) block of each loop, by loop name.
    scales
        The loop's PV scaling (SI -> PV word, rounded and clamped to the word range).
    """

    __slots__ = ("name", "pids", "scales", "inverses", "limits")

    def __init__(self, pids: Mapping[str, Pid190], scales: Mapping[str, LinearScale]) -> None:
        self.name = "setpoint"
        self.pids = dict(pids)
        self.scales = dict(scales)
        self.inverses = {loop: scale.inverse() for loop, scale in self.scales.items()}
        self.limits = {loop: Range(*sorted(inverse(v) for v in (scale.low, scale.high)), unit=UNITS[loop])
                       for (loop, scale), inverse in zip(self.scales.items(), self.inverses.values())}

    def parameters(self) -> dict[str, float]:
        return {loop: self.inverses[loop](float(pid.words.set_value)) for loop, pid in self.pids.items()}

    def check_parameter(self, name: str, value: float) -> float:
        limits = self.limits.get(name)
        if limits is None:
            raise ConfigError(f"{self.label}: no online parameter {name!r}; it has {sorted(self.limits)}")
        return limits.check(self.label, name, value)

    def _apply(self, name: str, value: float) -> None:
        self.pids[name].set_parameter("set_value", self.scales[name](value))
