"""A DC motor's speed: the user's own PlantModel, next to its profile (rtctl.api only).

Armature circuit and rotor, SI::

    L di/dt = V - R i - K w          J dw/dt = K i - b w - load

States ``current`` (A) and ``speed`` (rad/s), input ``voltage`` (V), measured
``speed``.  ``load`` (N m) is a parameter a campaign or a disturbance may change.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from rtctl.api import PlantModel, quantity


@dataclass(frozen=True, kw_only=True)
class Params:
    resistance: float = quantity("ohm", 1.0, minimum=0.0, exclusive_minimum=True, doc="armature resistance")
    inductance: float = quantity("H", 0.01, minimum=0.0, exclusive_minimum=True, doc="armature inductance")
    torque_constant: float = quantity("N*m/A", 0.05, minimum=0.0, exclusive_minimum=True,
                                      doc="torque per ampere (= back-EMF per rad/s)")
    inertia: float = quantity("kg*m^2", 0.01, minimum=0.0, exclusive_minimum=True, doc="rotor and load inertia")
    friction: float = quantity("N*m*s/rad", 0.001, minimum=0.0, doc="viscous friction")
    load: float = quantity("N*m", 0.0, doc="constant load torque")


class MotorPlant(PlantModel):
    """A permanent-magnet DC motor, voltage in, speed out."""

    model = "dc-motor"
    Params = Params
    state_names = ("current", "speed")
    input_names = ("voltage",)
    output_names = ("speed",)

    def __init__(self, params: Params | None = None) -> None:
        self.params = params or Params()

    def derivatives(self, t: float, x: Sequence[float], u: Sequence[float]) -> list[float]:
        p = self.params
        current, speed = x
        return [(u[0] - p.resistance * current - p.torque_constant * speed) / p.inductance,
                (p.torque_constant * current - p.friction * speed - p.load) / p.inertia]

    def measure(self, x: Sequence[float], u: Sequence[float]) -> list[float]:
        return [x[1]]
