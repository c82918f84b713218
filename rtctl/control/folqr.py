"""Seed 002's balancing controllers for the rotary pendulum: LQR, FO-LQR, AFO-LQR.

Conventions (stated once, used everywhere in this module)
---------------------------------------------------------
* ``α`` (``arm_angle`` input): arm angle, rad; its reference is the arm's
  angle when the program starts, ``α(0)`` (seed 002, section II-C).
* ``θ`` (``pendulum_angle`` input): seed 002's pendulum angle, rad, 0 hanging
  at rest, π upright, unwrapped like an incremental encoder; the reference is
  π.  The pendulum error is ``e_θ = θ − π`` wrapped to (−π, π].
* Error state ``x = [e_α, e_θ, α̇, θ̇]``; the laws are ``u = −K x`` with the
  seed's order of gains ``K = [k_α, k_θ, k_α̇, k_θ̇]``.
* Output ``voltage``: motor voltage V, saturated at ±``voltage_limit``
  (18 V in the seed).

The three laws (``kind``)
-------------------------
``lqr``      eq. (12): ``u = −k_α e_α − k_θ e_θ − k_α̇ α̇ − k_θ̇ θ̇`` with the rates from
             the velocity estimator (:mod:`rtctl.control.estimators`).
``fo-lqr``   eq. (23) as intended (the paper writes k_α, k_θ where k_α̇, k_θ̇ are
             meant): ``u = −k_α e_α − k_θ e_θ − k_α̇ D^β e_α − k_θ̇ D^γ e_θ`` with fixed
             β, γ (0.755, 0.782) and the Oustaloup operators of
             :mod:`rtctl.control.fractional` acting on the quantised angle errors.
``afo-lqr``  eq. (31) with eqs. (27)-(30): ``β(t) = tanh(δ_α g_α)``,
             ``γ(t) = tanh(δ_θ g_θ)``, ``g = e^3 sign(ė)``.  The seed does not give
             the unit of e: ``error_unit`` ``"rad"`` (default, the unit of eq. (19)'s
             ``e_θ = θ − π``) or ``"deg"`` (the unit of its tables).  ``ė`` is the
             estimator's rate (the references are constant); ``sign`` is eq. (29)
             literally (0 only at exactly 0) unless ``rate_dead_band`` > 0, when
             ``|ė| <= rate_dead_band`` counts as 0.

Swing-up and catch
------------------
With ``swing_up`` on, a run may start hanging: an energy pump
``u = −swing_gain (E_up − E)/E_up sign(θ̇ cos θ) − swing_arm_gain e_α`` (limited to
±``swing_voltage``) raises the pendulum's energy ``E = ½ J θ̇² + M g l (1 − cos θ)``
(J about the pivot, from the profile's plant parameters) to the upright value
``E_up = 2 M g l``; when ``|e_θ| < catch_angle`` the balancing law takes over
(its fractional operators start with no history, its estimators keep running).
Once balancing, ``|e_θ| > fall_angle`` is the fault :data:`PENDULUM_FELL`: the
voltage is set to 0 and stays there.
"""

from __future__ import annotations

import math
from typing import Any, Literal

from rtctl.blocks.limits import Limit
from rtctl.control.estimators import SteadyStateVelocityEstimator
from rtctl.control.program import Program
from rtctl.errors import ConfigError
from rtctl.image import ProcessImage
from rtctl.profile.fields import number, option, quantity
from rtctl.profile.record import record

#: fault reason: the pendulum error left ±fall_angle while balancing
PENDULUM_FELL = "pendulum fell: |theta - pi| past fall_angle"

#: values of the ``mode`` trace signal
MODE_SWING_UP = 0.0
MODE_BALANCE = 1.0
MODE_FALLEN = 2.0

_DEG = 180.0 / math.pi
_TWO_PI = 2.0 * math.pi

#: seed 002 section II-C
SEED_STATE_WEIGHTS = (32.8, 52.2, 6.1, 2.5)
SEED_INPUT_WEIGHT = 1.02
SEED_GAIN = (-6.21, 130.56, -4.22, 17.83)


@record
class Params:
    """Parameters of the ``lqr``, ``fo-lqr`` and ``afo-lqr`` kinds (defaults: seed 002).

    Fields marked (fo) are used by ``fo-lqr``, (afo) by ``afo-lqr``, (fo, afo) by both.
    """

    arm_angle_input: str = option("arm_angle", doc="input channel of α, rad")
    pendulum_angle_input: str = option("pendulum_angle", doc="input channel of θ, rad (0 hanging, π upright)")
    voltage_output: str = option("voltage", doc="output channel of the motor voltage, V")
    gain_source: Literal["riccati", "given"] = option(
        "riccati", doc="riccati: K from state_weights/input_weight (eq. 14-15); given: K = gain")
    state_weights: tuple[float, float, float, float] = option(
        SEED_STATE_WEIGHTS, doc="M = diag(q_α, q_θ, q_α̇, q_θ̇), seed 002 II-C")
    input_weight: float = number(SEED_INPUT_WEIGHT, minimum=0.0, exclusive_minimum=True, doc="S = ρ")
    gain: tuple[float, float, float, float] = option(
        SEED_GAIN, doc="K = [k_α, k_θ, k_α̇, k_θ̇] (V/rad, V/rad, V s/rad, V s/rad) when gain_source is given")
    voltage_limit: float = quantity("V", 18.0, minimum=0.0, exclusive_minimum=True, doc="saturation ±")
    arm_order: float = number(0.755, minimum=-1.0, maximum=1.0, doc="(fo) β, order of D^β e_α")
    pendulum_order: float = number(0.782, minimum=-1.0, maximum=1.0, doc="(fo) γ, order of D^γ e_θ")
    arm_order_rate: float = number(0.082, minimum=0.0, doc="(afo) δ_α of β = tanh(δ_α g_α)")
    pendulum_order_rate: float = number(0.215, minimum=0.0, doc="(afo) δ_θ of γ = tanh(δ_θ g_θ)")
    error_unit: Literal["rad", "deg"] = option("rad", doc="(afo) unit of e in g = e^3 sign(ė)")
    rate_dead_band: float = quantity("rad/s", 0.0, minimum=0.0,
                                     doc="(afo) |ė| at or below this counts as sign 0 (0: eq. 29 literally)")
    oustaloup_n: int = number(5, minimum=1, maximum=30, doc="(fo, afo) N of the Oustaloup filter")
    oustaloup_low: float = quantity("rad/s", 1e-2, minimum=0.0, exclusive_minimum=True, doc="(fo, afo) w_l")
    oustaloup_high: float = quantity("rad/s", 1e2, minimum=0.0, exclusive_minimum=True, doc="(fo, afo) w_h")
    oustaloup_variant: Literal["seed", "standard"] = option(
        "seed", doc="(fo, afo) seed: N pairs (eq. 26); standard: 2N+1 pairs (FOMCON)")
    discretisation: Literal["tustin", "matched"] = option("tustin", doc="(fo, afo) per-section discretisation")
    pivot_order: float = number(0.0, minimum=-1.0, maximum=1.0,
                                doc="(afo) order whose poles the variable-order operator keeps")
    encoder_resolution: float | None = quantity(
        "rad", None, minimum=0.0, exclusive_minimum=True,
        doc="rad per count for the estimator's noise model; none: from the input channels' scaling")
    acceleration_noise: float = number(100.0, minimum=0.0, exclusive_minimum=True,
                                       doc="estimator's modelled acceleration std dev, rad/s^2")
    swing_up: bool = option(True, doc="pump energy from hanging and catch; off: balance only")
    catch_angle: float = quantity("rad", math.radians(20.0), minimum=0.0, exclusive_minimum=True,
                                  doc="|e_θ| below which balancing takes over")
    fall_angle: float = quantity("rad", math.radians(30.0), minimum=0.0, exclusive_minimum=True,
                                 doc="|e_θ| past which a balancing pendulum has fallen (fault)")
    swing_gain: float = quantity("V", 10.0, minimum=0.0, doc="energy pump gain per unit relative energy error")
    swing_voltage: float = quantity("V", 6.0, minimum=0.0, doc="limit of the swing-up voltage")
    swing_arm_gain: float = number(3.0, minimum=0.0, doc="V/rad pulling the arm to α(0) while swinging")


def linear_model(profile: Any):
    """(A, B) of the profile's plant about upright, from its ``linear_model()`` (seed 002 eq. 9)."""
    from rtctl.plant import build

    model = build(profile)
    if not hasattr(model, "linear_model"):
        raise ConfigError(f"{profile.path}: plant.model {profile.plant.model!r}: expected a model with "
                          "linear_model() (A, B about upright) for the LQR design, found none")
    return model.linear_model()


def design_gain(params: Params, profile: Any) -> tuple[float, float, float, float]:
    """K by Riccati from ``state_weights``/``input_weight`` or ``gain`` as given."""
    if params.gain_source == "given":
        return tuple(float(k) for k in params.gain)
    import numpy as np

    from rtctl.synthesis.lqr import lqr

    A, B = linear_model(profile)
    design = lqr(A, B, np.diag(params.state_weights), [[params.input_weight]],
                  name=f"{profile.name} LQR from state_weights, input_weight")
    return tuple(float(k) for k in design.K[0])


def _resolution(params: Params, profile: Any, name: str) -> float:
    if params.encoder_resolution is not None:
        return params.encoder_resolution
    for channel in profile.io.inputs:
        if channel.name == name and channel.scaling is not None:
            (r0, r1), (e0, e1) = channel.scaling.raw, channel.scaling.eng
            return abs((e1 - e0) / (r1 - r0))
    raise ConfigError(f"{profile.path}: controller needs encoder_resolution or a scaling on input "
                      f"channel {name!r}; found neither")


class SeedBalancer(Program):
    """LQR / FO-LQR / AFO-LQR of seed 002 with swing-up and catch (see the module docstring)."""

    summary = "seed 002 rotary-pendulum balancing: LQR, FO-LQR, AFO-LQR"
    trace_names = ("beta", "gamma", "voltage", "mode")

    def __init__(self, kind: str, params: Params, profile: Any) -> None:
        super().__init__()
        if kind not in ("lqr", "fo-lqr", "afo-lqr"):
            raise ConfigError(f"seed 002 balancer: expected kind lqr, fo-lqr or afo-lqr, found {kind!r}")
        if params.fall_angle <= params.catch_angle and params.swing_up:
            raise ConfigError(f"{profile.path}: controller {kind}: expected fall_angle > catch_angle, "
                              f"found {params.fall_angle} <= {params.catch_angle} rad")
        self.kind = kind
        self.params = params
        period = profile.scan.period
        self.gain = design_gain(params, profile)
        self._k = list(self.gain)
        spec = dict(n=params.oustaloup_n, band=(params.oustaloup_low, params.oustaloup_high),
                    sampling_period=period, variant=params.oustaloup_variant, method=params.discretisation)
        if kind != "lqr":   # the fractional operators (numpy designs) only for the kinds that use them
            from rtctl.control.fractional import FractionalOperator, OperatorSpec
        if kind == "fo-lqr":
            self.arm_operator = FractionalOperator(OperatorSpec(pivot_order=params.arm_order, **spec),
                                                   params.arm_order)
            self.pendulum_operator = FractionalOperator(
                OperatorSpec(pivot_order=params.pendulum_order, **spec), params.pendulum_order)
        elif kind == "afo-lqr":
            self.arm_operator = FractionalOperator(OperatorSpec(pivot_order=params.pivot_order, **spec))
            self.pendulum_operator = FractionalOperator(OperatorSpec(pivot_order=params.pivot_order, **spec))
        else:
            self.arm_operator = self.pendulum_operator = None
        self.arm_estimator = SteadyStateVelocityEstimator(
            period, _resolution(params, profile, params.arm_angle_input), params.acceleration_noise)
        self.pendulum_estimator = SteadyStateVelocityEstimator(
            period, _resolution(params, profile, params.pendulum_angle_input), params.acceleration_noise)
        plant = profile.plant.params
        try:
            mgl = plant.pendulum_mass * plant.gravity * plant.pendulum_com_distance
            self._pivot_inertia = plant.pendulum_inertia + plant.pendulum_mass * plant.pendulum_com_distance ** 2
        except AttributeError as exc:
            raise ConfigError(f"{profile.path}: swing-up needs the pendulum's mass, inertia and centre of "
                              f"mass in plant.params; {exc}") from None
        self._mgl = mgl
        self._upright_energy = 2.0 * mgl
        self._error_scale = _DEG if params.error_unit == "deg" else 1.0
        self._arm_rate = params.arm_order_rate
        self._pendulum_rate = params.pendulum_order_rate
        self._dead_band = params.rate_dead_band
        #: the output's saturation ±voltage_limit (online), and the swing-up's ±swing_voltage
        self._voltage = Limit(-params.voltage_limit, params.voltage_limit, name=f"{kind} voltage limit")
        self._swing_voltage = Limit(-params.swing_voltage, params.swing_voltage, name="swing-up voltage limit")
        self._ia = self._ip = self._iv = 0
        self._period = period
        self._late = 1.5 * period
        self._last_arm_error = self._last_pendulum_error = 0.0
        self.arm_reference = 0.0
        self.mode = MODE_BALANCE
        self.beta = self.gamma = 1.0 if kind == "lqr" else 0.0
        if kind == "fo-lqr":
            self.beta, self.gamma = params.arm_order, params.pendulum_order
        self._law = {"lqr": self._lqr, "fo-lqr": self._fo_lqr, "afo-lqr": self._afo_lqr}[kind]
        self._started = False

    # -- lifecycle --------------------------------------------------------------------------
    def bind(self, image: ProcessImage) -> None:
        self._ia = image.input_index(self.params.arm_angle_input)
        self._ip = image.input_index(self.params.pendulum_angle_input)
        self._iv = image.output_index(self.params.voltage_output)

    def start(self, t: float) -> None:
        self._started = False

    def _initialise(self, inputs: list[float]) -> None:
        alpha = inputs[self._ia]
        theta = inputs[self._ip]
        self.arm_reference = alpha
        self.arm_estimator.reset(alpha)
        self.pendulum_estimator.reset(theta)
        error = math.remainder(theta - math.pi, _TWO_PI)
        self._last_arm_error = 0.0
        self._last_pendulum_error = error
        if self.params.swing_up and abs(error) >= self.params.catch_angle:
            self.mode = MODE_SWING_UP
        else:
            self.mode = MODE_BALANCE
            self._catch()
        self._started = True

    def _catch(self) -> None:
        if self.arm_operator is not None:
            self.arm_operator.reset(0.0)
            self.pendulum_operator.reset(0.0)

    def _catch_up(self, dt: float, arm_error: float, pendulum_error: float) -> None:
        """After missed slots, step the operators through the gap (inputs interpolated, last orders)."""
        steps = int(dt / self._period + 0.5)
        arm_from = self._last_arm_error
        pendulum_from = self._last_pendulum_error
        for j in range(1, steps):
            w = j / steps
            self.arm_operator.step_order(arm_from + w * (arm_error - arm_from), self.beta)
            self.pendulum_operator.step_order(pendulum_from + w * (pendulum_error - pendulum_from), self.gamma)

    # -- the scan ---------------------------------------------------------------------------
    def scan(self, t: float, dt: float, image: ProcessImage) -> str | None:
        inputs = image.inputs
        if not self._started:
            self._initialise(inputs)
        alpha = inputs[self._ia]
        theta = inputs[self._ip]
        arm_rate = self.arm_estimator.update(alpha, dt)
        pendulum_rate = self.pendulum_estimator.update(theta, dt)
        arm_error = alpha - self.arm_reference
        pendulum_error = math.remainder(theta - math.pi, _TWO_PI)
        fault = None
        mode = self.mode
        if dt > self._late and mode == MODE_BALANCE and self.arm_operator is not None:
            self._catch_up(dt, arm_error, pendulum_error)
        self._last_arm_error = arm_error
        self._last_pendulum_error = pendulum_error
        if mode == MODE_SWING_UP:
            if abs(pendulum_error) < self.params.catch_angle:
                mode = MODE_BALANCE
                self._catch()
            else:
                u = self._swing(theta, pendulum_rate, arm_error)
        if mode == MODE_BALANCE:
            if not abs(pendulum_error) <= self.params.fall_angle:  # NaN counts as fallen
                mode = MODE_FALLEN
            else:
                u = self._law(arm_error, pendulum_error, arm_rate, pendulum_rate)
        if mode == MODE_FALLEN:
            u = 0.0
            fault = PENDULUM_FELL
        self.mode = mode
        image.outputs[self._iv] = u
        trace = self.trace
        trace[0] = self.beta
        trace[1] = self.gamma
        trace[2] = u
        trace[3] = mode
        return fault

    def _lqr(self, arm_error: float, pendulum_error: float, arm_rate: float, pendulum_rate: float) -> float:
        k = self._k
        u = -(k[0] * arm_error + k[1] * pendulum_error + k[2] * arm_rate + k[3] * pendulum_rate)
        return self._voltage.update(u)

    def _fo_lqr(self, arm_error: float, pendulum_error: float, arm_rate: float, pendulum_rate: float) -> float:
        k = self._k
        u = -(k[0] * arm_error + k[1] * pendulum_error
              + k[2] * self.arm_operator.step(arm_error) + k[3] * self.pendulum_operator.step(pendulum_error))
        return self._voltage.update(u)

    def _afo_lqr(self, arm_error: float, pendulum_error: float, arm_rate: float, pendulum_rate: float) -> float:
        band = self._dead_band
        scale = self._error_scale
        e = arm_error * scale
        g = e * e * e
        beta = math.tanh(self._arm_rate * g) if arm_rate > band else (
            -math.tanh(self._arm_rate * g) if arm_rate < -band else 0.0)
        e = pendulum_error * scale
        g = e * e * e
        gamma = math.tanh(self._pendulum_rate * g) if pendulum_rate > band else (
            -math.tanh(self._pendulum_rate * g) if pendulum_rate < -band else 0.0)
        self.beta = beta
        self.gamma = gamma
        k = self._k
        u = -(k[0] * arm_error + k[1] * pendulum_error
              + k[2] * self.arm_operator.step_order(arm_error, beta)
              + k[3] * self.pendulum_operator.step_order(pendulum_error, gamma))
        return self._voltage.update(u)

    def _swing(self, theta: float, pendulum_rate: float, arm_error: float) -> float:
        energy = 0.5 * self._pivot_inertia * pendulum_rate * pendulum_rate + self._mgl * (1.0 - math.cos(theta))
        # dE/dt = -h θ̇ cos θ α̈ (θ measured from hanging): push the arm against θ̇ cos θ
        direction = pendulum_rate * math.cos(theta)
        sign = 1.0 if direction < 0.0 else -1.0
        p = self.params
        u = p.swing_gain * (self._upright_energy - energy) / self._upright_energy * sign - p.swing_arm_gain * arm_error
        return self._swing_voltage.update(u)

    # -- online parameters ------------------------------------------------------------------
    def parameters(self) -> dict[str, float]:
        values = {"k_arm": self._k[0], "k_pendulum": self._k[1], "k_arm_rate": self._k[2],
                  "k_pendulum_rate": self._k[3], "voltage_limit": self._voltage.maximum}
        if self.kind == "fo-lqr":
            values.update(arm_order=self.arm_operator.order, pendulum_order=self.pendulum_operator.order)
        if self.kind == "afo-lqr":
            values.update(arm_order_rate=self._arm_rate, pendulum_order_rate=self._pendulum_rate,
                          rate_dead_band=self._dead_band)
        return values

    def set_parameter(self, name: str, value: float) -> None:
        known = self.parameters()
        if name not in known:
            raise ConfigError(f"{self.kind}: no online parameter {name!r}; it has {sorted(known)}")
        value = float(value)
        gains = ("k_arm", "k_pendulum", "k_arm_rate", "k_pendulum_rate")
        if name in gains:
            self._k[gains.index(name)] = value
        elif name == "voltage_limit":
            if value <= 0.0:
                raise ConfigError(f"{self.kind}: voltage_limit: expected > 0 V, found {value}")
            self._voltage.minimum = -value
            self._voltage.maximum = value
        elif name in ("arm_order", "pendulum_order"):
            if not -1.0 <= value <= 1.0:
                raise ConfigError(f"{self.kind}: {name}: expected in [-1, 1], found {value}")
            (self.arm_operator if name == "arm_order" else self.pendulum_operator).set_order(value)
            if name == "arm_order":
                self.beta = value
            else:
                self.gamma = value
        else:
            if value < 0.0:
                raise ConfigError(f"{self.kind}: {name}: expected >= 0, found {value}")
            setattr(self, {"arm_order_rate": "_arm_rate", "pendulum_order_rate": "_pendulum_rate",
                           "rate_dead_band": "_dead_band"}[name], value)

    def status(self) -> dict[str, float | str]:
        return {"mode": {MODE_SWING_UP: "swing-up", MODE_BALANCE: "balance", MODE_FALLEN: "fallen"}[self.mode],
                "beta": self.beta, "gamma": self.gamma, "voltage": self.trace[2]}


def make_lqr(params: Params, profile: Any) -> SeedBalancer:
    """Factory of kind ``lqr``."""
    return SeedBalancer("lqr", params, profile)


def make_fo_lqr(params: Params, profile: Any) -> SeedBalancer:
    """Factory of kind ``fo-lqr``."""
    return SeedBalancer("fo-lqr", params, profile)


def make_afo_lqr(params: Params, profile: Any) -> SeedBalancer:
    """Factory of kind ``afo-lqr``."""
    return SeedBalancer("afo-lqr", params, profile)
