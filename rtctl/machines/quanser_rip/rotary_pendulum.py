"""Rotary (Furuta) inverted pendulum of seed 002 (Quanser RIP, Table I).

Nonlinear equations
-------------------
The arm turns by ``α`` about the vertical motor axis; the pendulum, pivoted
at radius ``r`` on the arm, swings by ``θ`` in the plane normal to the arm
(``θ = 0`` upright in the state).  With ``J_p`` about the pendulum's centre of
mass (for a slender rod, no inertia about its own axis), ``J_e`` the arm and
shaft about the motor axis, ``J_2 = J_p + M_p l_p^2`` and ``h = r M_p l_p``::

    (J_e + M_p r^2 + J_2 sin²θ) α̈ − h cosθ θ̈ + 2 J_2 sinθ cosθ α̇ θ̇ + h sinθ θ̇² = τ − b_α α̇
    −h cosθ α̈ + J_2 θ̈ − J_2 sinθ cosθ α̇² − M_p g l_p sinθ = −b_θ θ̇

with the motor torque ``τ = K_t (V − K_m α̇) / R_m`` (inductance neglected, as
seed 002's model does).  They follow from the Lagrangian with
``T = ½ J_e α̇² + ½ M_p [(r² + l_p² sin²θ) α̇² − 2 r l_p cosθ α̇ θ̇ + l_p² θ̇²]
+ ½ J_p (θ̇² + α̇² sin²θ)`` and ``V = M_p g l_p cosθ``.  The sign of the
coupling term (pendulum centre of mass at ``−l_p sinθ`` along the arm's
direction of travel) is the one for which the linearisation reproduces seed
002's eqs. (5), (6) and (9) with the printed signs of a1..a4, b1, b2; the
determinant of the mass matrix at ``θ = 0`` is seed 002's
``W = J_e J_p + M_p r² J_p + M_p l_p² J_e``.

Table I values that do not enter the equations: ``M_arm`` (taken as already
inside ``J_e``), ``L_p`` (only ``l_p`` matters) and ``L_m`` (electrical time
constant ``L_m / R_m`` = 14 ms neglected).  They are kept as parameters so the
profile records the whole table.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from rtctl.plant.parameters import ParametrisedModel
from rtctl.profile.fields import quantity
from rtctl.profile.record import record

_SEED = "seed 002 Table I"


@record
class Params:
    """Physical parameters of the rotary pendulum; defaults are seed 002 Table I."""

    motor_resistance: float = quantity("ohm", 3.30, minimum=0.0, exclusive_minimum=True,
                                       doc=f"R_m, DC motor's resistance ({_SEED})")
    motor_inductance: float = quantity("H", 47.0e-3, minimum=0.0,
                                       doc=f"L_m, DC motor's inductance ({_SEED}); not in the equations")
    torque_constant: float = quantity("N*m/A", 0.028, minimum=0.0, exclusive_minimum=True,
                                      doc=f"K_t, DC motor's torque constant ({_SEED}); 0 would be a motor with no torque")
    back_emf_constant: float = quantity("V*s/rad", 0.028, minimum=0.0,
                                        doc=f"K_m, motor's back-EMF constant ({_SEED})")
    arm_inertia: float = quantity("kg*m^2", 1.23e-4, minimum=0.0, exclusive_minimum=True,
                                  doc=f"J_e, shaft's (arm and shaft) moment of inertia about the motor axis ({_SEED})")
    arm_length: float = quantity("m", 0.083, minimum=0.0, exclusive_minimum=True,
                                 doc=f"r, rotational arm's length, motor axis to pendulum pivot ({_SEED})")
    arm_mass: float = quantity("kg", 0.028, minimum=0.0,
                               doc=f"M_arm, rotational arm's mass ({_SEED}); inside J_e, not in the equations")
    pendulum_mass: float = quantity("kg", 0.027, minimum=0.0, exclusive_minimum=True,
                                    doc=f"M_p, pendulum's mass ({_SEED})")
    pendulum_com_distance: float = quantity("m", 0.153, minimum=0.0, exclusive_minimum=True,
                                            doc=f"l_p, pivot to the pendulum's centre of mass ({_SEED})")
    pendulum_length: float = quantity("m", 0.191, minimum=0.0, exclusive_minimum=True,
                                      doc=f"L_p, pendulum's length ({_SEED}); not in the equations")
    pendulum_inertia: float = quantity("kg*m^2", 1.1e-4, minimum=0.0,
                                       doc=f"J_p, pendulum's moment of inertia about its centre of mass ({_SEED})")
    gravity: float = quantity("m/s^2", 9.81, minimum=0.0,
                              doc=f"g, acceleration due to gravity ({_SEED})")
    arm_damping: float = quantity("N*m*s/rad", 0.0, minimum=0.0,
                                  doc="b_α, viscous friction of the arm bearing (not in seed 002; default 0)")
    pendulum_damping: float = quantity("N*m*s/rad", 0.0, minimum=0.0,
                                       doc="b_θ, viscous friction of the pendulum pivot (not in seed 002; default 0)")


class RotaryPendulum(ParametrisedModel):
    """Quanser rotary inverted pendulum driven by motor voltage.

    States ``arm_angle, pendulum_angle, arm_rate, pendulum_rate`` (rad, rad,
    rad/s, rad/s; ``pendulum_angle`` 0 upright).  Input ``voltage`` (V at the
    motor).  Measured ``arm_angle``, ``pendulum_angle`` in seed 002's
    convention (0 hanging at rest, π upright, unwrapped like an incremental
    encoder: state + π), ``arm_rate``, ``pendulum_rate`` and ``motor_current``
    (A).
    """

    model = "rotary-pendulum"
    state_names = ("arm_angle", "pendulum_angle", "arm_rate", "pendulum_rate")
    input_names = ("voltage",)
    output_names = ("arm_angle", "pendulum_angle", "arm_rate", "pendulum_rate", "motor_current")
    Params = Params

    def _derive(self) -> None:
        p = self.params
        self._j0 = p.arm_inertia + p.pendulum_mass * p.arm_length ** 2
        self._j2 = p.pendulum_inertia + p.pendulum_mass * p.pendulum_com_distance ** 2
        self._h = p.arm_length * p.pendulum_mass * p.pendulum_com_distance
        self._mgl = p.pendulum_mass * p.gravity * p.pendulum_com_distance
        self._kv = p.torque_constant / p.motor_resistance            # N·m per V
        self._kw = p.torque_constant * p.back_emf_constant / p.motor_resistance  # N·m·s/rad
        self._ba = p.arm_damping
        self._bt = p.pendulum_damping
        # the fused step's constant factors, as the derivative's left-to-right products form them
        self._kwb = self._kw + self._ba                               # arm's viscous term, N·m·s/rad
        self._j2x2 = 2.0 * self._j2                                   # 2 J_2 of the Coriolis term
        self._minus_h = -self._h                                      # −h of the mass matrix's coupling
        self._km = p.back_emf_constant
        self._rm = p.motor_resistance

    def derivatives(self, t: float, x: Sequence[float], u: Sequence[float]) -> list[float]:
        theta, ad, td = x[1], x[2], x[3]
        s = math.sin(theta)
        c = math.cos(theta)
        j2 = self._j2
        h = self._h
        m11 = self._j0 + j2 * s * s
        m12 = -h * c
        f1 = self._kv * u[0] - (self._kw + self._ba) * ad - 2.0 * j2 * s * c * ad * td - h * s * td * td
        f2 = j2 * s * c * ad * ad + self._mgl * s - self._bt * td
        det = m11 * j2 - m12 * m12
        return [ad, td, (j2 * f1 - m12 * f2) / det, (m11 * f2 - m12 * f1) / det]

    def step(self, t: float, x: list[float], u: Sequence[float], h: float) -> list[float]:
        """One RK4 step of length ``h`` (s), advancing ``x`` in place: :func:`~rtctl.plant.model.rk4_step` unrolled.

        The four stages of :meth:`derivatives` in local floats, no lists: the
        same operations in the same order (bit-identical results).  Stage ``i``
        at ``theta, ad, td`` gives the accelerations ``(ai, bi)``; the stage
        states are ``y`` (x + h/2 k1), ``z`` (x + h/2 k2) and ``w`` (x + h k3).
        """
        sin, cos = math.sin, math.cos
        j0, j2, j2x2, hm, nhm, mgl, bt = self._j0, self._j2, self._j2x2, self._h, self._minus_h, self._mgl, self._bt
        kvu = self._kv * u[0]
        kw = self._kwb
        x0, x1, x2, x3 = x
        half = 0.5 * h
        s = sin(x1)
        c = cos(x1)
        m11 = j0 + j2 * s * s
        m12 = nhm * c
        f1 = kvu - kw * x2 - j2x2 * s * c * x2 * x3 - hm * s * x3 * x3
        f2 = j2 * s * c * x2 * x2 + mgl * s - bt * x3
        det = m11 * j2 - m12 * m12
        a1 = (j2 * f1 - m12 * f2) / det
        b1 = (m11 * f2 - m12 * f1) / det
        y1 = x1 + half * x3
        y2 = x2 + half * a1
        y3 = x3 + half * b1
        s = sin(y1)
        c = cos(y1)
        m11 = j0 + j2 * s * s
        m12 = nhm * c
        f1 = kvu - kw * y2 - j2x2 * s * c * y2 * y3 - hm * s * y3 * y3
        f2 = j2 * s * c * y2 * y2 + mgl * s - bt * y3
        det = m11 * j2 - m12 * m12
        a2 = (j2 * f1 - m12 * f2) / det
        b2 = (m11 * f2 - m12 * f1) / det
        z1 = x1 + half * y3
        z2 = x2 + half * a2
        z3 = x3 + half * b2
        s = sin(z1)
        c = cos(z1)
        m11 = j0 + j2 * s * s
        m12 = nhm * c
        f1 = kvu - kw * z2 - j2x2 * s * c * z2 * z3 - hm * s * z3 * z3
        f2 = j2 * s * c * z2 * z2 + mgl * s - bt * z3
        det = m11 * j2 - m12 * m12
        a3 = (j2 * f1 - m12 * f2) / det
        b3 = (m11 * f2 - m12 * f1) / det
        w1 = x1 + h * z3
        w2 = x2 + h * a3
        w3 = x3 + h * b3
        s = sin(w1)
        c = cos(w1)
        m11 = j0 + j2 * s * s
        m12 = nhm * c
        f1 = kvu - kw * w2 - j2x2 * s * c * w2 * w3 - hm * s * w3 * w3
        f2 = j2 * s * c * w2 * w2 + mgl * s - bt * w3
        det = m11 * j2 - m12 * m12
        sixth = h / 6.0
        x[0] = x0 + sixth * (x2 + 2.0 * y2 + 2.0 * z2 + w2)
        x[1] = x1 + sixth * (x3 + 2.0 * y3 + 2.0 * z3 + w3)
        x[2] = x2 + sixth * (a1 + 2.0 * a2 + 2.0 * a3 + (j2 * f1 - m12 * f2) / det)
        x[3] = x3 + sixth * (b1 + 2.0 * b2 + 2.0 * b3 + (m11 * f2 - m12 * f1) / det)
        return x

    def measure(self, x: Sequence[float], u: Sequence[float]) -> list[float]:
        return [x[0], x[1] + math.pi, x[2], x[3], (u[0] - self._km * x[2]) / self._rm]

    def motor_current(self, x: Sequence[float], u: Sequence[float]) -> float:
        """Armature current ``(V − K_m α̇) / R_m`` in A (inductance neglected)."""
        return (u[0] - self._km * x[2]) / self._rm

    def energy(self, x: Sequence[float]) -> float:
        """Kinetic plus potential energy of arm and pendulum, J (zero potential at the pivot)."""
        p = self.params
        theta, ad, td = x[1], x[2], x[3]
        s = math.sin(theta)
        kinetic = 0.5 * ((self._j0 + self._j2 * s * s) * ad * ad
                         - 2.0 * self._h * math.cos(theta) * ad * td + self._j2 * td * td)
        return kinetic + p.pendulum_mass * p.gravity * p.pendulum_com_distance * math.cos(theta)

    def linear_model(self) -> tuple[np.ndarray, np.ndarray]:
        """Seed 002 eq. (9) about upright: ``A`` (4×4), ``B`` (4×1) for the input ``voltage`` (V).

        a1..a4, b1, b2 as printed below eqs. (5)-(6), plus the optional
        viscous damping terms (zero by default).
        """
        p = self.params
        Mp, r, lp, g = p.pendulum_mass, p.arm_length, p.pendulum_com_distance, p.gravity
        Je, Jp, Kt, Km, Rm = p.arm_inertia, p.pendulum_inertia, p.torque_constant, p.back_emf_constant, p.motor_resistance
        W = Je * Jp + Mp * r ** 2 * Jp + Mp * lp ** 2 * Je
        j2 = Jp + Mp * lp ** 2
        j0 = Je + Mp * r ** 2
        h = r * Mp * lp
        a1 = r * Mp ** 2 * lp ** 2 * g / W
        a2 = -Kt * Km * j2 / (W * Rm) - j2 * p.arm_damping / W
        a3 = Mp * lp * g * j0 / W
        a4 = -r * Mp * lp * Kt * Km / (W * Rm) - h * p.arm_damping / W
        b1 = Kt * j2 / (W * Rm)
        b2 = r * Mp * lp * Kt / (W * Rm)
        A = np.array([[0.0, 0.0, 1.0, 0.0],
                      [0.0, 0.0, 0.0, 1.0],
                      [0.0, a1, a2, -h * p.pendulum_damping / W],
                      [0.0, a3, a4, -j0 * p.pendulum_damping / W]])
        B = np.array([[0.0], [0.0], [b1], [b2]])
        return A, B
