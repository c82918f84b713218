"""Seed 000's error model and the algebraic method, numerically (sections 1-4 and 6 of :mod:`.design`).

The error model (eqs. 24-29) on ``[e_x, ė_x, ∫e_θ, e_θ, ė_θ]`` with the
velocity-following servo's drive force, the ζ, ωn of eqs. (30)-(31), the
characteristic polynomial matched to (12), the Riccati equation on the
controllable subspace, the P and Q of the algebraic method (eqs. 10-16,
33) and eq. (35)'s PID gains.  See :mod:`rtctl.machines.cp1h_cart.design`
for the readings of the seed this implements.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import scipy.linalg

from rtctl.plant import build
from rtctl.profile.schema import Profile
from rtctl.synthesis.checks import check_placement
from rtctl.synthesis.lqr import closed_loop_poles, lqr

STATES = ("e_x", "de_x", "int_e_theta", "e_theta", "de_theta")
#: seed 000 eq. (33), as read (see the module docstring)
SEED_P = {"p12": 0.2, "p15": 0.25, "p24": 0.25, "p25": 0.25, "p34": 0.25, "p45": 0.3, "p55": 0.25}
SEED_R = 0.1
SEED_OVERSHOOT = 90.0
SEED_SETTLING = 3.0
SEED_ZETA_WN = (0.5, 4.0)
SEED_K = (1.0, 1.0, 1.0, 3.0, 6.0)
SEED_PID = (3.0, 1.0, 2.0)
#: default weights for the plain Riccati design
DEFAULT_Q = (1.0, 1.0, 100.0, 100.0, 1.0)
DEFAULT_R = 1.0
#: the profile's working flow (angle + cart PID(190) summed) and its LQR weights
TWO_LOOP_CONTROLLER = "plc-flow"
TWO_LOOP_Q = (30.0, 30.0, 1.0, 0.01)
TWO_LOOP_R = 1.0
#: seed 000 eqs. (36)-(37): {Kp, Ti, Td} of Table II
TABLE_II = ((1.0, 1.0, 1.0), (1.0, 1.0, 2.0), (1.0, 2.0, 1.0), (2.0, 1.0, 2.0), (3.0, 1.0, 2.0))


# -- the model --------------------------------------------------------------------
def coefficients(profile: Profile) -> dict[str, float]:
    """a1..a6 of eq. (26) and the physical figures behind them (SI)."""
    plant = build(profile)
    p = profile.plant.params
    M, m, l, g = p.cart_mass, p.pendulum_mass, p.pendulum_length, p.gravity
    drive = float(getattr(plant, "drive_gain", 0.0))
    gamma2 = drive
    gamma1 = drive + float(getattr(p, "cart_friction", 0.0))
    return {"M": M, "m": m, "l": l, "g": g, "gamma1": gamma1, "gamma2": gamma2,
            "a1": m * g / M, "a2": gamma1 / M, "a3": gamma2 / M,
            "a4": (M + m) * g / (M * l), "a5": gamma1 / (M * l), "a6": gamma2 / (M * l)}


def error_model(a: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """A_e (5x5), B_e (5x1) for x = [e_x, ė_x, ∫e_θ, e_θ, ė_θ], u = V (eqs. 24-29, a5 sign as derived)."""
    A = np.array([[0.0, 1.0, 0.0, 0.0, 0.0],
                  [0.0, -a["a2"], 0.0, -a["a1"], 0.0],
                  [0.0, 0.0, 0.0, 1.0, 0.0],
                  [0.0, 0.0, 0.0, 0.0, 1.0],
                  [0.0, a["a5"], 0.0, a["a4"], 0.0]])
    B = np.array([[0.0], [-a["a3"]], [0.0], [0.0], [a["a6"]]])
    return A, B


def zeta_wn(overshoot: float, settling: float) -> tuple[float, float]:
    """Eqs. (30)-(31): ζ from %OS, ωn from the 2 % settling time T (s)."""
    ln = math.log(overshoot / 100.0)
    zeta = -ln / math.sqrt(math.pi ** 2 + ln ** 2)
    wn = -math.log(0.02 * math.sqrt(1.0 - zeta ** 2)) / (zeta * settling)
    return zeta, wn


def desired_polynomial(zeta: float, wn: float) -> np.ndarray:
    """Eq. (12): s (s + ζωn)² (s² + 2ζωn s + ωn²), coefficients highest power first."""
    a = zeta * wn
    return np.polymul(np.polymul([1.0, 0.0], [1.0, 2 * a, a * a]), [1.0, 2 * a, wn * wn])


def settling_for(zeta: float, wn: float) -> float:
    """Eq. (31) solved for T."""
    return -math.log(0.02 * math.sqrt(1.0 - zeta ** 2)) / (zeta * wn)


def overshoot_for(zeta: float) -> float:
    """Eq. (30) solved for %OS."""
    return 100.0 * math.exp(-zeta * math.pi / math.sqrt(1.0 - zeta ** 2))


def _charpoly_affine(A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """c(K) = c0 + J K for the coefficients s^4..s^0 of det(sI - A + BK) (affine for one input)."""
    n = A.shape[0]
    c0 = np.poly(A)[1:]
    J = np.zeros((n, n))
    for j in range(n):
        K = np.zeros((1, n))
        K[0, j] = 1.0
        J[:, j] = np.poly(A - B @ K)[1:] - c0
    return c0, J


def uncontrollable_direction(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Unit w with wᵀA = 0 and wᵀB = 0 (the uncontrollable mode at s = 0); zeros if there is none."""
    null = scipy.linalg.null_space(np.hstack([A, B]).T)
    return null[:, 0] if null.shape[1] else np.zeros(A.shape[0])


def riccati_controllable(A, B, Q, R, name: str = "LQR on the controllable subspace") -> dict[str, Any]:
    """LQR on the controllable subspace {x: wᵀx = 0} (A-invariant, contains B), K mapped back (K ⊥ w)."""
    w = uncontrollable_direction(A, B)
    T = scipy.linalg.null_space(w[None, :]) if np.any(w) else np.eye(A.shape[0])
    design = lqr(T.T @ A @ T, T.T @ B, T.T @ np.asarray(Q, float) @ T, R, name=name)
    K = design.K @ T.T
    return {"K": K.ravel(), "poles": closed_loop_poles(A, B, K), "residual": design.residual,
            "w": w}


def algebraic_method(A, B, r: float, zeta: float, wn: float, chosen: dict[str, float]) -> dict[str, Any]:
    """Seed 000 section II-B solved numerically (see the module docstring)."""
    b2, b5 = B[1, 0], B[4, 0]
    c0, J = _charpoly_affine(A, B)
    target = desired_polynomial(zeta, wn)[1:]
    K1 = (b2 * chosen["p12"] + b5 * chosen["p15"]) / r
    K4_fixed = (b2 * chosen["p24"] + b5 * chosen["p45"]) / r
    K5_fixed = (b2 * chosen["p25"] + b5 * chosen["p55"]) / r
    # (a) as printed: K1, K4, K5 fixed by the chosen p's; K2, K3 free -> least squares on s^4..s^1
    rhs = target[:4] - c0[:4] - J[:4, 0] * K1 - J[:4, 3] * K4_fixed - J[:4, 4] * K5_fixed
    sol, *_ = np.linalg.lstsq(J[:4][:, [1, 2]], rhs, rcond=None)
    K_printed = np.array([K1, sol[0], sol[1], K4_fixed, K5_fixed])
    mismatch = (np.poly(A - B @ K_printed[None, :])[1:] - target)[:4]   # s^0 is 0 on both sides
    # (b) exact: the 4 coefficient equations fix K up to the uncontrollable direction w; take K ⊥ w
    K, *_ = np.linalg.lstsq(J[:4], target[:4] - c0[:4], rcond=None)
    check_placement(f"algebraic method (eq. 12, zeta = {zeta:.4g}, wn = {wn:.4g} rad/s)", A, B, K[None, :], target)
    p = dict(chosen)
    p["p12"] = (r * K[0] - b5 * p["p15"]) / b2
    p["p22"] = (r * K[1] - b5 * p["p25"]) / b2
    p["p23"] = r * K[2] / b2  # with p35 = 0: only b2 p23 + b5 p35 = r K3 matters
    p["p35"] = 0.0
    p["p24"] = (r * K[3] - b5 * p["p45"]) / b2
    p["p55"] = (r * K[4] - b2 * p["p25"]) / b5
    q = diagonal_are_q(A, B, r, assemble_p(p))  # eqs. (15a)-(15e)
    return {"zeta": zeta, "wn": wn, "target": target, "K": K, "poles": closed_loop_poles(A, B, K[None, :]),
            "P": p, "q": np.array(q), "K_as_printed": K_printed, "K1_from_p": K1, "K4_from_p": K4_fixed,
            "as_printed_mismatch": float(np.max(np.abs(mismatch) / np.abs(target[:4])))}


def assemble_p(p: dict[str, float]) -> np.ndarray:
    """Symmetric 5x5 P from named elements ``pij`` (1-based); the rest 0 (they enter no diagonal equation used)."""
    P = np.zeros((5, 5))
    for key, value in p.items():
        i, j = int(key[1]) - 1, int(key[2]) - 1
        P[i, j] = P[j, i] = value
    return P


def diagonal_are_q(A: np.ndarray, B: np.ndarray, r: float, P: np.ndarray) -> np.ndarray:
    """q_i from the diagonal of AᵀP + PA - PBr⁻¹BᵀP + Q = 0: eqs. (15a)-(15e) for the structure (5a)."""
    PB = (P @ B).ravel()
    return -np.diag(A.T @ P + P @ A) + PB * PB / r


def angle_loop_pid(profile: Profile, zeta: float, wn: float) -> dict[str, float]:
    """PID on the angle alone (what the PLC runs, no cart feedback), poles placed at ζ, ωn; Td = 0.

    On the plant linearised about upright with the cart following V,
    J θ̈ = m g l θ - m l V̇, a PID V = Kp θ + Ki ∫θ (+ Kd θ̇) closes
    (1 + c Kd) s² + c Kp s + (c Ki - ω0²) = 0 with c = m l / J, ω0² = m g l / J.
    Not in the seed: the seed's K drops K1, K2 and that loop is unstable here.
    """
    p = profile.plant.params
    l = getattr(p, "pendulum_com_distance", p.pendulum_length)
    inertia = getattr(p, "pendulum_inertia", 0.0)
    J = inertia + p.pendulum_mass * l * l
    c = p.pendulum_mass * l / J
    w0sq = p.pendulum_mass * p.gravity * l / J
    ki = (w0sq + wn * wn) / c
    kp = 2.0 * zeta * wn / c
    return {"Kp": kp, "Ki": ki, "Kd": 0.0, "Ti": kp / ki, "Td": 0.0, "c": c, "w0": math.sqrt(w0sq),
            "zeta": zeta, "wn": wn}


def pid_from_k(K: np.ndarray) -> dict[str, float]:
    """Eq. (35): Kp = K4, Ki = K3 = Kp/Ti, Kd = K5 = Kp·Td (SI: m/s per rad, per rad·s, per rad/s)."""
    kp, ki, kd = float(K[3]), float(K[2]), float(K[4])
    return {"Kp": kp, "Ki": ki, "Kd": kd, "Ti": kp / ki if ki else math.inf, "Td": kd / kp if kp else 0.0}
