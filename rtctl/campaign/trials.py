"""A campaign's trials: a seeded, reproducible stream, each trial identified by its parameters and seed.

Draw ``d`` of a campaign takes its random numbers from
``numpy.random.default_rng([spec.seed, d])`` (PCG64 seeded through a
SeedSequence: the same numbers on every platform and in every process): first
the trial's simulation seed (sensor noise, link jitter and losses), then one
number per random sweep in the spec's order.  Every controller and every grid
point uses the same draws (common random numbers), so controllers are compared
on identical conditions.  The trials are ordered draw by draw, so a campaign cut
short has covered every controller and grid point about equally.  The
stream is built lazily (:class:`Trials`): a campaign of 100 000 trials holds
one at a time, and its first trial starts at once.

A trial's ``id`` is a hash of what decides its result: the profile file's
text, the spec's fixed settings, the controller, the parameter values and the
seed.  Results are keyed by it, so a rerun skips finished trials.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from rtctl.campaign.spec import Balance, Campaign
from rtctl.errors import ConfigError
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


class Trials(Sequence[Trial]):
    """Every trial of a campaign in run order, each built when it is asked for (none is kept).

    ``draws`` random draws x the grid points x the controllers; trial ``i`` is
    draw ``i // (points x controllers)``.  Raises ConfigError, before any trial
    is built, for more than the spec's ``max_trials``.
    """

    def __init__(self, campaign: Campaign, draws: int) -> None:
        self.campaign = campaign
        self.draws = draws
        self.grids = [s for s in campaign.sweeps if s.draw.kind == "grid"]
        self.randoms = [s for s in campaign.sweeps if s.draw.kind in ("uniform", "normal")]
        self.fixed = [s for s in campaign.sweeps if s.draw.kind == "value"]
        self.points = math.prod(len(s.draw.grid) for s in self.grids)
        self.per_draw = self.points * len(campaign.controllers)
        total, limit = draws * self.per_draw, campaign.spec.max_trials
        if total > limit:
            raise ConfigError(f"{campaign.path}: expected at most {limit} trials (max_trials, --max-trials), found "
                              f"{total} ({draws} draws x {self.points} grid points x {len(campaign.controllers)} "
                              "controllers)")
        self.setup = setup_of(campaign)

    def __len__(self) -> int:
        return self.draws * self.per_draw

    def __getitem__(self, index: int | slice) -> Trial | list[Trial]:
        if isinstance(index, slice):
            return [self[i] for i in range(*index.indices(len(self)))]
        if not -len(self) <= index < len(self):
            raise IndexError(index)
        index %= len(self)
        draw, rest = divmod(index, self.per_draw)
        point, controller = divmod(rest, len(self.campaign.controllers))
        cell = []
        for sweep in reversed(self.grids):        # itertools.product order: the last grid varies fastest
            point, k = divmod(point, len(sweep.draw.grid))
            cell.append(sweep.draw.grid[k])
        return self._trial(index, draw, self._drawn(draw), tuple(reversed(cell)), self.campaign.controllers[controller])

    def __iter__(self) -> Iterator[Trial]:
        index = 0
        for d in range(self.draws):
            drawn = self._drawn(d)
            for cell in itertools.product(*(s.draw.grid for s in self.grids)):
                for controller in self.campaign.controllers:
                    yield self._trial(index, d, drawn, cell, controller)
                    index += 1

    def _drawn(self, d: int) -> tuple[int, dict[str, float]]:
        """Draw ``d``'s simulation seed and random sweep values."""
        rng = np.random.default_rng([self.campaign.spec.seed, d])
        seed = int(rng.integers(SEED_RANGE))
        drawn = {}
        for sweep in self.randoms:
            if sweep.draw.kind == "uniform":
                drawn[sweep.target] = float(rng.uniform(*sweep.draw.uniform))
            else:
                drawn[sweep.target] = float(rng.normal(*sweep.draw.normal))
        return seed, drawn

    def _trial(self, index: int, d: int, drawn: tuple[int, dict[str, float]], cell: tuple, controller: str) -> Trial:
        seed, numbers = drawn
        numbers = {**numbers, **{s.target: s.draw.value for s in self.fixed},
                   **{s.target: float(v) for s, v in zip(self.grids, cell)}}
        values, applied = [], {}
        for sweep in self.campaign.sweeps:
            number = numbers[sweep.target]
            for target, exponent in sweep.scales:
                if sweep.draw.relative:
                    base = applied.get(target, nominal(self.setup, controller, target))
                    applied[target] = float(base * number ** exponent)
                else:
                    applied[target] = float(number)
            values.append((sweep.target, applied[sweep.target] if sweep.scales == ((sweep.target, 1.0),)
                           else float(number)))
        return Trial(index, d, controller, tuple(values), tuple(applied.items()), seed, self.setup)


def expand(campaign: Campaign, trials: int | None = None) -> Trials:
    """Every trial of ``campaign`` (``trials`` overrides the spec's draws per grid point), in run order, built lazily."""
    return Trials(campaign, campaign.spec.trials if trials is None else trials)
