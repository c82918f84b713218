"""The swing-up rungs of the working cp1h-cart flow: an energy pump written as PLC arithmetic.

The CP1H has floating-point instructions (+F, -F, *F, /F, COS(467), ABS, CMPF,
LIMT), so the rungs below are ladder-legal (:meth:`EnergyPump.observe` every
scan, :meth:`EnergyPump.update` in the pendulum region).  With θ = 0 upright, the pendulum's energy per unit of
its inertia about the pivot (rad²/s², 0 upright at rest, -2 ω0² hanging at
rest) is::

    e = ½ θ̇² + ω0² (cos θ - 1)                                 (*F, COS, -F, +F)

A cart acceleration ``a`` changes it at ``ė = -c a θ̇ cos θ`` (c = m l / J), so
the pump (Åström and Furuta's rule) pushes against ``θ̇ cos θ`` in proportion
to the energy still missing, limited to ``accel_limit``::

    a = LIMT(gain · (e - target) · sgn(θ̇ cos θ), ±accel_limit)  (*F, CMPF, LIMT)
        - centring · x - damping · V                           (*F, -F)
    V = LIMT(V + a · h, ±speed_limit)                          (*F, +F, LIMT)

``sgn(0) = +1`` starts the swing from hanging exactly at rest.  The speed
register ``V`` (m/s, toward +x) is what the pulse output turns into a
frequency; the centring terms keep the cart's excursion inside the travel
(a weak PD on the cart position through the same speed register).

Angle rate: the difference of successive angles over the scan time, wrapped
to (-π, π] so the hanging position (±180°, where the sensor word wraps) gives
no jump (CMPF + -F), then a first-order filter of time constant
``rate_filter`` (the incomplete derivative a PLC programmer writes as
``r += (Δθ/h - r) · h / (T + h)``).

Built from rtctl's blocks: the rate filter is a
:class:`~rtctl.blocks.filters.FirstOrderLag`, the two LIMTs are
:class:`~rtctl.blocks.limits.Limit` blocks and the speed register is a
clamped :class:`~rtctl.blocks.calculus.Integral` of the acceleration.
Plain floats, nothing allocated per call.
"""

from __future__ import annotations

import math
from typing import ClassVar

from rtctl.blocks.block import ANY, Block, Range
from rtctl.blocks.calculus import Integral
from rtctl.blocks.filters import FirstOrderLag
from rtctl.blocks.limits import Limit
from rtctl.blocks.zoning import wrap_angle

_NON_NEGATIVE = Range(0.0)
_cos = math.cos


class EnergyPump(Block):
    """Energy swing-up as a speed register: θ, x in, cart speed command out.

    Parameters
    ----------
    omega0_sq
        ω0² = m g l / J of the pendulum, rad²/s² (the working flow sets it every scan from its identification
        rung, :mod:`rtctl.machines.cp1h_cart.pendulum_frequency`).
    gain
        Pump gain, (m/s²) per (rad²/s²) of missing energy.
    accel_limit
        Largest pump acceleration, m/s².
    speed_limit
        Largest speed command, m/s.
    centring, damping
        Cart position and speed feedback on the acceleration, 1/s², 1/s.
    rate_filter
        Time constant of the angle-rate filter, s (0 = plain difference).
    target
        Energy the pump aims at, rad²/s² (0 = exactly enough to reach upright).
    """

    __slots__ = ("name", "omega0_sq", "gain", "accel_limit", "speed_limit", "centring", "damping", "target",
                 "rate", "energy", "cosine", "accel", "rate_lag", "push_limit", "speed_register", "_last", "_started")
    #: the constants an operator may change online
    ranges: ClassVar[dict[str, Range]] = {"gain": _NON_NEGATIVE, "accel_limit": _NON_NEGATIVE, "target": ANY}

    def __init__(self, omega0_sq: float, gain: float, accel_limit: float, speed_limit: float,
                 centring: float, damping: float, rate_filter: float = 0.0, target: float = 0.0,
                 name: str = "swing") -> None:
        self.name = name
        self.omega0_sq = float(omega0_sq)
        self.target = float(target)
        self.gain = float(gain)
        self.accel_limit = float(accel_limit)
        self.speed_limit = float(speed_limit)
        self.centring = float(centring)
        self.damping = float(damping)
        self.rate_lag = FirstOrderLag(rate_filter, name=f"{name} angle-rate filter")
        self.push_limit = Limit(-self.accel_limit, self.accel_limit, name=f"{name} pump LIMT")
        self.speed_register = Integral(1.0, low=-self.speed_limit, high=self.speed_limit,
                                       name=f"{name} speed register")
        self.reset()

    def _apply(self, name: str, value: float) -> None:
        setattr(self, name, value)
        if name == "accel_limit":
            self.push_limit.minimum = -value
            self.push_limit.maximum = value

    @property
    def rate_filter(self) -> float:
        """Time constant of the angle-rate filter, s."""
        return self.rate_lag.time_constant

    @property
    def speed(self) -> float:
        """The speed register, m/s toward +x."""
        return self.speed_register.y

    @speed.setter
    def speed(self, value: float) -> None:
        self.speed_register.y = value

    def reset(self, speed: float = 0.0) -> None:
        """Forget the rate history; start the speed register at ``speed`` (m/s)."""
        self.speed_register.y = float(speed)
        self.rate = 0.0
        self.rate_lag.reset(0.0)
        self.energy = -2.0 * self.omega0_sq
        self.cosine = -1.0
        self.accel = 0.0
        self._last = 0.0
        self._started = False

    def observe(self, theta: float, h: float) -> float:
        """Angle-rate and energy rungs, every scan (both regions): returns the filtered θ̇, rad/s."""
        if not self._started or h <= 0.0:
            self._started = True
            raw = self.rate
        else:
            raw = wrap_angle(theta - self._last) / h
        self._last = theta
        self.rate = rate = self.rate_lag.update(raw, h)
        self.cosine = cosine = _cos(theta)
        self.energy = 0.5 * rate * rate + self.omega0_sq * (cosine - 1.0)
        return rate

    def update(self, position: float, h: float) -> float:
        """Swing-up rungs for one scan (after :meth:`observe`): the new speed register, m/s."""
        push = self.gain * (self.energy - self.target)
        if self.rate * self.cosine < 0.0:
            push = -push
        register = self.speed_register
        accel = self.push_limit.update(push) - self.centring * position - self.damping * register.y
        self.accel = accel
        return register.update(accel, h)
