"""The identification rung of the working cp1h-cart flow: the pendulum's ω0² measured online.

A rod cut to another length swings at another frequency; the energy rung
(:mod:`rtctl.machines.cp1h_cart.energy_pump`) needs the rod's own ω0².  The
pendulum's equation about its pivot (θ = 0 upright, x the cart position,
g gravity) is linear in ω0²::

    θ̈ = ω0² (sin θ − cos θ · ẍ / g)                    y = ω0² · φ

so every scan gives one pair (φ, y) for a one-parameter least squares (plain
least squares, no forgetting and no prior: the rod does not change while it
runs; :class:`~rtctl.blocks.least_squares.LeastSquares` with its defaults,
written out here as the PLC writes it).  In the PLC's instructions:

* second differences of the measured angle (each difference wrapped to
  ±180°, CMPF + −F, so the hanging position's wrap gives no jump) and of the
  cart counter, over the scan times (−F, /F): θ̈ and ẍ of the previous scan;
* φ = SIN θ − COS θ · ẍ / g at that scan (SIN, COS, *F, /F, −F);
* both φ and y through the same two first-order lags (``filter_time`` each,
  :class:`~rtctl.blocks.filters.FirstOrderLag`'s backward-Euler step written
  out, one ``T + h`` for the four; 10 ms twice, −3 dB at 7.4 Hz on the 10 ms scan):
  filtering both sides of a linear model by one filter keeps it exact, and
  takes the 12-bit angle word's count (1.5 mrad, ±15 rad/s² in one second
  difference at 10 ms) out of the regression;
* the least-squares rung (two +F sums, Σφ² and Σφy, and a /F: the estimate
  Σφy / Σφ²).

**When the estimate is used** (``omega0_sq``): once the excitation Σφ² has
reached ``excitation`` and the estimate is within ``bounds`` × the nominal
ω0²; before that, and whenever it leaves those bounds, the nominal
``pendulum_frequency``² of the profile.  ``trusted`` says which.

Units: angles rad, positions m, ω0² rad²/s² (s⁻²), g m/s², excitation 1
(φ is dimensionless).  Plain floats in the rung's own slots: no block is
called and no tuple unpacked per scan (only SIN and COS), nothing allocated.
"""

from __future__ import annotations

import math

from rtctl.blocks.block import TIME, Block, Range
from rtctl.blocks.zoning import wrap_angle
from rtctl.errors import ConfigError

_POSITIVE = Range(0.0, low_open=True)
_sin, _cos, _PI = math.sin, math.cos, math.pi


class FrequencyRung(Block):
    """ω0² of the pendulum from the measured angle and cart position: θ, x in, ω0² (s⁻²) out.

    Parameters
    ----------
    nominal
        The nominal ω0², s⁻² (the profile's ``pendulum_frequency`` squared): the start and the fallback.
    gravity
        g, m/s².
    filter_time
        Time constant of each of the two lags on φ and y, s (0: no lag).
    excitation
        Σφ² (dimensionless) from which the estimate may be used.
    bounds
        (low, high) factors on ``nominal`` inside which the estimate may be used.

    After each scan: ``estimate`` (Σφy / Σφ², s⁻², the nominal until Σφ² > 0), ``sum_phi_sq`` (Σφ², the
    excitation reached), ``sum_phi_y`` (Σφy, s⁻²), ``omega0_sq`` (what the energy rung uses) and ``trusted``.
    """

    __slots__ = ("name", "nominal", "gravity", "filter_time", "excitation", "low", "high", "omega0_sq",
                 "trusted", "estimate", "sum_phi_sq", "sum_phi_y", "_lowest", "_highest", "_angle", "_position",
                 "_angle_rate", "_position_rate", "_dt", "_scans", "_phi_1", "_phi_2", "_y_1", "_y_2")

    def __init__(self, nominal: float, gravity: float, filter_time: float, excitation: float,
                 bounds: tuple[float, float], name: str = "omega0") -> None:
        self.name = name
        self.nominal = _POSITIVE.check(name, "nominal", nominal)
        self.gravity = _POSITIVE.check(name, "gravity", gravity)
        self.filter_time = TIME.check(name, "filter_time", filter_time)
        self.excitation = Range(0.0).check(name, "excitation", excitation)
        self.low, self.high = (_POSITIVE.check(name, "bounds", b) for b in bounds)
        if not self.low < self.high:
            raise ConfigError(f"{name}: bounds expected (low, high) with low < high, found {tuple(bounds)!r}")
        #: the bounds on the estimate, s⁻²
        self._lowest, self._highest = self.low * self.nominal, self.high * self.nominal
        self.reset()

    def reset(self) -> None:
        """Forget every sample: back to the nominal ω0²."""
        self.estimate = self.omega0_sq = self.nominal
        self.sum_phi_sq = self.sum_phi_y = 0.0
        self.trusted = False
        self._angle = self._position = self._angle_rate = self._position_rate = self._dt = 0.0
        self._phi_1 = self._phi_2 = self._y_1 = self._y_2 = 0.0  # the lags' outputs
        self._scans = 0

    def update(self, angle: float, position: float, h: float) -> float:
        """One scan (θ in rad, x in m, scan time h in s): the ω0² the energy rung uses, s⁻²."""
        scans = self._scans
        if scans == 0 or h <= 0.0:
            self._scans = 1
            self._angle, self._position = angle, position
            return self.omega0_sq
        theta = self._angle
        step = angle - theta
        if not -_PI < step <= _PI:
            step = wrap_angle(step)
        angle_rate = step / h
        position_rate = (position - self._position) / h
        self._angle = angle
        self._position = position
        if scans < 2:
            self._scans = 2
            self._angle_rate, self._position_rate, self._dt = angle_rate, position_rate, h
            return self.omega0_sq
        span = 0.5 * (h + self._dt)
        phi = _sin(theta) - _cos(theta) * ((position_rate - self._position_rate) / span) / self.gravity
        y = (angle_rate - self._angle_rate) / span
        self._angle_rate = angle_rate
        self._position_rate = position_rate
        self._dt = h
        tau = self.filter_time
        if tau != 0.0:  # each lag: out += (in - out)·h / (T + h)
            lag = tau + h
            first = self._phi_1
            self._phi_1 = first = first + (phi - first) * h / lag
            phi = self._phi_2
            self._phi_2 = phi = phi + (first - phi) * h / lag
            first = self._y_1
            self._y_1 = first = first + (y - first) * h / lag
            y = self._y_2
            self._y_2 = y = y + (first - y) * h / lag
        self.sum_phi_sq = information = self.sum_phi_sq + phi * phi
        self.sum_phi_y = total = self.sum_phi_y + phi * y
        if information > 0.0:
            self.estimate = estimate = total / information
        else:
            estimate = self.estimate
        if information >= self.excitation and self._lowest <= estimate <= self._highest:
            self.trusted = True
            self.omega0_sq = estimate
            return estimate
        self.trusted = False
        nominal = self.nominal
        self.omega0_sq = nominal
        return nominal
