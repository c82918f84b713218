"""Seed 001's LQR with a pre-compensator for the cart reference (eqs. 16-20).

``u = N̄ r_x - K x`` with ``x = [cart_position, pendulum_angle, cart_velocity,
pendulum_rate]`` (θ = 0 upright) and ``u`` the motor voltage.  ``K`` solves the
continuous algebraic Riccati equation for the profile's ``Q`` (diagonal,
``state_weights``) and ``R`` (``input_weight``) on the plant's linear model
(``linear_model()`` of the profile's plant, the voltage input); ``N̄`` is the
pre-compensator ``-1 / (C (A - B K)^-1 B)`` with ``C`` selecting the cart
position, so the linear closed loop settles at ``x = r_x``.

The seed prints ``K = [-31.6228, 113.3629, -240.1784, 33.5693]``, ``N̄ =
-31.6228`` but not its ``Q`` and ``R`` (eq. 15 is missing).  ``K_1 = -√1000``
says ``Q_11 / R = 1000``; the profile keeps that ratio (see docs/seed001.md).
A fixed ``gain`` may be given instead of the weights (to run the seed's K);
a gain that does not stabilise the linear model is refused unless
``require_stable`` is false.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rtctl.control.cart_reference import CartReferenceProgram
from rtctl.errors import ConfigError
from rtctl.image import ProcessImage
from rtctl.profile.fields import option, quantity

#: process-image inputs the cart controllers read, in state order
STATE_CHANNELS = ("cart_position", "pendulum_angle", "cart_velocity", "pendulum_rate")


@dataclass(frozen=True)
class Params:
    cart_reference: float = quantity("m", 0.5, doc="cart position reference r_x")
    state_weights: tuple[float, float, float, float] = quantity(
        "1", (1000.0, 1000.0, 0.0, 0.0),
        doc="diagonal of Q for (x [1/m^2], θ [1/rad^2], ẋ [s^2/m^2], θ̇ [s^2/rad^2])")
    input_weight: float = quantity("1", 1.0, minimum=0.0, exclusive_minimum=True, doc="R, 1/V^2")
    gain: tuple[float, float, float, float] | None = quantity(
        "1", None, doc="fixed K (V per SI state unit) instead of the Riccati design")
    require_stable: bool = option(True, doc="refuse a gain whose linear closed loop is unstable")
    states: tuple[str, str, str, str] = option(STATE_CHANNELS, doc="input channels of x, θ, ẋ, θ̇")
    output: str = option("voltage", doc="output channel of the motor voltage")


def plant_linear_model(profile) -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` of the profile's plant about upright at rest, for the voltage input."""
    from rtctl.plant import build

    plant = build(profile)
    if not hasattr(plant, "linear_model"):
        raise ConfigError(f"plant.model: {profile.plant.model!r} has no linear_model(); "
                          f"the seed 001 controllers need one")
    A, B = plant.linear_model()
    return np.asarray(A, dtype=float), np.asarray(B, dtype=float).reshape(-1, 1)


def precompensator(A: np.ndarray, B: np.ndarray, K: np.ndarray) -> float:
    """``N̄ = -1 / (C (A - B K)^-1 B)`` for the cart position, ``C = [1, 0, 0, 0]``."""
    C = np.zeros((1, A.shape[0]))
    C[0, 0] = 1.0
    dc_gain = float((C @ np.linalg.solve(A - B @ K, B))[0, 0])
    return -1.0 / dc_gain


def check_stable(name: str, A: np.ndarray, B: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Closed-loop poles of ``A - B K``; ConfigError naming them if any is in the right half-plane."""
    poles = np.sort_complex(np.linalg.eigvals(A - B @ K))   # LAPACK's order differs by platform
    if np.any(poles.real >= 0.0):
        raise ConfigError(f"{name}: gain {np.round(K.ravel(), 4).tolist()} does not stabilise the plant's "
                          f"linear model; closed-loop poles {np.round(poles, 3).tolist()} "
                          f"(set require_stable: false to run it anyway)")
    return poles


def design(params: Params, A: np.ndarray, B: np.ndarray, name: str = "cart-lqr") -> tuple[np.ndarray, float, np.ndarray]:
    """``(K, N̄, closed-loop poles)`` for ``params`` on the linear model ``(A, B)``."""
    from rtctl.design.lqr import closed_loop_poles, controllability_rank, lqr

    if controllability_rank(A, B) < A.shape[0]:
        raise ConfigError(f"{name}: the plant's linear model is not controllable (rank "
                          f"{controllability_rank(A, B)} < {A.shape[0]})")
    if params.gain is not None:
        K = np.asarray(params.gain, dtype=float).reshape(1, -1)
    else:
        if any(w < 0.0 for w in params.state_weights):
            raise ConfigError(f"{name}: state_weights must be >= 0, got {list(params.state_weights)}")
        K = lqr(A, B, np.diag(params.state_weights), np.array([[params.input_weight]]), name=name).K
    poles = closed_loop_poles(A, B, K)
    if params.require_stable:
        check_stable(name, A, B, K)
    return K, precompensator(A, B, K), poles


class CartLqr(CartReferenceProgram):
    """``u = N̄ r_x - K x`` on four plain floats."""

    kind = "cart-lqr"
    summary = "LQR with pre-compensator for the cart reference (seed 001)"
    trace_names = ("voltage_command",)

    def __init__(self, gain, precompensation: float, reference: float,
                 states=STATE_CHANNELS, output: str = "voltage", poles=()) -> None:
        super().__init__()
        self.k_position, self.k_angle, self.k_velocity, self.k_rate = (float(k) for k in np.ravel(gain))
        self.precompensation = float(precompensation)
        self.cart_reference = float(reference)
        self.poles = tuple(complex(p) for p in poles)
        self.state_channels = tuple(states)
        self.output_channel = output

    def scan(self, t: float, dt: float, image: ProcessImage) -> str | None:
        inputs = image.inputs
        i0, i1, i2, i3 = self._i
        u = (self.precompensation * self.cart_reference
             - self.k_position * inputs[i0] - self.k_angle * inputs[i1]
             - self.k_velocity * inputs[i2] - self.k_rate * inputs[i3])
        image.outputs[self._out] = u
        self.trace[0] = u
        return None


def make(params: Params, profile) -> CartLqr:
    """Design on the profile's plant and build the program (before the loop)."""
    A, B = plant_linear_model(profile)
    return build(params, A, B)


def build(params: Params, A: np.ndarray, B: np.ndarray) -> CartLqr:
    """The program for ``params`` designed on the linear model ``(A, B)``."""
    K, nbar, poles = design(params, A, B)
    return CartLqr(K, nbar, params.cart_reference, params.states, params.output, poles)
