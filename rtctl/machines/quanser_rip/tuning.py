"""Seed 002's offline parameter search (section II-C), run in simulation.

Cost of one trial: ``J_e = ∫ (e_α² + e_θ² + u²) dt`` (eq. 19) over a
``trial_duration`` (10 s) balancing run released ``release_tilt`` (3°) off
vertical, e in rad (or deg, ``error_unit``) and u the commanded voltage in V;
a trial in which the rod falls is charged the cost it had plus the worst
cost rate (π² + π² + 18²) for the rest of the trial.

Search: the seed starts at ``S = 1, M = diag(1, 1, 1, 1)``, follows the
descending cost, keeps the best set found ("J_e,min is updated if the current
cost is less"), keeps the weights in [0, 100] (here (0, 100]: an LQR weight of
0 is allowed, S of 0 is not), the orders in [−1, 1] and δ in [0, 1], and
stops after ``k_max`` trials (30) or when ``J_e,min`` reaches the threshold
(the seed: 0.01 × the cost of the initial settings).  "Tracking the
descending gradient" is implemented as a seeded random-direction descent:
each round draws ``workers`` candidates around the best set (log-scale
steps for the weights, linear for orders and δ), the campaign engine
(:mod:`rtctl.campaign.engine`: worker processes, a Dask cluster, or this
process) simulates them in parallel, the best candidate is kept if it lowers
the cost, and the step halves after a round without improvement.  The rounds
and their candidates depend only on ``seed`` and ``workers``, not on the engine.

The parameters searched per kind: ``lqr`` the weights M, S (the gain then
comes from Riccati); ``fo-lqr`` also β, γ; ``afo-lqr`` also δ_α, δ_θ.
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable
from dataclasses import dataclass, field

from rtctl.campaign.engine import Engine
from rtctl.campaign.search import descend

#: parameter -> (low, high, scale) ; scale "log" or "linear"
BOUNDS: dict[str, tuple[float, float, str]] = {
    "q_alpha": (1e-3, 100.0, "log"), "q_theta": (1e-3, 100.0, "log"),
    "q_alpha_rate": (1e-3, 100.0, "log"), "q_theta_rate": (1e-3, 100.0, "log"),
    "input_weight": (1e-3, 100.0, "log"),
    "arm_order": (-1.0, 1.0, "linear"), "pendulum_order": (-1.0, 1.0, "linear"),
    "arm_order_rate": (0.0, 1.0, "linear"), "pendulum_order_rate": (0.0, 1.0, "linear"),
}
WEIGHTS = ("q_alpha", "q_theta", "q_alpha_rate", "q_theta_rate")
SEARCHED: dict[str, tuple[str, ...]] = {
    "lqr": WEIGHTS + ("input_weight",),
    "fo-lqr": WEIGHTS + ("input_weight", "arm_order", "pendulum_order"),
    "afo-lqr": WEIGHTS + ("input_weight", "arm_order_rate", "pendulum_order_rate"),
}
#: the seed's starting point: S = 1, M = diag(1, 1, 1, 1); orders and δ from the profile
SEED_START = {"q_alpha": 1.0, "q_theta": 1.0, "q_alpha_rate": 1.0, "q_theta_rate": 1.0, "input_weight": 1.0}
WORST_RATE = math.pi ** 2 + math.pi ** 2 + 18.0 ** 2


@dataclass(frozen=True)
class TrialSpec:
    """Everything a worker needs to run one trial (picklable)."""

    profile: str
    controller: str
    values: dict[str, float]
    duration: float = 10.0
    release_tilt: float = math.radians(3.0)
    error_unit: str = "rad"


@dataclass
class TuningResult:
    controller: str
    best: dict[str, float]
    best_cost: float
    initial_cost: float
    threshold: float
    trials: int
    history: list[tuple[int, float, float]] = field(default_factory=list)  # (trial, cost, best so far)
    stopped_by: str = "k_max"

    def override(self) -> dict:
        """The profile override: ``controllers.<name>.params`` with the tuned keys."""
        return {"controllers": {self.controller: {"params": params_of(self.best)}}}


def params_of(values: dict[str, float]) -> dict:
    """Controller ``params`` keys for a parameter set (weights become a Riccati design)."""
    params: dict = {"gain_source": "riccati",
                    "state_weights": [float(values[w]) for w in WEIGHTS],
                    "input_weight": float(values["input_weight"])}
    for key in ("arm_order", "pendulum_order", "arm_order_rate", "pendulum_order_rate"):
        if key in values:
            params[key] = float(values[key])
    return params


def trial_cost(spec: TrialSpec) -> float:
    """J_e of one simulated balancing trial (runs in a worker process)."""
    import numpy as np

    from rtctl.profile.loader import load_profile
    from rtctl.scan.session import simulate

    profile = load_profile(spec.profile, overrides={"controllers": {spec.controller: {
        "params": params_of(spec.values)}}})
    result = simulate(profile, spec.controller, duration=spec.duration,
                      initial={"pendulum_angle": spec.release_tilt})
    scale = 180.0 / math.pi if spec.error_unit == "deg" else 1.0
    alpha = result.inputs["arm_angle"]
    e_alpha = (alpha - alpha[0]) * scale
    e_theta = np.remainder(result.inputs["pendulum_angle"], 2 * math.pi) - math.pi
    e_theta = e_theta * scale
    u = result.outputs["voltage"]
    dt = profile.scan.period
    cost = float(np.sum(e_alpha ** 2 + e_theta ** 2 + u ** 2) * dt)
    if result.fault is not None:
        cost += max(0.0, spec.duration - result.duration) * WORST_RATE * (scale ** 2 if scale != 1.0 else 1.0)
    return cost


def _perturb(values: dict[str, float], names: tuple[str, ...], step: float, rng: random.Random) -> dict[str, float]:
    out = dict(values)
    for name in names:
        low, high, scale = BOUNDS[name]
        if scale == "log":
            candidate = values[name] * math.exp(rng.gauss(0.0, step * math.log(10.0)))
        else:
            candidate = values[name] + rng.gauss(0.0, step * (high - low) / 4.0)
        out[name] = min(high, max(low, candidate))
    return out


def tune(profile_name: str, controller: str, kind: str, start: dict[str, float], *, max_trials: int = 30,
         threshold_scale: float = 0.01, threshold: float | None = None, seed: int = 0, workers: int = 2,
         step: float = 0.5, duration: float = 10.0, error_unit: str = "rad",
         progress: Callable[[int, int, float], None] | None = None,
         engine: Engine | None = None) -> TuningResult:
    """Run the search; ``start`` holds every searched parameter's first value.

    ``workers`` is the number of candidates per round; ``engine`` runs them
    (default: in this process).
    """
    names = SEARCHED[kind]
    engine = engine or Engine(inline=True)

    def evaluate(batch):
        return engine.map(trial_cost, [TrialSpec(profile_name, controller, values, duration=duration,
                                                 error_unit=error_unit) for values in batch])

    run = descend(evaluate, {name: float(start[name]) for name in names},
                  lambda values, size, rng: _perturb(values, names, size, rng), max_trials=max_trials,
                  threshold=threshold if threshold is not None else (lambda initial: threshold_scale * initial),
                  seed=seed, workers=workers, step=step, progress=progress)
    return TuningResult(controller, run.best, run.best_cost, run.initial_cost, run.threshold, run.trials,
                        history=run.history, stopped_by="threshold" if run.best_cost <= run.threshold else "k_max")


def tune_profile(profile, controller: str, options, engine: Engine):
    """``rtctl tune``'s call (the machine contract): search ``controller`` of ``profile`` from ``options.start``.

    Returns a :class:`~rtctl.machine.TuningOutcome` with the override and a line about the search.
    """
    from rtctl.errors import ConfigError
    from rtctl.machine import TuningOutcome

    config = profile.controller_config(controller)
    if config.kind not in SEARCHED:
        raise ConfigError(f"--controller {controller!r}: expected a controller of kind "
                          f"{', '.join(SEARCHED)}, found kind {config.kind!r}")
    p = config.params
    start = dict(zip(WEIGHTS, p.state_weights), input_weight=p.input_weight, arm_order=p.arm_order,
                 pendulum_order=p.pendulum_order, arm_order_rate=p.arm_order_rate,
                 pendulum_order_rate=p.pendulum_order_rate)
    if options.start == "seed":
        start.update(SEED_START)
    result = tune(profile.path, controller, config.kind, start, max_trials=options.max_trials,
                  threshold=options.threshold, seed=options.seed, workers=options.workers,
                  duration=options.duration, error_unit=options.error_unit, progress=options.progress,
                  engine=engine)
    return TuningOutcome(result.override(), f"{result.trials} trials, J_e {result.initial_cost:.6g} -> "
                                            f"{result.best_cost:.6g} (threshold {result.threshold:.6g}, "
                                            f"stopped by {result.stopped_by})")
