"""Seed 000's gear inference and the working flow's two-loop design (sections 5, 7 and 8 of :mod:`.design`).

From SI gains to the PLC's counts and PID(190) words through the program's
scaling chain; which electronic gear lets each of Table II's sets stand;
and the default flow's LQR on the cart acceleration, integrated once into
two PI blocks, checked on the plant's own linearisation sampled at the scan.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import scipy.linalg

from rtctl.plant import build
from rtctl.blocks.pid190_words import gains_from_words, words_from_gains
from rtctl.errors import ConfigError
from rtctl.machines.cp1h_cart.design_model import TABLE_II, TWO_LOOP_CONTROLLER, TWO_LOOP_Q, TWO_LOOP_R
from rtctl.machines.cp1h_cart.plc_flow import INVERTED, Params as PlcParams, loop_scaling
from rtctl.profile.schema import Profile
from rtctl.synthesis.discretise import zero_order_hold
from rtctl.synthesis.lqr import lqr


def _pendulum(profile: Profile) -> tuple[float, float]:
    """(c, ω0²) of the pendulum about upright: c = m l / J (1/m), ω0² = m g l / J (1/s²)."""
    p = profile.plant.params
    l = getattr(p, "pendulum_com_distance", p.pendulum_length)
    J = getattr(p, "pendulum_inertia", 0.0) + p.pendulum_mass * l * l
    return p.pendulum_mass * l / J, p.pendulum_mass * p.gravity * l / J


def gear_inference(profile: Profile, params: PlcParams) -> dict[str, Any]:
    """Cart speed per PLC unit G each Table II set needs, and the travel per pulse that makes it.

    G (m/s per rad of PID output) = PV counts per rad × Hz per MV count
    (inverted region) × travel per pulse.  A set (Kp, Ti, Td) stands only if
    Ki = G Kp / Ti > g (the angle-only loop with the cart speed as input) and
    the derivative, sampled at the scan, does not ring: c G Kp Td < 1 (one scan
    of the rate r_{k+1} = r_k - c Kd (r_k - r_{k-1}) has roots 1 and -c Kd).
    """
    c, w0sq = _pendulum(profile)
    chain = loop_scaling(params, profile)
    hz_per_rad = chain.pv_counts_per_rad * chain.hz_per_mv_count[INVERTED]
    g = w0sq / c
    sets = {}
    for kp, ti, td in TABLE_II:
        low = g * ti / kp
        high = 1.0 / (c * kp * td) if td > 0 else math.inf
        sets[f"{{{kp:g},{ti:g},{td:g}}}"] = {"G_min": low, "G_max": high, "possible": low < high,
                                             "per_pulse_min": low / hz_per_rad, "per_pulse_max": high / hz_per_rad}
    per_pulse = chain.metres_per_pulse
    return {"hz_per_rad": hz_per_rad, "g": g, "c": c, "sets": sets, "per_pulse": per_pulse,
            "G": None if per_pulse is None else hz_per_rad * per_pulse,
            "ranking_window": [g * 1.0 / 3.0, g * 1.0 / 2.0]}


def two_loop_design(profile: Profile, Q=TWO_LOOP_Q, R: float = TWO_LOOP_R) -> dict[str, Any]:
    """The default flow's gains: LQR for the cart acceleration, integrated once into two PI blocks, as PID(190) words."""
    from rtctl.machines.cp1h_cart.plc_cart import pv_scale

    c, w0sq = _pendulum(profile)
    A = np.array([[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0], [0.0, 0.0, w0sq, 0.0]])
    B = np.array([[0.0], [1.0], [0.0], [-c]])
    design = lqr(A, B, np.diag(Q), [[R]])
    K = -design.K.ravel()  # a = K [x, ẋ, θ, θ̇]
    out: dict[str, Any] = {"Q": list(Q), "R": R, "K": K.tolist(), "poles": [_c(z) for z in design.poles],
                           "omega0": math.sqrt(w0sq), "c": c,
                           "angle": {"Kp": float(K[3]), "Ti": float(K[3] / K[2])},
                           "cart": {"Kp": float(K[1]), "Ti": float(K[1] / K[0])}}
    config = profile.controllers.get(TWO_LOOP_CONTROLLER)
    if config is None or config.kind != "plc-flow":
        return out
    p = config.params
    speed_per_count = p.frequency_max / ((1 << p.bits) - 1) * 2.0 * p.travel_per_pulse * p.block_span
    for loop, pv_range in (("angle", p.angle_pv_range), ("cart", p.cart_pv_range)):
        scale = pv_scale(*pv_range, p.bits, loop)
        counts = out[loop]["Kp"] / (scale.slope * speed_per_count)
        entry = out[loop]
        entry.update(Kp_counts=counts, pv_counts_per_unit=scale.slope)
        try:
            w = words_from_gains(counts, entry["Ti"], 0.0, sampling_period=p.sampling_period, bits=p.bits,
                                 name=f"designed {loop} PID(190)")
            entry["words"] = {"proportional_band": w.proportional_band, "integral_constant": w.integral_constant,
                              "derivative_constant": w.derivative_constant}
        except ConfigError as exc:
            entry["error"] = str(exc)
        mine = getattr(p, loop)
        entry["profile"] = {"Kp_counts": mine.proportional_gain, "Ti": mine.integral_time}
    out["speed_per_mv_count"] = speed_per_count
    out["block_span"] = p.block_span
    out["discrete"] = _two_loop_discrete(profile, K, p.sampling_period)
    return out


def _two_loop_discrete(profile: Profile, K: np.ndarray, h: float) -> dict[str, Any]:
    """The PI + PI speed command on the plant's own linearisation (drive lag, force model), sampled at h."""
    plant = build(profile)
    A, B = plant.linear_model()  # input: signed pulse frequency, Hz
    B = B / plant.speed_per_hz  # input: commanded speed, m/s
    n = A.shape[0]
    Ad = scipy.linalg.expm(A * h)
    Bd = zero_order_hold(A, B, h)[1]
    # augmented state [plant (x, θ, ẋ, θ̇), s] with s = K1 ∫x + K3 ∫θ, the one integral combination that acts
    # (the other is a neutral mode at z = 1 that moves nothing); V = s + K2 x + K4 θ, rectangle integration
    F = np.zeros((n + 1, n + 1))
    F[:n, :n] = Ad
    F[n, n] = 1.0
    F[n, 0], F[n, 1] = h * K[0], h * K[2]
    gain = np.zeros((1, n + 1))
    gain[0, 0], gain[0, 1], gain[0, n] = K[1], K[3], 1.0
    G = np.vstack([Bd, np.zeros((1, 1))])
    closed = F + G @ gain
    radius = float(np.max(np.abs(np.linalg.eigvals(closed))))
    return {"spectral_radius": radius, "stable": radius < 1.0}


def plc_words(pid: dict[str, float], params: PlcParams, profile: Profile) -> dict[str, Any]:
    """SI PID gains -> PLC counts (inverted region scaling) -> PID(190) words, or why not."""
    chain = loop_scaling(params, profile)
    speed = chain.speed_per_mv_count(INVERTED)
    if speed is None:
        return {"error": "the plant has no pulse drive figures (travel_per_rev, pulses_per_rev)"}
    counts = pid["Kp"] / (chain.pv_counts_per_rad * speed)
    out: dict[str, Any] = {"Kp_counts": counts, "pv_counts_per_rad": chain.pv_counts_per_rad,
                           "speed_per_mv_count": speed}
    try:
        w = words_from_gains(counts, pid["Ti"] if pid["Ti"] > 0 else None, max(pid["Td"], 0.0),
                             sampling_period=params.sampling_period, name="designed inverted-region PID(190)")
        out["words"] = {"proportional_band": w.proportional_band, "integral_constant": w.integral_constant,
                        "derivative_constant": w.derivative_constant, "sampling_period": w.sampling_period}
        out["words_back"] = dict(zip(("Kp_counts", "Ti", "Td"), gains_from_words(w)))
    except ConfigError as exc:
        out["error"] = str(exc)
    return out


def _plc_params(profile: Profile, name: str = "plc-flow") -> PlcParams:
    """The params of controller ``name`` if it is of kind plc-flow-fig5, else of the first such, else defaults."""
    config = profile.controllers.get(name)
    if config is not None and config.kind == "plc-flow-fig5":
        return config.params
    for config in profile.controllers.values():
        if config.kind == "plc-flow-fig5":
            return config.params
    return PlcParams()


def _c(z: complex) -> list[float]:
    return [round(float(np.real(z)), 6) + 0.0, round(float(np.imag(z)), 6) + 0.0]   # + 0.0: no "-0"
