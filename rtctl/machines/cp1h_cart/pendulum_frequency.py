"""The identification rung of the working cp1h-cart flow: the pendulum's ω0² measured online.

A rod cut to another length swings at another frequency; the energy rung
(:mod:`rtctl.machines.cp1h_cart.energy_pump`) needs the rod's own ω0².  The
pendulum's equation about its pivot (θ = 0 upright, x the cart position,
g gravity) is linear in ω0²::

    θ̈ = ω0² (sin θ − cos θ · ẍ / g)                    y = ω0² · φ

so every scan gives one pair (φ, y) for a one-parameter recursive least
squares (:class:`~rtctl.blocks.least_squares.LeastSquares`, plain least
squares: the rod does not change while it runs).  In the PLC's instructions:

* second differences of the measured angle (each difference wrapped to
  ±180°, CMPF + −F, so the hanging position's wrap gives no jump) and of the
  cart counter, over the scan times (−F, /F): θ̈ and ẍ of the previous scan;
* φ = SIN θ − COS θ · ẍ / g at that scan (SIN, COS, *F, /F, −F);
* both φ and y through the same two first-order lags (``filter_time`` each,
  :class:`~rtctl.blocks.filters.FirstOrderLag`; 10 ms twice, −3 dB at 7.4 Hz on the 10 ms scan):
  filtering both sides of a linear model by one filter keeps it exact, and
  takes the 12-bit angle word's count (1.5 mrad, ±15 rad/s² in one second
  difference at 10 ms) out of the regression;
* the least-squares rung (two +F sums and a /F).

**When it takes samples**: while the pendulum swings (the flow runs this rung
unless its previous scan was in the inverted region, and calls
:meth:`FrequencyRung.hold` once, on the scan the pendulum enters the inverted region; the rung
is not called again until it swings).  By the catch the estimate is within 0.1 % of the rod's
ω0²; in balance the angle moves by milliradians, the regressor is mostly the
cart's acceleration, which there is the controllers' reaction to the measured
angle with its quantisation and noise, and the plain least squares drifted
without bound (measured on the nominal rod, seed 000's model: +1.3 % at 20 s,
+4 % at 60 s, +9.5 % at 150 s with 0.1° angle noise; +2.2 % at 150 s
without).  A held rung restarts its differences and its lags at the next
sample (a gap in the scans is no second difference); its sums stay, since the
rod has not changed.

**When the estimate is used** (``omega0_sq``): once the excitation Σφ² has
reached ``excitation`` and the estimate is within ``bounds`` × the nominal
ω0²; before that, and whenever it leaves those bounds, the nominal
``pendulum_frequency``² of the profile.  ``trusted`` says which.

Units: angles rad, positions m, ω0² rad²/s² (s⁻²), g m/s², excitation 1
(φ is dimensionless).  Plain floats, nothing allocated per call.
"""

from __future__ import annotations

import math
from rtctl.blocks.block import Block, Range
from rtctl.blocks.filters import FirstOrderLag
from rtctl.blocks.least_squares import LeastSquares
from rtctl.blocks.zoning import wrap_angle
from rtctl.errors import ConfigError

_POSITIVE = Range(0.0, low_open=True)
_sin, _cos = math.sin, math.cos


class FrequencyRung(Block):
    """ω0² of the pendulum from the measured angle and cart position: θ, x in, ω0² (s⁻²) out.

    Parameters
    ----------
    nominal
        The nominal ω0², s⁻² (the profile's ``pendulum_frequency`` squared): the start and the fallback.
    gravity
        g, m/s².
    filter_time
        Time constant of each of the two lags on φ and y, s.
    excitation
        Σφ² (dimensionless) from which the estimate may be used.
    bounds
        (low, high) factors on ``nominal`` inside which the estimate may be used.
    """

    __slots__ = ("name", "nominal", "gravity", "excitation", "low", "high", "rls", "lags", "omega0_sq",
                 "trusted", "_angle", "_position", "_angle_rate", "_position_rate", "_dt", "_scans")

    def __init__(self, nominal: float, gravity: float, filter_time: float, excitation: float,
                 bounds: tuple[float, float], name: str = "omega0") -> None:
        self.name = name
        self.nominal = _POSITIVE.check(name, "nominal", nominal)
        self.gravity = _POSITIVE.check(name, "gravity", gravity)
        self.excitation = Range(0.0).check(name, "excitation", excitation)
        self.low, self.high = (_POSITIVE.check(name, "bounds", b) for b in bounds)
        if not self.low < self.high:
            raise ConfigError(f"{name}: bounds expected (low, high) with low < high, found {tuple(bounds)!r}")
        self.rls = LeastSquares(self.nominal, name=f"{name} least squares")
        #: phi's two lags, then y's two lags
        self.lags = tuple(FirstOrderLag(filter_time, name=f"{name} filter {i}") for i in range(4))
        self.reset()

    @property
    def estimate(self) -> float:
        """The least-squares estimate of ω0², s⁻² (whether or not it is used yet)."""
        return self.rls.estimate

    def reset(self) -> None:
        """Forget every sample: back to the nominal ω0²."""
        self.rls.reset()
        self._restart()
        self.omega0_sq = self.nominal
        self.trusted = False
        self._angle = self._position = self._angle_rate = self._position_rate = self._dt = 0.0

    def hold(self) -> float:
        """A scan without a sample: the ω0² in use (s⁻²) held; the next :meth:`update` starts over from its sample."""
        if self._scans:
            self._restart()
        return self.omega0_sq

    def _restart(self) -> None:
        """The next :meth:`update` primes the differences again, and the lags start from 0; the sums stay."""
        self._scans = 0
        for lag in self.lags:
            lag.reset()

    def update(self, angle: float, position: float, h: float) -> float:
        """One scan (θ in rad, x in m, scan time h in s): the ω0² the energy rung uses, s⁻²."""
        scans = self._scans
        if scans == 0 or h <= 0.0:
            self._scans = 1
            self._angle, self._position = angle, position
            return self.omega0_sq
        theta = self._angle
        angle_rate = wrap_angle(angle - theta) / h
        position_rate = (position - self._position) / h
        self._angle = angle
        self._position = position
        if scans < 2:
            self._scans = 2
            self._angle_rate, self._position_rate, self._dt = angle_rate, position_rate, h
            return self.omega0_sq
        span = 0.5 * (h + self._dt)
        accel = (position_rate - self._position_rate) / span
        phi = _sin(theta) - _cos(theta) * accel / self.gravity
        y = (angle_rate - self._angle_rate) / span
        self._angle_rate = angle_rate
        self._position_rate = position_rate
        self._dt = h
        first_phi, second_phi, first_y, second_y = self.lags
        phi = second_phi.update(first_phi.update(phi, h), h)
        y = second_y.update(first_y.update(y, h), h)
        rls = self.rls
        estimate = rls.update(phi, y)
        nominal = self.nominal
        if rls.excitation >= self.excitation and self.low * nominal <= estimate <= self.high * nominal:
            self.trusted = True
            self.omega0_sq = estimate
            return estimate
        self.trusted = False
        self.omega0_sq = nominal
        return nominal
