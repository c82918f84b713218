"""``rtctl design --profile cp1h-cart``: seed 000's LQR-designed PID gains, recomputed and checked.

What the report does, step by step:

1. **Error model** (eqs. 24-29): the errors e_x = x_d - x, e_θ = θ_d - θ
   substituted into the linearisation (18)-(19), states
   ``[e_x, ė_x, ∫e_θ, e_θ, ė_θ]``, input V.  Table I's M, m, l come from the
   plant parameters.  The seed's motor constants γ1, γ2 are not in Table I;
   for the profile's velocity-following servo the drive force is
   ``F = G (V - ẋ)`` with the plant's velocity-loop gain ``G = (M + m_eff)/τ``,
   so V is the commanded cart speed (m/s), γ2 = G and γ1 = G + γ (cart
   friction).  Derived by substitution, ë_θ = a4 e_θ **+** a5 ė_x + a6 V;
   the seed prints -a5 in (25) and (29) (a sign slip, reported).
2. **Controllability**: the 5-state model has rank 4 for any parameters — the
   mode at s = 0 along b5·ė_x - b2·ė_θ + ... is uncontrollable (the seed's own
   desired polynomial (12) carries the factor s for that reason).  The
   Riccati equation is therefore solved on the controllable subspace
   (orthonormal basis of the controllability matrix) and K mapped back; the
   full 5-state solve of :func:`rtctl.synthesis.lqr.lqr` is reported beside it.
3. **Algebraic method** (eqs. 10-16, 30-33), solved numerically rather than
   from the garbled Maple expressions (13a-c): ζ and ωn from %OS and the
   settling time by (30)-(31); the closed-loop characteristic polynomial of
   A - BK matched to (12) coefficient by coefficient (4 equations, the s⁰
   one is identically 0); K = R⁻¹BᵀP (16) ties K to the P elements.  With
   the seed's chosen P elements fixed, K1, K4 and K5 are fixed and only K2 and
   K3 remain: 4 equations in 2 unknowns, solved in least squares (residual
   reported).  The exact solution keeps K1 (p12, p15) and solves K2..K5; p22,
   p24, p55 follow from (16) and q1..q5 from the diagonal ARE equations
   (15a-e).  The printed list "p12, p13, p15, p24, p25, p45, p55" is read
   as p12 = 0.2, p34 = 0.25 (printed p13, which appears in no equation, while
   q4 needs p34), p15 = 0.25, p24 = p25 = 0.25, p45 = 0.3, p55 = 0.25.
4. **Check**: the algebraic Q and r fed to the Riccati solver, K compared.
5. **PID gains** by eq. (35): Kp = K4, Ki = K3 = Kp/Ti, Kd = K5 = Kp·Td,
   converted to the PLC's counts through the program's scaling chain (PV
   counts per rad, MV counts -> Hz -> m/s) and to PID(190) words.
6. **The seed's own numbers** (ζ = 0.5, ωn = 4, K = [1,1,1,3,6],
   Kp = 3, Ti = 1, Td = 2) checked against its formulas, and K = [1,1,1,3,6]
   on the model as derived (+a5) and as printed (-a5 in eqs. 25/29).
7. **Gear inference**: which cart speed per PLC unit G (m/s per rad of PID
   output) lets each of Table II's sets stand, from the continuous loop
   (Ki = G Kp / Ti > g) and the sampled derivative (c Kd = c G Kp Td < 1 at a
   10 ms scan), and the travel per pulse that G needs.
8. **Two-loop design (the default flow, not in the seed)**: with the drive
   as a velocity source (V -> cart speed, τ = 5 ms) the cart acceleration
   a = dV/dt is the input of ẍ = a, θ̈ = ω0² θ - c a; an LQR on
   [x, ẋ, θ, θ̇] gives a = K [x, ẋ, θ, θ̇], integrated once
   V = K1 ∫x + K2 x + K3 ∫θ + K4 θ: a PI on θ (Kp = K4, Ti = K4/K3) plus a
   PI on x (Kp = K2, Ti = K2/K1), two PID(190) blocks summed, converted to
   words through the program's chain; the closed loop is checked on the
   plant's own linearisation with the drive lag.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rtctl.errors import DesignError
from rtctl.machines.cp1h_cart.design_loops import _c, _plc_params, gear_inference, plc_words, two_loop_design
from rtctl.machines.cp1h_cart.design_model import (
    DEFAULT_Q, DEFAULT_R, SEED_K, SEED_OVERSHOOT, SEED_P, SEED_PID, SEED_R, SEED_SETTLING, SEED_ZETA_WN, STATES,
    algebraic_method, angle_loop_pid, coefficients, error_model, overshoot_for, pid_from_k, riccati_controllable,
    settling_for, zeta_wn)
from rtctl.machines.cp1h_cart.plc_flow import region_words
from rtctl.profile.schema import Profile
from rtctl.synthesis.lqr import closed_loop_poles, controllability_rank, lqr


def report(profile: Profile) -> dict[str, Any]:
    """The whole design report as a JSON-able dict."""
    params = _plc_params(profile)
    a = coefficients(profile)
    A, B = error_model(a)
    Q, R = np.diag(DEFAULT_Q), np.array([[DEFAULT_R]])
    rank = controllability_rank(A, B)
    try:
        solved = lqr(A, B, Q, R, name="full 5-state LQR")
        full = {"K": solved.K.ravel().tolist(), "residual": solved.residual,
                "poles": [_c(z) for z in solved.poles], "error": None}
    except DesignError as exc:
        full = {"K": None, "residual": None, "poles": [], "error": str(exc)}
    sub = riccati_controllable(A, B, Q, R)
    zeta, wn = zeta_wn(SEED_OVERSHOOT, SEED_SETTLING)
    alg_formula = algebraic_method(A, B, SEED_R, zeta, wn, SEED_P)
    alg_seed = algebraic_method(A, B, SEED_R, *SEED_ZETA_WN, SEED_P)
    checks = {}
    for name, alg in (("formula", alg_formula), ("seed_zeta_wn", alg_seed)):
        q = alg["q"]
        entry: dict[str, Any] = {"q": q.tolist(), "q_nonnegative": bool(np.all(q >= 0))}
        try:
            back = riccati_controllable(A, B, np.diag(q), np.array([[SEED_R]]), name=f"Riccati check ({name}) on the controllable subspace")
            diff = float(np.max(np.abs(back["K"] - alg["K"])) / max(np.max(np.abs(alg["K"])), 1e-12))
            entry.update({"K_riccati": back["K"].tolist(), "relative_difference": diff, "same_K": diff < 1e-3,
                          "riccati_poles": [_c(z) for z in back["poles"]], "note": ""})
        except DesignError as exc:
            entry.update({"K_riccati": None, "same_K": False, "relative_difference": None, "note": str(exc)})
        checks[name] = entry
    seed_poles = closed_loop_poles(A, B, np.array([SEED_K]))
    A_printed = A.copy()
    A_printed[4, 1] = -A_printed[4, 1]  # -a5, as eqs. (25) and (29) print it
    seed_poles_printed = closed_loop_poles(A_printed, B, np.array([SEED_K]))
    seed_pid_only = closed_loop_poles(A, B, np.array([[0.0, 0.0, *SEED_K[2:]]]))
    b2, b5 = B[1, 0], B[4, 0]
    seed_p_K = [(b2 * SEED_P["p12"] + b5 * SEED_P["p15"]) / SEED_R,
                None, None,
                (b2 * SEED_P["p24"] + b5 * SEED_P["p45"]) / SEED_R,
                (b2 * SEED_P["p25"] + b5 * SEED_P["p55"]) / SEED_R]
    designs = {}
    for name, K in (("riccati", sub["K"]), ("algebraic", alg_formula["K"]), ("seed_K", np.array(SEED_K))):
        pid = pid_from_k(K)
        pid_only = closed_loop_poles(A, B, np.array([[0.0, 0.0, K[2], K[3], K[4]]]))
        designs[name] = {"K": [float(k) for k in K], "pid": pid, "plc": plc_words(pid, params, profile),
                         "pid_only_poles": [_c(z) for z in pid_only],
                         "pid_only_stable_except_zero": bool(np.sum(pid_only.real > 1e-9) == 0)}
    angle = angle_loop_pid(profile, *SEED_ZETA_WN)
    angle_K = np.array([0.0, 0.0, angle["Ki"], angle["Kp"], angle["Kd"]])
    angle_poles = closed_loop_poles(A, B, angle_K[None, :])
    designed = params
    designs["angle_loop"] = {"K": angle_K.tolist(), "pid": angle,
                             "plc": plc_words(angle, designed, profile),
                             "frequency_range": list(designed.inverted.frequency),
                             "pid_only_poles": [_c(z) for z in angle_poles],
                             "pid_only_stable_except_zero": bool(np.sum(angle_poles.real > 1e-9) == 0)}
    seed_kp, seed_ti, seed_td = SEED_PID
    seed_counts = region_words(params.inverted, params, "inverted")
    return {
        "profile": profile.name,
        "states": list(STATES),
        "coefficients": a,
        "A": A.tolist(), "B": B.ravel().tolist(),
        "controllability_rank": rank,
        "Q": list(DEFAULT_Q), "R": DEFAULT_R,
        "riccati_full": full,
        "riccati_controllable": {"K": sub["K"].tolist(), "residual": sub["residual"],
                                 "poles": [_c(z) for z in sub["poles"]]},
        "algebraic": {
            "overshoot_percent": SEED_OVERSHOOT, "settling_time": SEED_SETTLING, "r": SEED_R,
            "chosen_p": SEED_P,
            "formula": {"zeta": zeta, "wn": wn, "K": alg_formula["K"].tolist(),
                        "poles": [_c(z) for z in alg_formula["poles"]], "P": alg_formula["P"],
                        "K_as_printed": alg_formula["K_as_printed"].tolist(),
                        "K1_from_p": alg_formula["K1_from_p"], "K4_from_p": alg_formula["K4_from_p"],
                        "as_printed_mismatch": alg_formula["as_printed_mismatch"]},
            "seed_zeta_wn": {"zeta": SEED_ZETA_WN[0], "wn": SEED_ZETA_WN[1], "K": alg_seed["K"].tolist(),
                             "poles": [_c(z) for z in alg_seed["poles"]],
                             "K_as_printed": alg_seed["K_as_printed"].tolist(),
                             "K1_from_p": alg_seed["K1_from_p"], "K4_from_p": alg_seed["K4_from_p"],
                             "as_printed_mismatch": alg_seed["as_printed_mismatch"]},
        },
        "riccati_check": checks,
        "designs": designs,
        "gear": gear_inference(profile, params),
        "two_loop": two_loop_design(profile),
        "seed": {
            "zeta_wn_printed": list(SEED_ZETA_WN), "zeta_wn_by_formula": [zeta, wn],
            "overshoot_for_zeta_0.5": overshoot_for(SEED_ZETA_WN[0]),
            "settling_for_printed": settling_for(*SEED_ZETA_WN),
            "K_printed": list(SEED_K), "K_from_chosen_p": seed_p_K,
            "K_printed_poles": [_c(z) for z in seed_poles],
            "K_printed_stable_except_zero": bool(np.sum(seed_poles.real > 1e-9) == 0),
            "K_printed_poles_minus_a5": [_c(z) for z in seed_poles_printed],
            "K_printed_stable_on_printed_model": bool(np.sum(seed_poles_printed.real > 1e-9) == 0),
            "pid_only_poles": [_c(z) for z in seed_pid_only],
            "pid_printed": {"Kp": seed_kp, "Ti": seed_ti, "Td": seed_td},
            "pid_from_K_by_eq35": {"Kp": SEED_K[3], "Ti": SEED_K[3] / SEED_K[2], "Td": SEED_K[4] / SEED_K[3]},
            "pid_printed_as_K": {"Ki": seed_kp / seed_ti, "Kd": seed_kp * seed_td},
            "profile_inverted_words": {"proportional_band": seed_counts.proportional_band,
                                       "integral_constant": seed_counts.integral_constant,
                                       "derivative_constant": seed_counts.derivative_constant},
        },
    }


def _vec(v, digits: int = 4) -> str:
    return "[" + ", ".join("-" if x is None else f"{x:.{digits}g}" for x in v) + "]"


def _poles(p) -> str:
    return ", ".join(f"{re:.3g}{im:+.3g}j" if abs(im) > 1e-9 else f"{re:.3g}" for re, im in p)


def format_report(d: dict[str, Any]) -> str:
    """The report as printed by ``rtctl design``."""
    a = d["coefficients"]
    alg = d["algebraic"]
    s = d["seed"]
    lines = [
        f"Seed 000 LQR/PID design for profile {d['profile']}",
        "",
        "Error model, eqs. (24)-(29): x = [e_x, de_x, int e_theta, e_theta, de_theta], u = V (cart speed command, m/s)",
        f"  M = {a['M']:g} kg, m = {a['m']:g} kg, l = {a['l']:g} m (Table I), gamma1 = {a['gamma1']:.4g}, "
        f"gamma2 = {a['gamma2']:.4g} N s/m (drive velocity loop)",
        "  a1..a6 = " + _vec([a[f'a{i}'] for i in range(1, 7)]),
        "  ddot e_theta = a4 e_theta + a5 de_x + a6 V  (derived; the seed prints -a5 in (25) and (29))",
        f"  controllability rank {d['controllability_rank']} of 5: one mode at s = 0 is uncontrollable for any "
        "parameters (hence the factor s in (12))",
        "",
        f"Riccati, Q = diag{_vec(d['Q'])}, R = {d['R']:g}:",
        f"  controllable subspace: K = {_vec(d['riccati_controllable']['K'])}  (residual "
        f"{d['riccati_controllable']['residual']:.1e})",
        f"    poles {_poles(d['riccati_controllable']['poles'])}",
        ("  full 5-state solve:    " + (f"K = {_vec(d['riccati_full']['K'])}  (residual "
                                        f"{d['riccati_full']['residual']:.1e})" if d["riccati_full"]["K"]
                                        else f"fails: {d['riccati_full']['error']}")),
        "",
        f"Algebraic method (eqs. 10-16), %OS = {alg['overshoot_percent']:g}, T = {alg['settling_time']:g} s, "
        f"r = {alg['r']:g}, chosen p = " + ", ".join(f"{k} {v:g}" for k, v in alg["chosen_p"].items()),
    ]
    for key, label in (("formula", "zeta, wn by eqs. (30)-(31)"), ("seed_zeta_wn", "zeta, wn as printed (32)")):
        e = alg[key]
        c = d["riccati_check"][key]
        lines += [
            f"  {label}: zeta = {e['zeta']:.4g}, wn = {e['wn']:.4g} rad/s",
            f"    K placing the poles exactly (unique up to the uncontrollable direction; K ⊥ w) = {_vec(e['K'])}",
            f"    poles {_poles(e['poles'])}",
            f"    the poles force K1, K4; the chosen p's give K1 = {e['K1_from_p']:.4g}, K4 = {e['K4_from_p']:.4g}",
            f"    with p12, p15, p24, p45, p25, p55 fixed as printed: best K = {_vec(e['K_as_printed'])}, "
            f"coefficient mismatch {100 * e['as_printed_mismatch']:.3g} %",
            f"    q1..q5 from the diagonal ARE (15a-e) = {_vec(c['q'])}",
        ]
        if not c["q_nonnegative"]:
            lines.append("    Q has negative entries: indefinite, so it is no LQR weight at all")
        if c["K_riccati"] is not None:
            lines.append(f"    Riccati with that Q, r: K = {_vec(c['K_riccati'])} -> "
                         f"{'same K' if c['same_K'] else 'NOT the same K'} (max rel. diff "
                         f"{c['relative_difference']:.3g})")
        else:
            lines.append(f"    Riccati check impossible: {c['note']}")
    lines += ["", "PID gains by eq. (35) (Kp = K4, Ki = K3 = Kp/Ti, Kd = K5 = Kp Td), PID-only loop (K1 = K2 = 0):"]
    for name, e in d["designs"].items():
        pid, plc = e["pid"], e["plc"]
        if name == "angle_loop":
            lines.append(f"  angle loop (not in the seed): PID on the angle alone placed at zeta = {pid['zeta']:g}, "
                         f"wn = {pid['wn']:g} on the plant (c = m l / J = {pid['c']:.4g} 1/m, "
                         f"w0 = {pid['w0']:.4g} rad/s), pulses {e['frequency_range'][0]:g}-"
                         f"{e['frequency_range'][1]:g} Hz:")
        words = plc.get("words")
        lines.append(f"  {name:<10} K = {_vec(e['K'])}: Kp = {pid['Kp']:.4g} m/s/rad, Ti = {pid['Ti']:.4g} s, "
                     f"Td = {pid['Td']:.4g} s; PID-only loop "
                     f"{'stable (besides s = 0)' if e['pid_only_stable_except_zero'] else 'UNSTABLE'}")
        if "Kp_counts" in plc:
            lines.append(f"             PLC Kp = {plc['Kp_counts']:.4g} counts/count "
                         f"({plc['pv_counts_per_rad']:.4g} PV counts/rad, "
                         f"{plc['speed_per_mv_count'] * 1e3:.4g} mm/s per MV count) -> "
                         + (f"P = {words['proportional_band']}, Tik = {words['integral_constant']}, "
                            f"Tdk = {words['derivative_constant']}" if words else plc["error"]))
    lines += [
        "",
        "The seed's own numbers against its formulas:",
        f"  (30)-(31) with %OS = 90, T = 3 s give zeta = {s['zeta_wn_by_formula'][0]:.4f}, "
        f"wn = {s['zeta_wn_by_formula'][1]:.3f} rad/s; the seed prints zeta = 0.5, wn = 4  -> DISAGREE",
        f"  zeta = 0.5 is %OS = {s['overshoot_for_zeta_0.5']:.1f} %; zeta = 0.5, wn = 4 settle in "
        f"T = {s['settling_for_printed']:.3f} s by (31)",
        f"  K from the chosen p's by (16): K1 = {s['K_from_chosen_p'][0]:.4g}, K4 = {s['K_from_chosen_p'][3]:.4g}, "
        f"K5 = {s['K_from_chosen_p'][4]:.4g}; printed K = {_vec(s['K_printed'])}  -> DISAGREE",
        f"  printed K on this model (+a5, as derived): poles {_poles(s['K_printed_poles'])} -> "
        f"{'stable' if s['K_printed_stable_except_zero'] else 'UNSTABLE'}",
        f"  printed K on the model as printed (-a5 in 25/29): poles {_poles(s['K_printed_poles_minus_a5'])} -> "
        f"{'stable' if s['K_printed_stable_on_printed_model'] else 'UNSTABLE'}",
        f"  eq. (35) on K = [1,1,1,3,6]: Kp = {s['pid_from_K_by_eq35']['Kp']:g}, Ti = Kp/Ki = "
        f"{s['pid_from_K_by_eq35']['Ti']:g} s, Td = Kd/Kp = {s['pid_from_K_by_eq35']['Td']:g} s; printed (36) "
        "Kp = 3, Ti = 1, Td = 2  -> Td agrees, Ti DISAGREES",
        f"  printed Kp = 3, Ti = 1, Td = 2 mean Ki = {s['pid_printed_as_K']['Ki']:g}, "
        f"Kd = {s['pid_printed_as_K']['Kd']:g}, not K3 = 1, K5 = 6",
        f"  the profile's inverted-region words for (36): P = {s['profile_inverted_words']['proportional_band']}, "
        f"Tik = {s['profile_inverted_words']['integral_constant']}, "
        f"Tdk = {s['profile_inverted_words']['derivative_constant']}",
    ]
    lines += _format_gear(d["gear"]) + _format_two_loop(d["two_loop"])
    return "\n".join(lines)


def _format_gear(gear: dict[str, Any]) -> list[str]:
    lines = ["", "Gear inference: cart speed per PLC unit G (m/s per rad of PID output) each Table II set needs",
             f"  G = {gear['hz_per_rad']:.0f} Hz/rad (12-bit PV, 0-7,500 Hz over half the MV) x travel per pulse; "
             f"now {gear['G']:.4g} m/s/rad ({gear['per_pulse'] * 1e6:.4g} um/pulse)" if gear["G"] is not None else "",
             f"  stands if Ki = G Kp/Ti > g = {gear['g']:.3g} and the 10 ms sampled derivative c G Kp Td < 1 "
             f"(c = {gear['c']:.3g} 1/m)"]
    for name, e in gear["sets"].items():
        lines.append(f"  {name:<8} G > {e['G_min']:.3g} ({e['per_pulse_min'] * 1e3:.3g} mm/pulse) and "
                     f"G < {e['G_max']:.3g} ({e['per_pulse_max'] * 1e3:.3g} mm/pulse) -> "
                     + ("possible" if e["possible"] else "IMPOSSIBLE at any gear"))
    low, high = gear["ranking_window"]
    lines.append(f"  Ki alone: {{3,1,2}} the only stable set for {low:.3g} < G < {high:.3g} m/s/rad "
                 "(the seed's ranking), but its derivative bound excludes that window")
    return lines


def _format_two_loop(d: dict[str, Any]) -> list[str]:
    lines = ["", "Two-loop design (the default flow, not in the seed): LQR for the cart acceleration a on "
             "[x, dx, theta, dtheta], integrated once",
             f"  Q = diag{_vec(d['Q'])}, R = {d['R']:g}: a = K x, K = {_vec(d['K'])}, poles {_poles(d['poles'])}",
             f"  V = K1 int x + K2 x + K3 int theta + K4 theta: angle PI Kp = {d['angle']['Kp']:.4g} m/s/rad, "
             f"Ti = {d['angle']['Ti']:.4g} s; cart PI Kp = {d['cart']['Kp']:.4g} 1/s, Ti = {d['cart']['Ti']:.4g} s"]
    if "speed_per_mv_count" in d:
        lines.append(f"  chain: {d['speed_per_mv_count'] * 1e6:.4g} um/s per MV count of a block (16-bit PID(190), "
                     f"50 % offset, block_span {d['block_span']:g}, summed MVs)")
        for loop in ("angle", "cart"):
            e = d[loop]
            words = e.get("words")
            lines.append(f"  {loop:<5} PID(190): Kp = {e['Kp_counts']:.4g} counts/count -> "
                         + (f"P = {words['proportional_band']}, Tik = {words['integral_constant']}, "
                            f"Tdk = {words['derivative_constant']}" if words else e["error"])
                         + f"  (profile: Kp = {e['profile']['Kp_counts']:g}, Ti = {e['profile']['Ti']:g} s)")
        disc = d["discrete"]
        lines.append(f"  on the plant's linearisation with the drive lag, sampled at 10 ms: spectral radius "
                     f"{disc['spectral_radius']:.4f} -> {'stable' if disc['stable'] else 'UNSTABLE'}")
    return lines
