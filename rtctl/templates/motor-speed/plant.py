"""__NAME__'s plant: a permanent-magnet DC motor driving an inertia against friction and a load torque.

Your own :class:`~rtctl.api.PlantModel`, next to the profile (``model: ./plant.py:DcMotor``)::

    L di/dt = V - R i - Ke w          (armature circuit)
    J dw/dt = Kt i - b w - T_load     (shaft)

States ``current`` (A) and ``speed`` (rad/s); input ``voltage`` (V);
measured ``speed`` and ``current``.  ``load_torque`` may change during a run
(a profile disturbance ``{kind: parameter, target: load_torque, ...}``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from rtctl.api import PlantModel, quantity


@dataclass(frozen=True, kw_only=True)
class Params:
    """The motor's datasheet figures and its load (profile: plant.params)."""

    resistance: float = quantity("ohm", 1.0, minimum=0.0, exclusive_minimum=True, doc="armature resistance R")
    inductance: float = quantity("H", 1e-3, minimum=0.0, exclusive_minimum=True, doc="armature inductance L")
    torque_constant: float = quantity("N*m/A", 0.05, minimum=0.0, exclusive_minimum=True, doc="Kt")
    back_emf_constant: float = quantity("V*s/rad", 0.05, minimum=0.0, exclusive_minimum=True, doc="Ke")
    inertia: float = quantity("kg*m^2", 1e-4, minimum=0.0, exclusive_minimum=True,
                              doc="rotor and load inertia J")
    friction: float = quantity("N*m*s/rad", 1e-5, minimum=0.0, doc="viscous friction b")
    load_torque: float = quantity("N*m", 0.0, doc="constant load torque opposing the motion")


class DcMotor(PlantModel):
    """A DC motor's armature current and shaft speed under a voltage."""

    Params = Params
    model = "__NAME__-dc-motor"
    state_names = ("current", "speed")
    input_names = ("voltage",)
    output_names = ("speed", "current")

    def __init__(self, params: Params) -> None:
        self.p = params
        self.load_torque = params.load_torque

    def derivatives(self, t: float, x: Sequence[float], u: Sequence[float]) -> list[float]:
        p = self.p
        current, speed = x
        return [(u[0] - p.resistance * current - p.back_emf_constant * speed) / p.inductance,
                (p.torque_constant * current - p.friction * speed - self.load_torque) / p.inertia]

    def measure(self, x: Sequence[float], u: Sequence[float]) -> list[float]:
        return [x[1], x[0]]

    def set_parameter(self, name: str, value: float) -> None:
        if name != "load_torque":
            super().set_parameter(name, value)
        self.load_torque = float(value)

    def parameter(self, name: str) -> float:
        if name != "load_torque":
            return super().parameter(name)
        return self.load_torque
