"""Kind ``state-feedback``: an LQR stand-in, u = -K (x - x_ref), velocities by filtered derivative.

The stand-in program each profile can run before its seed's own controller
is selected.  Design (before the loop): the plant model's ``linear_model()``
about upright and the profile's Q, R give K by the continuous Riccati equation
(or K is given).  Scan: the measured positions, their filtered derivatives
(first-order low-pass of the backward difference, bandwidth
``velocity_filter``), the state error, the gain, and the actuation:
``signed`` writes u to one channel; ``pulse-direction`` writes |u| and a
direction bit (1 = negative) to two channels, for a pulse-train drive.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal

import numpy as np

from rtctl.plant import build
from rtctl.control.program import Program
from rtctl.errors import ConfigError
from rtctl.image import ProcessImage
from rtctl.profile.fields import number, option, quantity
from rtctl.profile.record import record
from rtctl.profile.schema import Profile

FELL = "pendulum fell: angle error beyond fall_angle"
TWO_PI = 2.0 * math.pi


@record(kw_only=True)
class Params:
    positions: tuple[str, ...] = option(doc="input channels forming the position part of x, in the plant's state order")
    references: tuple[float, ...] = quantity("any", (), doc="set point per position (SI); default zeros")
    Q: tuple[float, ...] = option((), doc="diagonal of Q: positions then velocities")
    R: float = number(1.0, minimum=0.0, exclusive_minimum=True, doc="input weight")
    gain: tuple[float, ...] | None = option(None, doc="K given directly instead of Q and R")
    velocity_filter: float = quantity("Hz", 30.0, minimum=0.1, doc="bandwidth of the velocity estimate")
    outputs: tuple[str, ...] = option(doc="one channel (signed) or magnitude and direction channels")
    actuation: Literal["signed", "pulse-direction"] = option("signed")
    fall_angle: float | None = quantity("rad", None, minimum=0.0, doc="fault when the pendulum error exceeds this")
    fall_channel: str = option("pendulum_angle", doc="position whose error is watched for a fall")
    wrap: tuple[str, ...] = option(("pendulum_angle",), doc="positions whose error wraps to (-pi, pi]")


class StateFeedback(Program):
    """u = -K (x - x_ref) with x = [positions, filtered derivatives]."""

    kind = "state-feedback"
    summary = "LQR stand-in: u = -K (x - x_ref)"
    trace_names = ("u",)

    def __init__(self, params: Params, gain: Sequence[float]) -> None:
        super().__init__()
        self.params = params
        n = len(params.positions)
        self.n = n
        self.gain = [float(k) for k in gain]
        self.references = [float(r) for r in (params.references or (0.0,) * n)]
        self.wrapped = [name in params.wrap for name in params.positions]
        self.omega = TWO_PI * params.velocity_filter
        self.previous = [0.0] * n
        self.velocity = [0.0] * n
        self.primed = False
        self.fall_index = params.positions.index(params.fall_channel) if params.fall_channel in params.positions else -1
        self.fall_angle = params.fall_angle
        self.u = 0.0

    def bind(self, image: ProcessImage) -> None:
        self.position_index = [image.input_index(name) for name in self.params.positions]
        self.output_index = [image.output_index(name) for name in self.params.outputs]

    def start(self, t: float) -> None:
        self.primed = False

    def scan(self, t: float, dt: float, image: ProcessImage) -> str | None:
        inputs = image.inputs
        n, gain, refs, prev, vel, wrapped = self.n, self.gain, self.references, self.previous, self.velocity, self.wrapped
        alpha = 1.0 - math.exp(-self.omega * dt) if dt > 0.0 else 0.0
        u = 0.0
        for i in range(n):
            p = inputs[self.position_index[i]]
            if self.primed and dt > 0.0:
                step = p - prev[i]
                if wrapped[i]:
                    step = (step + math.pi) % TWO_PI - math.pi
                vel[i] += alpha * (step / dt - vel[i])
            prev[i] = p
            error = p - refs[i]
            if wrapped[i]:
                error = (error + math.pi) % TWO_PI - math.pi
            if i == self.fall_index and self.fall_angle is not None and not abs(error) <= self.fall_angle:
                return FELL
            u -= gain[i] * error + gain[n + i] * vel[i]
        self.primed = True
        self.u = u
        self.trace[0] = u
        outputs, index = image.outputs, self.output_index
        if self.params.actuation == "signed":
            outputs[index[0]] = u
        else:
            outputs[index[0]] = -u if u < 0.0 else u
            outputs[index[1]] = 1.0 if u < 0.0 else 0.0
        return None

    def status(self) -> dict[str, float | str]:
        return {"u": self.u}


def design_gain(params: Params, profile: Profile) -> np.ndarray:
    """K from the plant's linear model and Q, R (or as given); checked for stability."""
    from rtctl.synthesis.lqr import closed_loop_poles, lqr   # design-time: scipy only when a profile builds one

    model = build(profile)
    A, B = model.linear_model()
    n = len(params.positions)
    if A.shape[0] != 2 * n:
        raise ConfigError(f"state-feedback: {len(params.positions)} positions give {2 * n} states; "
                          f"the {model.model} linear model has {A.shape[0]}")
    if params.gain is not None:
        K = np.asarray(params.gain, dtype=float).reshape(1, -1)
        if K.shape[1] != 2 * n:
            raise ConfigError(f"state-feedback: gain needs {2 * n} entries, found {K.shape[1]}")
    else:
        if len(params.Q) != 2 * n:
            raise ConfigError(f"state-feedback: Q needs {2 * n} diagonal entries, found {len(params.Q)}")
        K = lqr(A, B, np.diag(params.Q), [[params.R]], name=f"state-feedback on the {model.model} linear model").K
    poles = closed_loop_poles(A, B, K)
    if not np.all(poles.real < 0):
        raise ConfigError(f"state-feedback: K = {np.round(K.ravel(), 4).tolist()} does not stabilise the "
                          f"{model.model} linear model (poles {np.round(poles, 3).tolist()})")
    return K.ravel()


def make(params: Params, profile: Profile) -> StateFeedback:
    if params.references and len(params.references) != len(params.positions):
        raise ConfigError("state-feedback: references need one entry per position")
    expected = 1 if params.actuation == "signed" else 2
    if len(params.outputs) != expected:
        raise ConfigError(f"state-feedback: actuation {params.actuation!r} writes {expected} output channel(s), "
                          f"found {len(params.outputs)}")
    return StateFeedback(params, design_gain(params, profile))
