"""Cart-pole driven by a geared DC motor through a belt and pulley (seed 001, Table III).

Model
-----
Seed 001's Lagrangian (eqs. 1-8): point mass ``m`` at the end of a massless
pole of length ``l`` at ``(x − l sinθ, l cosθ)``, ``θ = 0`` upright; cart
mass ``M``; no friction.  The motor (eqs. 30-31) adds the reflected rotor
inertia ``J_r = I_r N_r² / r_m²`` (kg), the drive force ``b u`` with
``b = K_t N_r / (R_w r_m)`` (N/V) and the back-EMF damping ``c ẋ`` with
``c = K_t K_v N_r² / (R_w r_m²)`` (N·s/m)::

    (M + m + J_r) ẍ − m l (θ̈ cosθ − θ̇² sinθ) = b u − c ẋ          (7) + (30)-(31)
    l θ̈ − ẍ cosθ − g sinθ = 0                                       (8)

so ``θ̈ = (g sinθ + ẍ cosθ) / l`` and
``ẍ = (b u − c ẋ − m l θ̇² sinθ + m g sinθ cosθ) / (M + J_r + m sin²θ)``.

``r_m`` is the radius the belt runs on at the gearbox output (eq. 31 gears
the motor torque up by ``N_r`` before dividing by ``r_m``).

Readings of the seed
--------------------
* ``K_v`` = 0.0186 is printed in "rad/(s·V)", but a speed constant in those
  units would be ~50 for this motor; the value is the goBilda 5202 (26.9:1)
  back-EMF constant in V·s/rad at the motor shaft: 12 V / (223 rpm × 26.9)
  = 0.0191 V·s/rad.  It is used so: back-EMF = ``K_v N_r ẋ / r_m``.
* Eq. (47) writes the current as ``(u − K_v ω) / R_w`` with ``ω = ẋ / r_m``
  (the output-shaft speed); the back-EMF damping of eq. (30) needs the
  motor-shaft speed ``N_r ẋ / r_m``.  :meth:`MotorCartPole.motor_current`
  uses the motor-shaft speed, the only reading consistent with eq. (30).
* Eq. (10) prints ``(D⁻¹ + J)``; it is ``(D + J)⁻¹``.  Eq. (5) prints
  ``− g cosθ`` inside the bracket where ``− 2 g cosθ`` gives ``V = m g l cosθ``.
  Eq. (28)'s second row is eq. (8) divided by ``m l`` (hence not symmetric).
* Table III gives no ``g``; 9.81 m/s² is used.
* ``K_t`` (0.0135 N·m/A) ≠ ``K_v`` (0.0186 V·s/rad): for an ideal DC motor
  the two are equal in SI, so electrical power ``u i`` and mechanical power do
  not balance exactly in this model (the figures are the seed's).

The appendix (eqs. 32-39) is garbled.  Derived here, with ``M' = M + J_r``,
against the entries as printed (read literally: ``r_r`` = ``r_m``, ``N_T`` =
``N_r``, ``I_T`` = ``I_r``; values with Table III and g = 9.81)::

    entry  printed                                               value     derived                  value
    A32    (R_W g m − R_W l m) / (R_W (I_r m N_r² r_r² + M))     5.706     m g / M'                 0.02084
    A33    −K_t K_v N_r² m / (R_w (I_r m N_r² r_r² + M))         −0.08386  −c / M'                  −27.50
    A42    (I_r R_w l m N_r² r_r² + M R_w g + R_w g m − R_w l m)
           / (R_w l (I_r m N_r² r_r² + M))                        51.72     g (M' + m) / (l M')      32.77
    A43    −(K_t K_v N_r² m + K_t K_v M N_T²)
           / (R_W l (I_T m N_r² r_r² + M))                        −0.7454   −c / (l M')              −91.65
    B31    K_t N_r m / (R_W (I_r m N_r² r_r² + M))               0.1676    b / M'                   0.3297
    B41    (K_t M N_r + K_t N_r m) / (R_W l (I_r m N_r² r_r² + M))  1.490   b / (l M')               1.099

The printed A32 adds ``g`` (m/s²) to ``l`` (m), so it is not dimensionally
sound, and the printed denominator's ``I_r``-term is 5.5e-8 kg where eq. (30)
puts 140.7 kg of reflected rotor inertia: the printed matrices do not follow
from eqs. (7)-(8) with (30)-(31).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from rtctl.plant.parameters import ParametrisedModel
from rtctl.profile.fields import quantity

_SEED = "seed 001 Table III"


@dataclass(frozen=True)
class Params:
    """Physical parameters of the motor-driven cart-pole; defaults are seed 001 Table III."""

    cart_mass: float = quantity("kg", 0.5, minimum=0.0, exclusive_minimum=True,
                                doc=f"M, mass of cart ({_SEED})")
    pendulum_mass: float = quantity("kg", 0.3, minimum=0.0, exclusive_minimum=True,
                                    doc=f"m, mass of pole-end ({_SEED}); the pole itself is massless")
    pendulum_length: float = quantity("m", 0.3, minimum=0.0, exclusive_minimum=True,
                                      doc=f"l, length of pole, pivot to the point mass ({_SEED})")
    back_emf_constant: float = quantity("V*s/rad", 0.0186, minimum=0.0,
                                        doc=f"K_v, motor speed constant ({_SEED}), read as back-EMF "
                                            "constant at the motor shaft (printed 'rad/(s·V)')")
    torque_constant: float = quantity("N*m/A", 0.0135, minimum=0.0, exclusive_minimum=True,
                                      doc=f"K_t, motor torque constant ({_SEED}); 0 would be a motor with no torque")
    rotor_inertia: float = quantity("kg*m^2", 7e-6, minimum=0.0,
                                    doc=f"I_r, rotor inertia ({_SEED})")
    gear_ratio: float = quantity("1", 26.9, minimum=0.0, exclusive_minimum=True,
                                 doc=f"N_r, gear ratio ({_SEED})")
    winding_resistance: float = quantity("ohm", 1.3, minimum=0.0, exclusive_minimum=True,
                                         doc=f"R_w, winding resistance ({_SEED})")
    pulley_radius: float = quantity("m", 0.006, minimum=0.0, exclusive_minimum=True,
                                    doc=f"r_m, radius of motor shaft ({_SEED}), where the belt runs")
    gravity: float = quantity("m/s^2", 9.81, minimum=0.0,
                              doc="g (not in Table III; standard gravity)")


class MotorCartPole(ParametrisedModel):
    """Seed 001's cart-pole with the goBilda 5202 motor, belt and pulley.

    States ``cart_position, pendulum_angle, cart_velocity, pendulum_rate``
    (m, rad with 0 upright, m/s, rad/s).  Input ``voltage`` (V at the motor).
    Measured: the four states and ``motor_current`` (A).
    """

    model = "motor-cart-pole"
    state_names = ("cart_position", "pendulum_angle", "cart_velocity", "pendulum_rate")
    input_names = ("voltage",)
    output_names = ("cart_position", "pendulum_angle", "cart_velocity", "pendulum_rate", "motor_current")
    Params = Params

    def _derive(self) -> None:
        p = self.params
        #: J_r, reflected rotor inertia at the cart, kg
        self.reflected_inertia = p.rotor_inertia * p.gear_ratio ** 2 / p.pulley_radius ** 2
        #: b, force per volt at standstill, N/V
        self.force_per_volt = p.torque_constant * p.gear_ratio / (p.winding_resistance * p.pulley_radius)
        #: c, back-EMF damping at the cart, N·s/m
        self.back_emf_damping = (p.torque_constant * p.back_emf_constant * p.gear_ratio ** 2
                                 / (p.winding_resistance * p.pulley_radius ** 2))
        self._mj = p.cart_mass + self.reflected_inertia
        self._m = p.pendulum_mass
        self._ml = p.pendulum_mass * p.pendulum_length
        self._mg = p.pendulum_mass * p.gravity
        self._g = p.gravity
        self._inv_l = 1.0 / p.pendulum_length
        self._b = self.force_per_volt
        self._c = self.back_emf_damping
        #: back-EMF per cart speed, V·s/m
        self._emf = p.back_emf_constant * p.gear_ratio / p.pulley_radius
        self._inv_r = 1.0 / p.winding_resistance

    def derivatives(self, t: float, x: Sequence[float], u: Sequence[float]) -> list[float]:
        theta, xd, td = x[1], x[2], x[3]
        s = math.sin(theta)
        c = math.cos(theta)
        xdd = ((self._b * u[0] - self._c * xd - self._ml * s * td * td + self._mg * s * c)
               / (self._mj + self._m * s * s))
        return [xd, td, xdd, (self._g * s + c * xdd) * self._inv_l]

    def measure(self, x: Sequence[float], u: Sequence[float]) -> list[float]:
        return [x[0], x[1], x[2], x[3], (u[0] - self._emf * x[2]) * self._inv_r]

    def motor_current(self, x: Sequence[float], u: Sequence[float]) -> float:
        """Winding current ``(u − K_v N_r ẋ / r_m) / R_w`` in A (eq. 47 with the motor-shaft speed)."""
        return (u[0] - self._emf * x[2]) * self._inv_r

    def electrical_power(self, x: Sequence[float], u: Sequence[float]) -> float:
        """Electrical power drawn ``u i`` in W (the summand of seed 001 eq. 46)."""
        return u[0] * (u[0] - self._emf * x[2]) * self._inv_r

    def energy(self, x: Sequence[float]) -> float:
        """Kinetic energy of cart, rotor and point mass plus potential energy, J (zero at pivot height)."""
        theta, xd, td = x[1], x[2], x[3]
        l = self.params.pendulum_length
        kinetic = (0.5 * (self._mj + self._m) * xd * xd - self._ml * math.cos(theta) * xd * td
                   + 0.5 * self._ml * l * td * td)
        return kinetic + self._mg * l * math.cos(theta)

    def linear_model(self) -> tuple[np.ndarray, np.ndarray]:
        """Linearisation about upright: ``A`` (4×4), ``B`` (4×1) for the input ``voltage`` (V).

        Derived from eqs. (7)-(8) with (30)-(31); see the module docstring for
        the entries and how they differ from the printed appendix.
        """
        p = self.params
        mj, g, l = self._mj, p.gravity, p.pendulum_length
        A = np.array([[0.0, 0.0, 1.0, 0.0],
                      [0.0, 0.0, 0.0, 1.0],
                      [0.0, p.pendulum_mass * g / mj, -self._c / mj, 0.0],
                      [0.0, g * (mj + p.pendulum_mass) / (l * mj), -self._c / (l * mj), 0.0]])
        B = np.array([[0.0], [0.0], [self._b / mj], [self._b / (l * mj)]])
        return A, B
