"""``rtctl design --profile quanser-rip``: the design behind seed 002's controllers.

Reports the linear model about upright (seed 002 eq. 9 from the profile's
plant), the LQR gain by Riccati from the printed M, S beside the printed K and
their difference, the closed-loop poles of both, the linear closed loop of
FO-LQR with its Oustaloup filters (at the fixed orders, and at β = γ = 0, the
orders AFO-LQR's adaptation law gives for small errors), the velocity
estimator's gains and the Oustaloup accuracy table for several orders.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from rtctl.control import folqr
from rtctl.control.estimators import steady_state_gain
from rtctl.control.fractional import accuracy_table, fixed_pole_weights, OperatorSpec
from rtctl.synthesis.lqr import closed_loop_poles, controllability_rank, lqr

ACCURACY_ORDERS = (-1.0, -0.5, 0.0, 0.5, 0.755, 0.782, 1.0)


def fractional_closed_loop(A: np.ndarray, B: np.ndarray, gain, orders: tuple[float, float],
                           specs: tuple[OperatorSpec, OperatorSpec]) -> np.ndarray:
    """Poles of the linear plant with ``u = −k_α e_α − k_θ e_θ − k_α̇ D^β e_α − k_θ̇ D^γ e_θ``.

    Continuous time; each D^r is the fixed-pole Oustaloup realisation
    ``D(r) e + sum R_i x_i``, ``x_i' = −p_i x_i + e`` (the discrete filter's
    continuous original).
    """
    k_a, k_t, k_ad, k_td = gain
    blocks = []
    for position, r, spec in ((0, orders[0], specs[0]), (1, orders[1], specs[1])):
        poles, direct, residues = fixed_pole_weights(spec, r)
        blocks.append((position, poles, direct, residues))
    n = A.shape[0]
    m = sum(len(b[1]) for b in blocks)
    # u = F z over the augmented state z = [x, filters]
    F = np.zeros(n + m)
    F[0] = -k_a
    F[1] = -k_t
    offset = n
    big = np.zeros((n + m, n + m))
    big[:n, :n] = A
    for (position, poles, direct, residues), k in zip(blocks, (k_ad, k_td)):
        F[position] += -k * direct
        F[offset:offset + len(poles)] += -k * residues
        for i, p in enumerate(poles):
            big[offset + i, offset + i] = -p
            big[offset + i, position] = 1.0
        offset += len(poles)
    big[:n, :] += B @ F[None, :]
    return np.linalg.eigvals(big)


def _poles(values: np.ndarray) -> list[list[float]]:
    ordered = sorted(values, key=lambda z: (z.real, z.imag))
    return [[float(z.real), float(z.imag)] for z in ordered]


def report(profile) -> dict[str, Any]:
    """The design report as a JSON-able dict."""
    A, B = folqr.linear_model(profile)
    out: dict[str, Any] = {"profile": profile.name, "sampling_period": profile.scan.period,
                           "A": A.tolist(), "B": B.ravel().tolist(),
                           "controllability_rank": controllability_rank(A, B),
                           "open_loop_poles": _poles(np.linalg.eigvals(A))}
    controllers = {}
    for name, config in profile.controllers.items():
        if config.kind not in ("lqr", "fo-lqr", "afo-lqr"):
            continue
        p = config.params
        design = lqr(A, B, np.diag(p.state_weights), [[p.input_weight]], name=f"controller {name} ({config.kind})")
        riccati = design.K[0]
        given = np.asarray(p.gain, dtype=float)
        used = given if p.gain_source == "given" else riccati
        entry = {
            "kind": config.kind, "gain_source": p.gain_source,
            "state_weights": list(p.state_weights), "input_weight": p.input_weight,
            "riccati_gain": riccati.tolist(), "riccati_residual": design.residual,
            "given_gain": given.tolist(), "difference": (given - riccati).tolist(),
            "relative_difference": ((given - riccati) / riccati).tolist(),
            "sqrt_q_alpha_over_rho": math.sqrt(p.state_weights[0] / p.input_weight),
            "riccati_poles": _poles(design.poles),
            "given_poles": _poles(closed_loop_poles(A, B, given[None, :])),
        }
        if config.kind in ("fo-lqr", "afo-lqr"):
            spec_args = dict(n=p.oustaloup_n, band=(p.oustaloup_low, p.oustaloup_high),
                             sampling_period=profile.scan.period, variant=p.oustaloup_variant,
                             method=p.discretisation)
            if config.kind == "fo-lqr":
                orders = (p.arm_order, p.pendulum_order)
                specs = (OperatorSpec(pivot_order=p.arm_order, **spec_args),
                         OperatorSpec(pivot_order=p.pendulum_order, **spec_args))
            else:
                orders = (0.0, 0.0)
                specs = (OperatorSpec(pivot_order=p.pivot_order, **spec_args),) * 2
            poles = fractional_closed_loop(A, B, used, orders, specs)
            entry["fractional_orders"] = list(orders)
            entry["fractional_poles"] = _poles(poles)
            entry["fractional_stable"] = bool(np.all(poles.real < 0.0))
            entry["fractional_max_real"] = float(np.max(poles.real))
        if config.kind == "afo-lqr":
            scale = 180.0 / math.pi if p.error_unit == "deg" else 1.0
            entry["error_unit"] = p.error_unit
            entry["order_at"] = {f"{e_deg} deg": [math.tanh(p.arm_order_rate * (math.radians(e_deg) * scale) ** 3),
                                                  math.tanh(p.pendulum_order_rate * (math.radians(e_deg) * scale) ** 3)]
                                 for e_deg in (0.5, 2.0, 10.0, 30.0)}
        resolution = p.encoder_resolution or _channel_resolution(profile)
        entry["estimator_gain"] = list(steady_state_gain(profile.scan.period, resolution, p.acceleration_noise))
        controllers[name] = entry
    out["controllers"] = controllers
    out["oustaloup_accuracy"] = [
        {"order": row.order, "variant": row.variant, "realisation": row.realisation,
         "magnitude_error_db": row.magnitude_error_db, "phase_error_deg": row.phase_error_deg,
         "band": list(row.band)}
        for row in accuracy_table(ACCURACY_ORDERS, sampling_period=profile.scan.period)]
    return out


def _channel_resolution(profile) -> float:
    for channel in profile.io.inputs:
        if channel.scaling is not None and channel.unit == "rad":
            (r0, r1), (e0, e1) = channel.scaling.raw, channel.scaling.eng
            return abs((e1 - e0) / (r1 - r0))
    return 2 * math.pi / 2048


def _vector(values) -> str:
    return "[" + ", ".join(f"{v:.4g}" for v in values) + "]"


def _pole_list(poles) -> str:
    return ", ".join(f"{re:.4g}{im:+.4g}j" if abs(im) > 1e-9 else f"{re:.4g}" for re, im in poles)


def format_report(data: dict[str, Any]) -> str:
    """The report as text."""
    lines = [f"design for profile {data['profile']} (sampling period {data['sampling_period'] * 1e3:g} ms)",
             "linear model about upright (seed 002 eq. 9), x = [alpha, theta - pi, alpha', theta']:"]
    for row in data["A"]:
        lines.append("  A  " + _vector(row))
    lines.append("  B  " + _vector(data["B"]))
    lines.append(f"  controllability rank {data['controllability_rank']}; open-loop poles "
                 f"{_pole_list(data['open_loop_poles'])}")
    for name, c in data["controllers"].items():
        lines.append("")
        lines.append(f"controller {name} (kind {c['kind']}, gain from {c['gain_source']})")
        lines.append(f"  M = diag{tuple(c['state_weights'])}, S = {c['input_weight']}")
        lines.append(f"  K Riccati   {_vector(c['riccati_gain'])}   (CARE residual {c['riccati_residual']:.1e})")
        lines.append(f"  K printed   {_vector(c['given_gain'])}")
        lines.append(f"  difference  {_vector(c['difference'])}  relative {_vector(c['relative_difference'])}")
        lines.append(f"  |k_alpha| = sqrt(q_alpha/rho) = {c['sqrt_q_alpha_over_rho']:.4g} for the Riccati gain")
        lines.append(f"  poles, Riccati K: {_pole_list(c['riccati_poles'])}")
        lines.append(f"  poles, printed K: {_pole_list(c['given_poles'])}")
        if "fractional_poles" in c:
            verdict = "stable" if c["fractional_stable"] else "UNSTABLE"
            lines.append(f"  linear loop with Oustaloup D^beta, D^gamma at (beta, gamma) = "
                         f"{tuple(round(o, 3) for o in c['fractional_orders'])}: {verdict}, "
                         f"max Re = {c['fractional_max_real']:.4g} 1/s")
        if "order_at" in c:
            lines.append(f"  adaptation with e in {c['error_unit']}: |beta|, |gamma| at |e| = " + ", ".join(
                f"{k}: {v[0]:.3g}, {v[1]:.3g}" for k, v in c["order_at"].items()))
        lines.append(f"  velocity estimator steady-state gain (k_angle, k_rate) = {_vector(c['estimator_gain'])}")
    lines.append("")
    lines.append("Oustaloup accuracy vs (jw)^r over [10 w_l, w_h / 10] (discrete, Tustin):")
    lines.append(f"  {'variant':<9} {'realisation':<11} " + " ".join(f"{r:>13g}" for r in ACCURACY_ORDERS))
    rows = data["oustaloup_accuracy"]
    for variant in ("seed", "standard"):
        for realisation in ("exact", "fixed-pole"):
            cells = [next(x for x in rows if x["variant"] == variant and x["realisation"] == realisation
                          and x["order"] == r) for r in ACCURACY_ORDERS]
            lines.append(f"  {variant:<9} {realisation:<11} " + " ".join(
                f"{x['magnitude_error_db']:5.3f}dB/{x['phase_error_deg']:4.1f}°" for x in cells))
    lines.append("  (exact: the variant's filter of that order; fixed-pole: the variable-order realisation, "
                 "poles of the pivot order 0)")
    return "\n".join(lines)
