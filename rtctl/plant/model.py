"""The plant-model contract and the fixed-step RK4 integrator.

A plant model is a continuous-time nonlinear ODE ``dx/dt = f(t, x, u)`` with
named states, physical inputs (what the actuator receives: volts, pulse
frequency) and measured signals (what the sensors see, in SI, before
quantisation).  Plain floats, not small numpy arrays: one derivative is a few
microseconds, which is what lets 25 s of 1 kHz closed loop run in well under a
second on the simulated clock.
"""

from __future__ import annotations

import abc
from collections.abc import Sequence
from typing import Any, ClassVar


class PlantModel(abc.ABC):
    """A nonlinear continuous-time plant.

    Subclasses set ``state_names``, ``input_names`` and ``output_names`` and take
    their parameters as one frozen dataclass (``Params``) in ``__init__``.  A
    plant with fixed names sets them as class attributes; a plant whose names
    follow from its ``Params`` (the generic plants) sets them on the instance
    in ``__init__``.  Callers read them from a built plant
    (:func:`rtctl.plant.build`), never from the class.

    A plant with sampled parts (a discrete-time state space, a dead-time
    buffer, a rate limiter) sets ``sampled`` and implements
    :meth:`after_step`, which the integrator calls after every step.

    The integrators call :meth:`step` for one RK4 step: :func:`rk4_step` over
    :meth:`derivatives`, unless the plant overrides it with a fused step (its
    four stages unrolled in scalars) that makes the same float operations in
    the same order, so its results are bit-identical.  A subclass that changes
    ``derivatives``, ``constrain`` or ``after_step`` without its own ``step``
    gets the generic one back.
    """

    #: registry name, e.g. ``"servo-cart-pole"``
    model: ClassVar[str] = "abstract"
    state_names: tuple[str, ...] = ()
    input_names: tuple[str, ...] = ()
    output_names: tuple[str, ...] = ()
    #: True when :meth:`after_step` must run after every integration step
    sampled: bool = False

    def __init_subclass__(cls, **kwargs) -> None:
        super().__init_subclass__(**kwargs)
        # a fused step is written for its own class's equations
        if "step" not in vars(cls) and any(name in vars(cls) for name in ("derivatives", "constrain", "after_step")):
            cls.step = PlantModel.step

    @abc.abstractmethod
    def derivatives(self, t: float, x: Sequence[float], u: Sequence[float]) -> list[float]:
        """State derivative at time ``t`` (s) for state ``x`` and held input ``u``."""

    @abc.abstractmethod
    def measure(self, x: Sequence[float], u: Sequence[float]) -> list[float]:
        """Measured signals in ``output_names`` order, SI, before quantisation."""

    def constrain(self, x: list[float]) -> list[float]:
        """Apply hard constraints (end stops) after each integration step; default none."""
        return x

    def after_step(self, t0: float, t1: float, x: list[float], u: Sequence[float]) -> list[float]:
        """Sampled update after an integration step from ``t0`` to ``t1`` (s) with ``u`` held.

        Called only when ``sampled`` is set; returns the state to continue from
        (a discrete-time state advanced at its sample instants in ``(t0, t1]``).
        """
        return x

    def step(self, t: float, x: list[float], u: Sequence[float], h: float) -> list[float]:
        """One RK4 step of length ``h`` (s) from ``t`` with ``u`` held; returns the state (``x`` may be reused)."""
        return rk4_step(self, t, x, u, h)

    def energy(self, x: Sequence[float]) -> float:
        """Total mechanical energy in J (for conservation checks)."""
        raise NotImplementedError(f"{type(self).__name__} defines no energy")

    def set_parameter(self, name: str, value: float) -> None:
        """Change a physical parameter during a run (a model-change disturbance)."""
        raise KeyError(f"{type(self).__name__} has no parameter {name!r} that can change")

    def parameter(self, name: str) -> float:
        """Current value of a physical parameter."""
        raise KeyError(f"{type(self).__name__} has no parameter {name!r}")

    def state_index(self, name: str) -> int:
        return self.state_names.index(name)

    def describe(self) -> dict[str, Any]:
        return {"model": self.model, "states": self.state_names, "inputs": self.input_names,
                "outputs": self.output_names}


def rk4_step(model: PlantModel, t: float, x: list[float], u: Sequence[float], h: float) -> list[float]:
    """One classical Runge-Kutta step of length ``h`` (s) with ``u`` held (zero-order hold)."""
    f = model.derivatives
    k1 = f(t, x, u)
    half = 0.5 * h
    k2 = f(t + half, [xi + half * ki for xi, ki in zip(x, k1)], u)
    k3 = f(t + half, [xi + half * ki for xi, ki in zip(x, k2)], u)
    k4 = f(t + h, [xi + h * ki for xi, ki in zip(x, k3)], u)
    sixth = h / 6.0
    x = model.constrain([xi + sixth * (a + 2.0 * b + 2.0 * c + d) for xi, a, b, c, d in zip(x, k1, k2, k3, k4)])
    return model.after_step(t, t + h, x, u) if getattr(model, "sampled", False) else x


def integrate(model: PlantModel, t: float, x: list[float], u: Sequence[float], span: float,
              max_step: float) -> list[float]:
    """Advance ``x`` by ``span`` s in equal RK4 sub-steps no longer than ``max_step`` s."""
    if span <= 0.0:
        return x
    n = int(span / max_step - 1e-9) + 1
    h = span / n
    step = model.step
    x = list(x)  # a fused step advances its state in place: not the caller's list
    for i in range(n):
        x = step(t + i * h, x, u, h)
    return x
