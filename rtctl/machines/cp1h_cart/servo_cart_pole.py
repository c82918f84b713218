"""Cart-pole on a belt driven by a pulse-train servo (seed 000: CP1H PLC, R88D-KP drive, Table I).

Mechanics
---------
Seed 000 eqs. (17a)-(17b), with the pendulum's centre of mass at distance
``l`` from the pivot, inertia ``I`` about its centre of mass, ``θ = 0``
upright and positive toward ``+x``::

    (M + m) ẍ + γ ẋ = F + m l sinθ θ̇² − m l cosθ θ̈                      (17a)
    (I + m l²) θ̈ = m g l sinθ − m l cosθ ẍ − b_θ θ̇                      (17b)

(17b) is printed with ``m g l cosθ ẍ``; the Lagrangian gives ``m l cosθ ẍ``
and so does the seed's own linearisation (18)-(19), which this model
reproduces exactly for ``I = 0`` (see :meth:`ServoCartPole.force_linear_model`).
``b_θ`` is an optional pivot damping (0 by default, not in the seed).

Drive
-----
The PLC emits a pulse train of frequency ``f`` (Hz) and a direction bit
(``direction = 1`` drives toward negative ``x``: a choice, documented here
and in the profile).  The drive's electronic gear (Pn008, command pulses per
motor revolution) and the belt pulley (travel per motor revolution) turn it
into a commanded speed ``v_cmd = ±f · travel_per_rev / pulses_per_rev``,
limited to the motor's speed limit times the travel per revolution.
The drive's velocity loop is modelled as a first-order response of time
constant ``τ``: the force that makes the cart follow ``v_cmd``,
``F = (M + m_eff) / τ · (v_cmd − ẋ)`` clamped at ``±force_limit``, where
``m_eff = m I / (I + m l²)`` is the mass the pendulum adds to the cart's
inertia at high frequency (so the closed loop is ``ẍ ≈ (v_cmd − ẋ) / τ`` about
upright).  A pulse-train drive in position mode would also close a position
loop on the pulse count; that loop, and the drive's integral action, are not
modelled (no state for them in the fixed state order).

Assumptions (not in the seed)
-----------------------------
* ``pulses_per_rev`` = 1000: Pn008, the R88D-KP's electronic gear as
  command pulses per motor revolution (documented range 1..1048576, the
  20-bit encoder's resolution).  Inferred from the seed's own pulse ranges,
  not given by it: docs/plc-flow.md, "Drive scaling".  40 µm per pulse:
  the seed's 7,500 Hz is 0.30 m/s, 9,500 Hz 0.38 m/s.
* ``travel_per_rev`` = 40 mm: a GT2 20-tooth belt pulley (20 × 2 mm).
* ``motor_speed_limit`` = 3000 r/min: the R88M-K 100 W motor's rated speed
  (its maximum is 6000 r/min); the commanded speed is clamped at it, so the
  cart never exceeds 2 m/s (50 kHz with this gear; the CP1H sends up to 100 kHz).
* ``force_limit`` = 150 N: about the 100 W R88M-K motor's momentary maximum
  torque (0.95 N·m) over the pulley's 6.37 mm pitch radius.
* ``drive_time_constant`` = 5 ms.
* Pendulum: a uniform 250 mm rod, ``l = 0.125 m``, ``I = m L² / 12``.
* ``cart_friction`` γ = 0.1 kg/s, small; the drive's loop dominates.

Rail travel
-----------
Table I gives the support (rail) as 500 mm long and the cart as 300 mm.
``travel_half_range`` = 0.25 m reads the 500 mm as the carriage's travel,
centred on 0 (±250 mm).  The other reading, rail length minus cart length,
gives (500 − 300) / 2 = ±100 mm: set ``travel_half_range: 0.1`` for it.  The
seed does not say which; the default follows issue 2's wording ("the travel
limits of the 500 mm rail").  The default flow's swing-up from hanging moves
the cart up to 146 mm: inside ±250 mm, not inside ±100 mm as tuned.
At an end stop the cart stops inelastically: position clamped, velocity into
the stop zeroed, and the pendulum keeps its generalised momentum
``(I + m l²) θ̇ + m l cosθ ẋ`` across the impact; the measured ``end_stop``
is 1.0 while the cart rests against a stop.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from rtctl.plant.parameters import ParametrisedModel
from rtctl.profile.fields import number, quantity

_SEED = "seed 000 Table I"
_TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class Params:
    """Physical and drive parameters of the servo cart-pole; masses and lengths from seed 000 Table I."""

    cart_mass: float = quantity("kg", 0.450, minimum=0.0, exclusive_minimum=True,
                                doc=f"M, cart mass ({_SEED}: cart, 450 g)")
    cart_length: float = quantity("m", 0.300, minimum=0.0,
                                  doc=f"cart length ({_SEED}: cart, 300 mm); only for the rail reading")
    rail_length: float = quantity("m", 0.500, minimum=0.0,
                                  doc=f"support (rail) length ({_SEED}: support, 500 mm)")
    travel_half_range: float = quantity("m", 0.25, minimum=0.0, exclusive_minimum=True,
                                        doc="end stops at ±this from the rail centre (500 mm rail read as travel)")
    pendulum_mass: float = quantity("kg", 0.156, minimum=0.0, exclusive_minimum=True,
                                    doc=f"m, pendulum mass ({_SEED}: pendulum, 156 g)")
    pendulum_length: float = quantity("m", 0.250, minimum=0.0, exclusive_minimum=True,
                                      doc=f"pendulum length ({_SEED}: pendulum, 250 mm)")
    pendulum_com_distance: float = quantity("m", 0.125, minimum=0.0, exclusive_minimum=True,
                                            doc="l, pivot to centre of mass (uniform 250 mm rod: 125 mm; assumption)")
    pendulum_inertia: float = quantity("kg*m^2", 0.156 * 0.25 ** 2 / 12.0, minimum=0.0,
                                       doc="I, about the centre of mass (uniform rod m L²/12; assumption)")
    cart_friction: float = quantity("kg/s", 0.1, minimum=0.0,
                                    doc="γ, viscous damping of the cart (seed 000 eq. 17a; value assumed)")
    pivot_damping: float = quantity("N*m*s/rad", 0.0, minimum=0.0,
                                    doc="b_θ, viscous damping of the pendulum pivot (not in the seed)")
    gravity: float = quantity("m/s^2", 9.81, minimum=0.0, doc="g")
    pulses_per_rev: float = number(1000, minimum=1, maximum=1048576,
                                   doc="electronic gear Pn008, command pulses per motor revolution (R88D-KP: 1..2^20)")
    travel_per_rev: float = quantity("m", 0.040, minimum=0.0, exclusive_minimum=True,
                                     doc="belt travel per motor revolution (GT2 20-tooth pulley; assumption)")
    motor_speed_limit: float = quantity("rad/s", 3000.0 * 2.0 * math.pi / 60.0, minimum=0.0,
                                        exclusive_minimum=True,
                                        doc="motor speed the drive does not exceed (R88M-K 100 W: 3000 r/min rated)")
    drive_time_constant: float = quantity("s", 5e-3, minimum=0.0, exclusive_minimum=True,
                                          doc="τ, first-order time constant of the drive's velocity loop")
    force_limit: float = quantity("N", 150.0, minimum=0.0, exclusive_minimum=True,
                                  doc="largest force the drive applies (peak torque / pulley radius; assumption)")


class ServoCartPole(ParametrisedModel):
    """Seed 000's cart-pole behind an R88D-KP-style velocity-following servo.

    States ``cart_position, pendulum_angle, cart_velocity, pendulum_rate``
    (m, rad with 0 upright, m/s, rad/s).  Inputs ``pulse_frequency`` (Hz,
    ≥ 0) and ``direction`` (0 toward +x, 1 toward −x).  Measured
    ``cart_position`` (m), ``pendulum_angle`` (rad, wrapped to (−π, π] as an
    absolute sensor reads it) and ``end_stop`` (1.0 against a stop, else 0.0).
    """

    model = "servo-cart-pole"
    state_names = ("cart_position", "pendulum_angle", "cart_velocity", "pendulum_rate")
    input_names = ("pulse_frequency", "direction")
    output_names = ("cart_position", "pendulum_angle", "end_stop")
    Params = Params

    def _derive(self) -> None:
        p = self.params
        m, l, inertia = p.pendulum_mass, p.pendulum_com_distance, p.pendulum_inertia
        self._mt = p.cart_mass + m
        self._ml = m * l
        self._j = inertia + m * l * l
        self._mgl = m * p.gravity * l
        self._gamma = p.cart_friction
        self._bp = p.pivot_damping
        #: m_eff, the pendulum's share of the cart's high-frequency inertia, kg
        self.effective_pendulum_mass = m * inertia / self._j
        #: velocity-loop gain (M + m_eff) / τ, N·s/m
        self.drive_gain = (p.cart_mass + self.effective_pendulum_mass) / p.drive_time_constant
        #: commanded speed per pulse frequency, m/s per Hz
        self.speed_per_hz = p.travel_per_rev / p.pulses_per_rev
        #: largest cart speed the motor allows, m/s (speed limit x travel per revolution)
        self.speed_limit = p.motor_speed_limit / _TWO_PI * p.travel_per_rev
        self._fmax = p.force_limit
        self._half = p.travel_half_range

    def commanded_speed(self, u: Sequence[float]) -> float:
        """``v_cmd`` in m/s from ``pulse_frequency`` (Hz) and ``direction`` (1 = toward −x), clamped at the motor's speed limit."""
        v = u[0] * self.speed_per_hz
        if v > self.speed_limit:
            v = self.speed_limit
        return -v if u[1] >= 0.5 else v

    def drive_force(self, x: Sequence[float], u: Sequence[float]) -> float:
        """Force the drive applies to the cart, N (velocity loop, clamped at the force limit)."""
        return self._force(self.commanded_speed(u), x[2])

    def _force(self, v_cmd: float, xd: float) -> float:
        """The velocity loop's force for the commanded speed ``v_cmd`` at the cart speed ``xd`` (m/s), N, clamped."""
        force = self.drive_gain * (v_cmd - xd)
        if force > self._fmax:
            return self._fmax
        if force < -self._fmax:
            return -self._fmax
        return force

    def cart_pole_derivatives(self, x: Sequence[float], force: float) -> list[float]:
        """Seed 000 eqs. (17a)-(17b): state derivative for the cart force ``force`` (N)."""
        xd, td = x[2], x[3]
        return [xd, td, *self._accelerations(x[1], xd, td, force)]

    def _accelerations(self, theta: float, xd: float, td: float, force: float) -> tuple[float, float]:
        """Seed 000 eqs. (17a)-(17b) in scalars: the cart's (m/s²) and the pendulum's (rad/s²) acceleration at
        angle ``theta`` (rad), speeds ``xd`` (m/s) and ``td`` (rad/s), for the cart force ``force`` (N)."""
        s = math.sin(theta)
        mlc = self._ml * math.cos(theta)
        r1 = force - self._gamma * xd + self._ml * s * td * td
        r2 = self._mgl * s - self._bp * td
        det = self._mt * self._j - mlc * mlc
        return (self._j * r1 - mlc * r2) / det, (self._mt * r2 - mlc * r1) / det

    def derivatives(self, t: float, x: Sequence[float], u: Sequence[float]) -> list[float]:
        return self.cart_pole_derivatives(x, self.drive_force(x, u))

    def step(self, t: float, x: list[float], u: Sequence[float], h: float) -> list[float]:
        """One RK4 step of length ``h`` (s), advancing ``x`` in place: :func:`~rtctl.plant.model.rk4_step` in scalars.

        The four stages of :meth:`derivatives` (:meth:`_force` and
        :meth:`_accelerations`, which :meth:`derivatives` calls too) on local
        floats, no lists: the same operations in the same order (bit-identical
        results), then :meth:`constrain` on the result as the generic step does
        (this plant is not ``sampled``).  ``v`` is the same at every stage (``u``
        held).  Stage ``i`` gives the accelerations ``(ai, bi)``; the stage
        states are ``y`` (x + h/2 k1), ``z`` (x + h/2 k2) and ``w`` (x + h k3).
        """
        force, accelerations = self._force, self._accelerations
        v = self.commanded_speed(u)
        x0, x1, x2, x3 = x
        half = 0.5 * h
        a1, b1 = accelerations(x1, x2, x3, force(v, x2))
        y1, y2, y3 = x1 + half * x3, x2 + half * a1, x3 + half * b1
        a2, b2 = accelerations(y1, y2, y3, force(v, y2))
        z1, z2, z3 = x1 + half * y3, x2 + half * a2, x3 + half * b2
        a3, b3 = accelerations(z1, z2, z3, force(v, z2))
        w1, w2, w3 = x1 + h * z3, x2 + h * a3, x3 + h * b3
        a4, b4 = accelerations(w1, w2, w3, force(v, w2))
        sixth = h / 6.0
        x[0] = x0 + sixth * (x2 + 2.0 * y2 + 2.0 * z2 + w2)
        x[1] = x1 + sixth * (x3 + 2.0 * y3 + 2.0 * z3 + w3)
        x[2] = x2 + sixth * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        x[3] = x3 + sixth * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
        return self.constrain(x)

    def constrain(self, x: list[float]) -> list[float]:
        """End stops: clamp the position, stop the cart, keep the pendulum's generalised momentum."""
        half = self._half
        position = x[0]
        if position >= half:
            x[0] = half
        elif position <= -half:
            x[0] = -half
        else:
            return x
        xd = x[2]
        if (xd > 0.0) == (position > 0.0) and xd != 0.0:
            x[3] += self._ml * math.cos(x[1]) * xd / self._j
            x[2] = 0.0
        return x

    def measure(self, x: Sequence[float], u: Sequence[float]) -> list[float]:
        theta = x[1]
        theta -= _TWO_PI * math.ceil((theta - math.pi) / _TWO_PI)
        return [x[0], theta, 1.0 if abs(x[0]) >= self._half else 0.0]

    def energy(self, x: Sequence[float]) -> float:
        """Kinetic energy of cart and pendulum plus potential energy, J (zero at pivot height)."""
        theta, xd, td = x[1], x[2], x[3]
        kinetic = (0.5 * self._mt * xd * xd + self._ml * math.cos(theta) * xd * td
                   + 0.5 * self._j * td * td)
        return kinetic + self._mgl * math.cos(theta)

    def force_linear_model(self) -> tuple[np.ndarray, np.ndarray]:
        """Eqs. (17a)-(17b) linearised about upright: ``A`` (4×4), ``B`` (4×1) for the cart force ``F`` (N).

        For ``I = 0`` and no pivot damping this is seed 000's eq. (20), from
        (18) ``ẍ = −(m g / M) θ − (γ / M) ẋ + F / M`` and (19)
        ``θ̈ = ((M + m) g / (M l)) θ + (γ / (M l)) ẋ − F / (M l)``.
        """
        mt, j, ml, mgl, gamma, bp = self._mt, self._j, self._ml, self._mgl, self._gamma, self._bp
        det = mt * j - ml * ml
        A = np.array([[0.0, 0.0, 1.0, 0.0],
                      [0.0, 0.0, 0.0, 1.0],
                      [0.0, -ml * mgl / det, -j * gamma / det, ml * bp / det],
                      [0.0, mt * mgl / det, ml * gamma / det, -mt * bp / det]])
        B = np.array([[0.0], [0.0], [j / det], [-ml / det]])
        return A, B

    def linear_model(self) -> tuple[np.ndarray, np.ndarray]:
        """Linearisation about upright for the signed pulse frequency (Hz; positive = toward +x).

        ``F = G (k f − ẋ)`` with ``G = (M + m_eff) / τ`` and ``k`` = travel per
        pulse, substituted into :meth:`force_linear_model` (force limit not
        reached).
        """
        A, B = self.force_linear_model()
        A = A.copy()
        A[:, 2] -= B[:, 0] * self.drive_gain
        return A, B * (self.drive_gain * self.speed_per_hz)
