"""A campaign's trials: a seeded, reproducible stream, each trial identified by its parameters and seed.

Draw ``d`` of a campaign takes its random numbers from
``numpy.random.default_rng([spec.seed, d])`` (PCG64 seeded through a
SeedSequence: the same numbers on every platform and in every process): first
the trial's simulation seed (sensor noise, link jitter and losses), then one
number per random sweep in the spec's order.  Every controller and every grid
point uses the same draws (common random numbers), so controllers are compared
on identical conditions.  The trials are ordered draw by draw, so a campaign cut
short has covered every controller and grid point about equally.

A trial's ``id`` is a hash of what decides its result: the profile file's
text, the spec's fixed settings, the controller, the parameter values and the
seed.  Results are keyed by it, so a rerun skips finished trials.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from rtctl.campaign.spec import Balance, Campaign
from rtctl.profile.schema import Disturbance, Profile

SEED_RANGE = 2 ** 31


@dataclass(frozen=True)
class Setup:
    """What all trials of one campaign share (shipped with each trial; a few kB)."""

    key: str
    profile: Profile
    duration: float
    time_limit: float
    initial: tuple[tuple[str, float], ...]
    disturbances: tuple[Disturbance, ...]
    experiment: str | None
    balance: Balance | None
    references: tuple[tuple[str, float], ...]
    settle: tuple[tuple[str, float], ...] = ()


@dataclass(frozen=True)
class Trial:
    """One closed-loop run: a controller, its parameters, what they set, and a seed.

    ``values`` holds one value per sweep (by the sweep's key: SI, or the
    factor of a sweep with ``targets``); ``applied`` the absolute SI value of
    every target the sweeps set.
    """

    index: int
    draw: int
    controller: str
    values: tuple[tuple[str, float], ...]
    applied: tuple[tuple[str, float], ...]
    seed: int
    setup: Setup

    @cached_property
    def id(self) -> str:
        text = json.dumps([self.setup.key, self.controller, [[k, repr(v)] for k, v in self.applied], self.seed])
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def setup_of(campaign: Campaign) -> Setup:
    """The shared part of every trial of ``campaign``."""
    spec = campaign.spec
    initial = dict(spec.initial or {})
    disturbances = campaign.disturbances
    if spec.experiment is not None:
        scene = campaign.machine.scenario(spec.experiment, spec.duration)
        for state, value in scene.initial.items():
            initial.setdefault(state, value)
        disturbances += tuple(scene.disturbances)
    balance = campaign.balance
    settle = tuple(sorted((spec.settle or {}).items()))
    fixed = {"duration": spec.duration, "initial": sorted(initial.items()), "experiment": spec.experiment,
             "disturbances": [dataclasses.asdict(d) for d in disturbances],
             "balance": dataclasses.asdict(balance) if balance is not None else None,
             "references": sorted((spec.references or {}).items())}
    if settle:
        fixed["settle"] = settle
    key = hashlib.sha256((campaign.profile_text + json.dumps(fixed, default=repr)).encode()).hexdigest()[:16]
    return Setup(key, campaign.profile, spec.duration, spec.time_limit, tuple(sorted(initial.items())),
                 disturbances, spec.experiment, balance, tuple(sorted((spec.references or {}).items())), settle)


def nominal(setup: Setup, controller: str, target: str) -> float:
    """The profile's value of ``target`` for ``controller`` (relative draws multiply it)."""
    profile = setup.profile
    head, _, name = target.partition(".")
    if head == "plant":
        return float(getattr(profile.plant.params, name))
    if head == "initial":
        return float((profile.plant.initial or {}).get(name, 0.0))
    if head == "noise":
        return next(c.noise for c in profile.io.inputs if c.name == name)
    if head == "controller":
        return float(getattr(profile.controllers[controller].params, name))
    if head == "link":
        return 0.0
    index, field = target.removeprefix("disturbances[").split("].")
    return float(getattr(setup.disturbances[int(index)], field))


def parameter_columns(campaign: Campaign) -> list[str]:
    """Result columns of the parameters: each sweep's key, then the targets only linked sweeps set."""
    names = [s.target for s in campaign.sweeps]
    for sweep in campaign.sweeps:
        names += [t for t, _ in sweep.scales if t not in names]
    return names


def expand(campaign: Campaign, trials: int | None = None) -> list[Trial]:
    """Every trial of ``campaign`` (``trials`` overrides the spec's draws per grid point), in run order."""
    setup = setup_of(campaign)
    count = campaign.spec.trials if trials is None else trials
    grids = [s for s in campaign.sweeps if s.draw.kind == "grid"]
    randoms = [s for s in campaign.sweeps if s.draw.kind in ("uniform", "normal")]
    fixed = [s for s in campaign.sweeps if s.draw.kind == "value"]
    out: list[Trial] = []
    for d in range(count):
        rng = np.random.default_rng([campaign.spec.seed, d])
        seed = int(rng.integers(SEED_RANGE))
        drawn = {}
        for sweep in randoms:
            if sweep.draw.kind == "uniform":
                drawn[sweep.target] = float(rng.uniform(*sweep.draw.uniform))
            else:
                drawn[sweep.target] = float(rng.normal(*sweep.draw.normal))
        for cell in itertools.product(*(s.draw.grid for s in grids)):
            numbers = {**drawn, **{s.target: s.draw.value for s in fixed},
                       **{s.target: float(v) for s, v in zip(grids, cell)}}
            for controller in campaign.controllers:
                values, applied = [], {}
                for sweep in campaign.sweeps:
                    number = numbers[sweep.target]
                    for target, exponent in sweep.scales:
                        if sweep.draw.relative:
                            base = applied.get(target, nominal(setup, controller, target))
                            applied[target] = float(base * number ** exponent)
                        else:
                            applied[target] = float(number)
                    values.append((sweep.target, applied[sweep.target] if sweep.scales == ((sweep.target, 1.0),)
                                   else float(number)))
                out.append(Trial(len(out), d, controller, tuple(values), tuple(applied.items()), seed, setup))
    return out
