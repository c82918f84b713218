"""``rtctl design --profile gobilda-cart``: seed 001's model and the design of its three controllers.

Reports the plant's linear model (eq. 13) and its controllability, whether the
seed's printed gains (K_LQR of eq. 19, the PD gains of eq. 22 in both readings
of eq. 21) stabilise it, and what the profile's controllers come out as: the
LQR gain and pre-compensator, the PD loops' equivalent state feedback, the
MPC's prestabilising gain and QP size.
"""

from __future__ import annotations

import numpy as np

from rtctl.control import cart_lqr, mpc, pd
from rtctl.synthesis.lqr import closed_loop_poles, controllability_rank

#: seed 001 eq. (19) and eq. (22)
SEED_GAIN = (-31.6228, 113.3629, -240.1784, 33.5693)
SEED_PD = dict(cart_proportional_gain=-50.0, cart_derivative_gain=-400.0,
               angle_proportional_gain=150.0, angle_derivative_gain=100.0)


def _poles(A, B, K) -> list[complex]:
    return [complex(p) for p in closed_loop_poles(A, B, K)]


def _entry(poles: list[complex]) -> dict:
    return {"poles": [[p.real, p.imag] for p in poles], "stable": all(p.real < 0 for p in poles)}


def report(profile) -> dict:
    A, B = cart_lqr.plant_linear_model(profile)
    K_seed = np.array([SEED_GAIN])
    out = {
        "A": A.tolist(), "B": B.ravel().tolist(),
        "controllability_rank": controllability_rank(A, B),
        "open_loop_poles": [[p.real, p.imag] for p in np.sort_complex(np.linalg.eigvals(A))],
        "seed_gain": {"K": list(SEED_GAIN), "u = -K x": _entry(_poles(A, B, K_seed)),
                      "u = +K x": _entry(_poles(A, B, -K_seed))},
        "seed_pd": {},
        "controllers": {},
    }
    for reading in ("reference-minus-measured", "measured-minus-reference"):
        K = pd.equivalent_gain(pd.Params(**SEED_PD, error=reading))
        out["seed_pd"][reading] = {"K": K.ravel().tolist(), **_entry(_poles(A, B, K))}
    for name, config in profile.controllers.items():
        if config.kind == "cart-lqr":
            K, nbar, poles = cart_lqr.design(config.params, A, B)
            out["controllers"][name] = {"kind": config.kind, "K": K.ravel().tolist(), "N_bar": nbar,
                                        **_entry(list(poles))}
        elif config.kind == "dual-pd":
            K = pd.equivalent_gain(config.params)
            out["controllers"][name] = {"kind": config.kind, "K": K.ravel().tolist(),
                                        **_entry(_poles(A, B, K))}
        elif config.kind == "mpc":
            plan = mpc.design(config.params, A, B, profile.scan.period)
            out["controllers"][name] = {
                "kind": config.kind, "K": plan.gain.ravel().tolist(),
                "discrete_poles_abs_max": float(np.max(np.abs(plan.closed_loop_poles))),
                "continuous_equivalent_poles": [[p.real, p.imag] for p in
                                                np.log(plan.closed_loop_poles.astype(complex))
                                                / config.params.sampling_period],
                "constraint_rows": plan.rows, "variables": int(plan.hessian_diagonal.size),
                "input_constraint_steps": plan.input_steps.tolist(),
                "angle_constraint_steps": plan.angle_steps.tolist(),
                "estimated_solve_time_s": plan.estimated_solve_time,
            }
    return out


def _fmt_poles(poles) -> str:
    return ", ".join(f"{re:.3g}{im:+.3g}j" if abs(im) > 1e-12 else f"{re:.4g}" for re, im in poles)


def _fmt_k(K) -> str:
    return "[" + ", ".join(f"{k:.4f}" for k in K) + "]"


def format_report(data: dict) -> str:
    lines = ["Seed 001 on the derived motor-cart model (eqs. 7-8 with 30-31), x = [x, θ, ẋ, θ̇], u = V",
             f"  A = {np.round(np.array(data['A']), 5).tolist()}",
             f"  B = {np.round(np.array(data['B']), 5).tolist()}",
             f"  controllability rank {data['controllability_rank']} of 4; open-loop poles "
             f"{_fmt_poles(data['open_loop_poles'])}",
             f"Seed K_LQR {_fmt_k(data['seed_gain']['K'])} (eq. 19):"]
    for law in ("u = -K x", "u = +K x"):
        entry = data["seed_gain"][law]
        lines.append(f"  {law}: {'stable' if entry['stable'] else 'UNSTABLE'}; poles {_fmt_poles(entry['poles'])}")
    lines.append("Seed PD gains Kp1, Kd1, Kp2, Kd2 = -50, -400, 150, 100 (eq. 22):")
    for reading, entry in data["seed_pd"].items():
        lines.append(f"  e = {'r - x' if reading.startswith('reference') else 'x - r'}: "
                     f"{'stable' if entry['stable'] else 'UNSTABLE'}; poles {_fmt_poles(entry['poles'])}")
    lines.append("Profile controllers:")
    for name, entry in data["controllers"].items():
        head = f"  {name} ({entry['kind']}): K = {_fmt_k(entry['K'])}"
        if entry["kind"] == "cart-lqr":
            lines.append(f"{head}, N̄ = {entry['N_bar']:.4f}; poles {_fmt_poles(entry['poles'])}")
        elif entry["kind"] == "dual-pd":
            lines.append(f"{head} (u = -K x + K_1 r); poles {_fmt_poles(entry['poles'])}")
        else:
            lines.append(f"{head} (prestabilising, discrete LQR of the MPC cost); continuous-equivalent poles "
                         f"{_fmt_poles(entry['continuous_equivalent_poles'])}")
            lines.append(f"      QP {entry['constraint_rows']} rows x {entry['variables']} variables, "
                         f"estimated worst case {entry['estimated_solve_time_s'] * 1e6:.0f} us per scan")
    return "\n".join(lines)
