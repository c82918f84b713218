"""A parameter search for any profile's controller: ``rtctl tune --search NAME=LOW:HIGH --reference SIGNAL=VALUE``.

For a loop that has no tuning procedure of its own (a tank level, a motor
speed, on a user's plant and program; a machine may offer one through the
``tune`` hook of :mod:`rtctl.machine`).

Cost of one trial, a ``duration`` s closed-loop run from the profile's
initial state on the simulated plant::

    J = ∫ Σ_i (y_i - r_i)² dt      (SI, one term per --reference signal)

with ``y_i`` the true plant state of that name, else the measured input
channel.  A trial that faults or stops short costs ``inf`` (never kept).

Search: a seeded random-direction descent from the profile's values (as the
seed 002 procedure: :mod:`rtctl.machines.quanser_rip.tuning` is one machine's
version): each round draws ``workers`` candidates around the best set
(log-scale steps for a parameter whose range is positive and spans a decade
or more, linear steps otherwise), the campaign engine simulates them in
parallel, the best is kept if it lowers the cost, and the step halves after
a round without improvement.  The rounds and their candidates depend only on
``seed`` and ``workers``, not on the engine.
"""

from __future__ import annotations

import dataclasses
import math
import random
from collections.abc import Callable
from dataclasses import dataclass, field

from rtctl.errors import ConfigError

#: a range at least this wide (high / low) is searched in log steps
LOG_SPAN = 10.0


@dataclass(frozen=True)
class SearchTrial:
    """Everything a worker needs to run one trial (picklable)."""

    profile: str
    controller: str
    values: tuple[tuple[str, float], ...]
    references: tuple[tuple[str, float], ...]
    duration: float


@dataclass
class SearchResult:
    """The best parameters found, their cost, and the history ``(trial, cost, best so far)``."""

    controller: str
    best: dict[str, float]
    best_cost: float
    initial_cost: float
    trials: int
    history: list[tuple[int, float, float]] = field(default_factory=list)
    stopped_by: str = "max_trials"

    def override(self) -> dict:
        """The profile override: ``controllers.<name>.params`` with the searched values (SI)."""
        return {"controllers": {self.controller: {"params": dict(self.best)}}}


def check_search(profile, controller: str, bounds: dict[str, tuple[float, float]],
                 references: dict[str, float]) -> dict[str, float]:
    """The profile's value of each searched parameter; ConfigError for a name, range or signal that cannot be."""
    from rtctl import plugins

    params = profile.controller_config(controller).params
    values = {f.name: getattr(params, f.name) for f in dataclasses.fields(params)}
    numeric = {name: v for name, v in values.items() if isinstance(v, (int, float)) and not isinstance(v, bool)}
    start = {}
    for name, (low, high) in bounds.items():
        if name not in numeric:
            raise ConfigError(f"--search {name}: expected a numeric parameter of controller {controller!r} "
                              f"({', '.join(numeric)})")
        if not (math.isfinite(low) and math.isfinite(high) and low < high):
            raise ConfigError(f"--search {name}={low:g}:{high:g}: expected LOW < HIGH, both finite")
        start[name] = min(high, max(low, float(numeric[name])))
    model = plugins.resolve("plant", profile.plant.model, profile.path)
    channels = [c.name for c in profile.io.inputs]
    if not references:
        raise ConfigError("--reference SIGNAL=VALUE: expected at least one (the cost is the error from it)")
    for name in references:
        if name not in model.state_names and name not in channels:
            raise ConfigError(f"--reference {name}: expected a state of {model.model} "
                              f"({', '.join(model.state_names)}) or an input channel ({', '.join(channels)})")
    return start


def trial_cost(trial: SearchTrial) -> float:
    """J of one simulated trial (runs in a worker process)."""
    import numpy as np

    from rtctl.profile.loader import load_profile
    from rtctl.scan.session import simulate

    profile = load_profile(trial.profile, overrides={"controllers": {trial.controller: {
        "params": dict(trial.values)}}})
    result = simulate(profile, trial.controller, duration=trial.duration)
    t = result.t
    if result.fault is not None or not len(t) or t[-1] < trial.duration - 1.5 * profile.scan.period:
        return math.inf
    cost = 0.0
    for name, reference in trial.references:
        values = result.states[name] if name in result.states else result.inputs[name]
        cost += float(np.sum((values - reference) ** 2) * profile.scan.period)
    return cost


def _perturb(values: dict[str, float], bounds: dict[str, tuple[float, float]], step: float,
             rng: random.Random) -> dict[str, float]:
    out = dict(values)
    for name, (low, high) in bounds.items():
        if low > 0.0 and high / low >= LOG_SPAN and values[name] > 0.0:
            candidate = values[name] * math.exp(rng.gauss(0.0, step * math.log(10.0)))
        else:
            candidate = values[name] + rng.gauss(0.0, step * (high - low) / 4.0)
        out[name] = min(high, max(low, candidate))
    return out


@dataclass
class Descent:
    """What :func:`descend` found: the best set, its cost, the first cost, the threshold, and the history."""

    best: dict[str, float]
    best_cost: float
    initial_cost: float
    threshold: float | None
    trials: int
    history: list[tuple[int, float, float]]


def descend(evaluate: Callable[[list[dict[str, float]]], list[float]], start: dict[str, float],
            perturb: Callable[[dict[str, float], float, random.Random], dict[str, float]], *, max_trials: int,
            threshold: float | Callable[[float], float] | None = None, seed: int = 0, workers: int = 2,
            step: float = 0.5, progress: Callable[[int, int, float], None] | None = None) -> Descent:
    """The seeded random-direction descent (see the module docstring).

    ``evaluate`` costs a batch of parameter sets (on an engine);
    ``perturb(values, step, rng)`` draws one candidate around ``values``;
    ``threshold`` stops the search (a cost, or a function of the initial cost).
    """
    rng = random.Random(seed)
    initial = evaluate([dict(start)])[0]
    limit = threshold(initial) if callable(threshold) else threshold
    run = Descent(dict(start), initial, initial, limit, 1, [(1, initial, initial)])
    if progress:
        progress(1, max_trials, initial)
    while run.trials < max_trials and not (limit is not None and run.best_cost <= limit):
        batch = min(workers, max_trials - run.trials)
        candidates = [perturb(run.best, step, rng) for _ in range(batch)]
        improved = False
        for candidate, cost in zip(candidates, evaluate(candidates)):
            run.trials += 1
            if cost < run.best_cost:
                run.best, run.best_cost, improved = candidate, cost, True
            run.history.append((run.trials, cost, run.best_cost))
            if progress:
                progress(run.trials, max_trials, run.best_cost)
        if not improved:
            step *= 0.5
    return run


def search(profile_path: str, controller: str, start: dict[str, float], bounds: dict[str, tuple[float, float]],
           references: dict[str, float], *, max_trials: int = 30, threshold: float | None = None, seed: int = 0,
           workers: int = 2, step: float = 0.5, duration: float = 10.0,
           progress: Callable[[int, int, float], None] | None = None, engine=None) -> SearchResult:
    """Run the search from ``start``; ``engine`` (:class:`~rtctl.campaign.engine.Engine`) runs the trials."""
    from rtctl.campaign.engine import Engine

    refs = tuple(sorted(references.items()))
    engine = engine or Engine(inline=True)

    def evaluate(batch):
        return engine.map(trial_cost, [SearchTrial(profile_path, controller, tuple(sorted(values.items())), refs,
                                                   duration) for values in batch])

    run = descend(evaluate, start, lambda values, size, rng: _perturb(values, bounds, size, rng),
                  max_trials=max_trials, threshold=threshold, seed=seed, workers=workers, step=step,
                  progress=progress)
    stopped = "threshold" if threshold is not None and run.best_cost <= threshold else "max_trials"
    return SearchResult(controller, run.best, run.best_cost, run.initial_cost, run.trials, run.history, stopped)
