"""Velocity from a quantised encoder angle: a constant-velocity Kalman filter.

Model per axis, sampling period T: state ``[angle, rate]``,
``angle[k+1] = angle[k] + T rate[k]``, ``rate[k+1] = rate[k] + w[k]``-ish, with
a piecewise-constant white acceleration of standard deviation
``acceleration_noise`` (rad/s^2; the process noise of filterpy's
``Q_discrete_white_noise``), and a measured angle with the quantisation noise
of the encoder, variance ``q^2/12`` for a resolution ``q`` (rad per count).

Two implementations of the same filter:

:class:`SteadyStateVelocityEstimator`
    Designed before the loop: the steady-state gain ``(k_angle, k_rate)`` of
    the filter in closed form (the alpha-beta filter's), checked against the
    filter's discrete Riccati equation.  The scan then runs the steady-state predictor-corrector in plain
    floats: four multiplications, no numpy, no allocation.  This is the
    estimator the controllers use; it needs neither filterpy nor scipy.stats.
:class:`KalmanVelocityEstimator`
    The time-varying filter, filterpy's ``predict()``/``update()`` every
    sample (numpy on 2x2 matrices: tens of microseconds a step).  Kept as the
    reference the steady-state filter is checked against and benchmarked
    beside (``benchmarks/bench_folqr.py``); after the gain has converged
    (a few hundred samples) both give the same estimate.  filterpy (which
    pulls matplotlib) is in the ``test`` and ``bench`` extras, not in the
    runtime's dependencies.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from rtctl.errors import ConfigError


def _check(sampling_period: float, resolution: float, acceleration_noise: float) -> None:
    for name, value in (("sampling period (s)", sampling_period), ("angle resolution (rad)", resolution),
                        ("acceleration noise (rad/s^2)", acceleration_noise)):
        if not value > 0.0:
            raise ConfigError(f"velocity estimator: expected a {name} > 0, found {value}")


def model(sampling_period: float, resolution: float,
          acceleration_noise: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(F, H, Q, R)`` of the constant-velocity model: transition, measurement, process and measurement noise."""
    _check(sampling_period, resolution, acceleration_noise)
    T = sampling_period
    F = np.array([[1.0, T], [0.0, 1.0]])
    H = np.array([[1.0, 0.0]])
    gamma = np.array([[T * T / 2.0], [T]])        # piecewise-constant acceleration over one period
    Q = gamma @ gamma.T * acceleration_noise ** 2
    R = np.array([[resolution ** 2 / 12.0]])
    return F, H, Q, R


def design_filter(sampling_period: float, resolution: float, acceleration_noise: float) -> Any:
    """The filterpy KalmanFilter of the same model (initial covariance wide); needs the ``test`` extra."""
    try:
        from filterpy.kalman import KalmanFilter
    except ModuleNotFoundError:
        raise ConfigError("the time-varying reference filter needs filterpy: pip install 'rtctl[test]'") from None
    F, H, Q, R = model(sampling_period, resolution, acceleration_noise)
    kf = KalmanFilter(dim_x=2, dim_z=1)
    kf.F, kf.H, kf.Q, kf.R = F, H, Q, R
    kf.P = np.diag([resolution ** 2, 100.0])
    return kf


def steady_state_gain(sampling_period: float, resolution: float, acceleration_noise: float) -> tuple[float, float]:
    """Steady-state Kalman gain ``(k_angle, k_rate)`` (1/1 and 1/s) of the alpha-beta filter, in closed form.

    With the tracking index ``λ = σ_a T² / σ_n`` (``σ_n = q / √12``) the
    steady-state gains of this model are ``α = 1 - r²``, ``β = 2 (1 - r)²``
    with ``r = 4 / (4 + λ + √(λ² + 8λ))`` (Kalata; Bar-Shalom, *Estimation
    with Applications to Tracking*, 6.5), and ``(k_angle, k_rate) = (α, β/T)``.
    The a-priori covariance P they imply is checked as a solution of the
    filter's discrete Riccati equation (the dual of a discrete LQR,
    :func:`rtctl.synthesis.checks.check_riccati`), so a wrong gain is a
    DesignError, never a silent estimate; numpy only, no scipy at start.
    """
    from rtctl.synthesis.checks import check_problem, check_riccati

    F, H, Q, R = model(sampling_period, resolution, acceleration_noise)
    T, noise = sampling_period, float(R[0, 0])
    index = acceleration_noise * T * T / math.sqrt(noise)
    r = 4.0 / (4.0 + index + math.sqrt(index * index + 8.0 * index))
    alpha, beta = 1.0 - r * r, 2.0 * (1.0 - r) ** 2
    innovation = noise / (r * r)                  # H P Hᵀ + R
    p11, p12 = alpha * innovation, beta / T * innovation
    p22 = (p11 * p12 / innovation - Q[0, 1]) / T + Q[1, 1]
    name = (f"velocity estimator (T = {sampling_period:.4g} s, resolution {resolution:.4g} rad, "
            f"acceleration noise {acceleration_noise:.4g} rad/s^2)")
    check_problem(name, F.T, H.T, Q, R, discrete=True)
    check_riccati(name, F.T, H.T, Q, R, np.array([[p11, p12], [p12, p22]]), discrete=True)
    return alpha, beta / T


class SteadyStateVelocityEstimator:
    """Steady-state Kalman filter for angle and rate, plain floats (the scan-path estimator).

    Parameters
    ----------
    sampling_period
        T, s.
    resolution
        Encoder resolution, rad per count (quantisation noise ``q^2/12``).
    acceleration_noise
        Standard deviation of the modelled acceleration, rad/s^2: larger tracks
        faster and passes more quantisation noise.
    """

    __slots__ = ("k_angle", "k_rate", "period", "angle", "rate")

    def __init__(self, sampling_period: float, resolution: float, acceleration_noise: float) -> None:
        self.k_angle, self.k_rate = steady_state_gain(sampling_period, resolution, acceleration_noise)
        self.period = sampling_period
        self.angle = 0.0
        self.rate = 0.0

    def reset(self, angle: float, rate: float = 0.0) -> None:
        """Start from a known angle (rad) and rate (rad/s)."""
        self.angle = angle
        self.rate = rate

    def update(self, measured: float, elapsed: float = 0.0) -> float:
        """One predict + correct with the measured angle (rad); returns the rate estimate (rad/s).

        ``elapsed`` is the time since the previous sample (s; 0 = the design
        period).  After a missed slot the prediction spans ``elapsed`` and the
        rate correction is scaled by ``period / elapsed``, so the residual
        accumulated over the gap is read as a rate error over the gap, not
        over one period.
        """
        if elapsed > self.period:
            predicted = self.angle + elapsed * self.rate
            residual = measured - predicted
            self.angle = predicted + self.k_angle * residual
            self.rate += self.k_rate * (self.period / elapsed) * residual
            return self.rate
        predicted = self.angle + self.period * self.rate
        residual = measured - predicted
        self.angle = predicted + self.k_angle * residual
        self.rate += self.k_rate * residual
        return self.rate


class KalmanVelocityEstimator:
    """The time-varying filterpy KalmanFilter, run every sample (reference and benchmark)."""

    def __init__(self, sampling_period: float, resolution: float, acceleration_noise: float) -> None:
        self.filter = design_filter(sampling_period, resolution, acceleration_noise)
        self._z = np.zeros(1)

    @property
    def angle(self) -> float:
        return float(self.filter.x[0, 0])

    @property
    def rate(self) -> float:
        return float(self.filter.x[1, 0])

    def reset(self, angle: float, rate: float = 0.0) -> None:
        self.filter.x = np.array([[angle], [rate]])

    def update(self, measured: float) -> float:
        self._z[0] = measured
        self.filter.predict()
        self.filter.update(self._z)
        return float(self.filter.x[1, 0])
