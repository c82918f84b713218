"""Seed 001's performance metrics (appendix, eqs. 41-48), on uniformly sampled runs.

Readings where the seed is ambiguous (docs/seed001.md lists them too):

* Settling band (eq. 42, "within 5 %"): 5 % of the step size ``|y_final - y(0)|``
  when the signal has to travel (the cart: 5 % of 0.5 m = 25 mm).  For the
  states whose initial and final values are both 0 (θ, ẋ, θ̇) a percentage of
  the final value is meaningless; the band is 5 % of the signal's peak
  excursion ``max |y - y_final|`` over the run.
* Rise time (eq. 43): from the first time ``y`` reaches 10 % of ``y_final`` to
  the first time it reaches 90 %; undefined (``None``) when ``y_final = 0``,
  as the seed's "-" entries.  A response that first moves the wrong way (the
  LQR and PD carts back up to swing the pendulum) is timed from the first
  crossing of 10 % after that.
* Overshoot (eq. 44): ``max(y) - y_final`` literally, in the state's unit (not
  a ratio); for a state that swings negative first it sees only the positive
  side.
* Steady-state error (eq. 45): ``y(t_final) - y_final``, the last sample.
* Average power (eq. 46): the sum over samples is read as the time integral
  ``(1/t_final) ∫ u i dt`` (a literal sum of 25,000 samples divided by 25 s
  would scale with the sampling rate); ``u`` is the applied voltage, ``i`` the
  winding current, signed (regeneration counts negative).
* Cost of transport (eq. 48): ``P̄ / (g (M + m) r / t_settle)`` per state with
  the cart travel ``r = |r_x|`` for every state: the seed prints a COT for θ,
  ẋ and θ̇ although their references are 0, which would make the literal
  ratio infinite.
"""

from __future__ import annotations

import numpy as np

#: settling band of eq. (42)
SETTLING_FRACTION = 0.05


def settling_time(t: np.ndarray, y: np.ndarray, final: float, fraction: float = SETTLING_FRACTION) -> float:
    """Eq. (42): the time after which ``|y - final|`` stays within the band, s.

    Parameters
    ----------
    t, y
        Sample times (s) and the signal (its SI unit).
    final
        ``y_final``, the value the signal should settle to.
    fraction
        Band as a fraction of the step size ``|final - y[0]|``, or of the peak
        excursion ``max |y - final|`` when the step size is 0.

    Returns
    -------
    float
        The first sample time from which the signal never leaves the band;
        ``t[0]`` if it never leaves it, ``inf`` if the last sample is outside.
    """
    error = np.abs(np.asarray(y, dtype=float) - final)
    size = abs(final - float(y[0]))
    if size == 0.0:
        size = float(error.max())
    band = fraction * size
    outside = np.nonzero(error > band)[0]
    if outside.size == 0:
        return float(t[0])
    last = int(outside[-1])
    return float("inf") if last == len(t) - 1 else float(t[last + 1])


def rise_time(t: np.ndarray, y: np.ndarray, final: float, low: float = 0.1, high: float = 0.9) -> float | None:
    """Eq. (43): time from ``low * final`` to ``high * final``, s; ``None`` when ``final`` is 0 or never reached."""
    if final == 0.0:
        return None
    y = np.asarray(y, dtype=float) / final      # normalised, rises towards 1
    above_high = np.nonzero(y >= high)[0]
    if above_high.size == 0:
        return None
    k_high = int(above_high[0])
    below_low = np.nonzero(y[:k_high] < low)[0]
    k_low = int(below_low[-1]) + 1 if below_low.size else 0
    return float(t[k_high] - t[k_low])


def overshoot(y: np.ndarray, final: float) -> float:
    """Eq. (44): ``max(y) - y_final``, in the signal's unit."""
    return float(np.max(y) - final)


def steady_state_error(y: np.ndarray, final: float) -> float:
    """Eq. (45): ``y(t_final) - y_final``, in the signal's unit."""
    return float(y[-1] - final)


def average_power(t: np.ndarray, power: np.ndarray) -> float:
    """Eq. (46) as a time average ``Σ p_k Δt / t_final``, W.

    Each sample is held for its interval (zero-order hold, as the voltage is
    applied), so on a uniform grid of ``N`` samples covering ``t_final = N Δt``
    this is the mean of ``power``.
    """
    if len(t) != len(power) or len(t) == 0:
        raise ValueError(f"average_power: {len(t)} times and {len(power)} power samples")
    return float(np.mean(power))


def cost_of_transport(mean_power: float, total_mass: float, gravity: float, distance: float,
                      settling: float) -> float:
    """Eq. (48): ``P̄ / (g (M + m) r / t_settle)``, dimensionless.

    Parameters
    ----------
    mean_power
        ``P̄``, W.
    total_mass
        ``M + m``, kg (the seed's; the reflected rotor inertia is not a mass that travels).
    gravity
        ``g``, m/s².
    distance
        ``r``, m: the cart travel (see the module notes).
    settling
        ``t_settle`` of the state the COT is given for, s.
    """
    if not np.isfinite(settling) or settling <= 0.0:
        return float("inf") if not np.isfinite(settling) else 0.0
    return float(mean_power / (gravity * total_mass * distance / settling))
