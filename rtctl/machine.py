"""The machine contract: what a machine package offers ``rtctl sim``, ``design``, ``report``, ``tune`` and ``campaign``.

A **machine** is one physical rig and everything rtctl knows about it beyond
its profile: the scenarios of its experiments and their tables, the design
report behind its controllers, the figures a campaign trial records on it, a
table for a data log, a tuning procedure.  rtctl's commands reach it only
through this contract, by the name a profile gives it::

    machine: cp1h-cart              # an entry point of the group rtctl.machines
    machine: my_rig.machine:RIG     # or a module:attribute / ./file.py:attribute reference

(:mod:`rtctl.plugins`, kind ``"machine"``; :func:`rtctl.plugins.machine_of`
finds a profile's).  The target is a :class:`Machine` instance, or a
:class:`Machine` subclass (built with no arguments).  Every
hook has a default meaning "this machine has none", so a package implements
only what it has; the three seed machines in :mod:`rtctl.machines` are
examples of each.

Hooks
-----
``experiments``
    ``{name: one line}``, in the order ``rtctl sim --all`` runs them.
``run(profile, name, controllers, options)``
    runs one experiment and returns an :class:`ExperimentResult` (``rtctl sim``).
``scenario(name, duration)``
    the :class:`Scenario` of an experiment a campaign spec names
    (``experiment:``): initial states and disturbances; ``None`` if the
    machine has no such scenario.
``report(profile)``, ``format_report(report)``
    the design report as a JSON-able mapping, and as text (``rtctl design``).
``metric_columns(profile)``, ``trial_metrics(result, setup, controller)``
    the extra columns a campaign trial fills on this machine (name -> ``"float"``,
    ``"bool"`` or ``"str"``), and their values for one trial, beyond the
    generic figures of :mod:`rtctl.campaign.metrics`.
``log_report(data, info)``
    a table for ``rtctl report`` of a log whose header names an experiment.
``tune(profile, controller, options, engine)``
    a tuning procedure (``rtctl tune``) returning a :class:`TuningOutcome`.

Implementations import their heavy modules inside the hooks, so naming a
machine costs a profile's start-up nothing; :class:`ModuleMachine` does that
for a package whose experiments, design report and campaign metrics are
modules of their own (the seed machines).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from rtctl.errors import ConfigError
from rtctl.profile.record import record


@record
class SimOptions:
    """Options of ``rtctl sim`` an experiment honours."""

    seed: int = 0
    duration: float | None = None
    progress: Callable[[int, int], None] | None = None


@dataclass
class ExperimentResult:
    """One experiment's outcome: the table as printed, its data, and the runs behind it."""

    title: str
    text: str
    data: dict[str, Any]
    ok: bool = True
    series: dict[str, Any] = field(default_factory=dict)


@record
class Scenario:
    """What one experiment does to the plant, as a campaign applies it.

    Attributes
    ----------
    initial
        Initial plant states, state -> SI value (over the profile's ``plant.initial``).
    disturbances
        :class:`~rtctl.profile.schema.Disturbance` values added to the profile's.
    """

    initial: Mapping[str, float] = field(default_factory=dict)
    disturbances: tuple = ()


@record
class TuneOptions:
    """What ``rtctl tune`` asks of a machine's tuning procedure.

    Attributes
    ----------
    max_trials
        Trials in all (k_max).
    threshold
        Stop when the best cost reaches this; ``None``: the procedure's own rule.
    start
        ``"seed"`` (the procedure's documented starting point) or ``"profile"`` (the profile's values).
    duration
        Simulated time per trial, s.
    error_unit
        Unit of the angle errors in the cost (``"rad"`` or ``"deg"``).
    seed
        Seed of the search's random directions.
    workers
        Candidates per round.
    progress
        Called as ``progress(done, total, best_cost)``.
    """

    max_trials: int = 30
    threshold: float | None = None
    start: str = "seed"
    duration: float = 10.0
    error_unit: str = "rad"
    seed: int = 0
    workers: int = 2
    progress: Callable[[int, int, float], None] | None = None


@record
class TuningOutcome:
    """What a tuning procedure found: the override to merge over the profile, and one line about the search."""

    override: dict[str, Any]
    summary: str


class Machine:
    """Base of a machine package's object; each hook's default says the machine has none (see the module)."""

    #: the machine's name (its entry-point name)
    name: str = ""
    #: one line for listings
    summary: str = ""

    @property
    def experiments(self) -> Mapping[str, str]:
        """Experiment name -> one line, in run order."""
        return {}

    def run(self, profile, name: str, controllers: list[str] | None, options: SimOptions) -> ExperimentResult:
        """Run experiment ``name`` on ``profile`` with ``controllers`` (``None``: the experiment's own)."""
        raise ConfigError(f"{profile.path}: machine {self.name!r} has no experiments")

    def scenario(self, name: str, duration: float) -> Scenario | None:
        """The initial states and disturbances of experiment ``name`` over ``duration`` s, or ``None``."""
        return None

    def report(self, profile) -> dict[str, Any]:
        """The design report behind ``profile``'s controllers (JSON-able)."""
        raise ConfigError(f"{profile.path}: machine {self.name!r} has no design report")

    def format_report(self, report: dict[str, Any]) -> str:
        """``report`` as text."""
        raise NotImplementedError

    def metric_columns(self, profile) -> dict[str, str]:
        """Campaign columns this machine adds, name -> ``"float"``, ``"bool"`` or ``"str"``."""
        return {}

    def trial_metrics(self, result, setup, controller: str) -> dict[str, Any]:
        """This machine's figures of one campaign trial (a subset of :meth:`metric_columns`)."""
        return {}

    def log_report(self, data: dict, info: dict) -> str | None:
        """A table for ``rtctl report`` of a log of one of this machine's experiments, or ``None``."""
        return None

    def tune(self, profile, controller: str, options: TuneOptions, engine) -> TuningOutcome:
        """Tune ``controller`` of ``profile`` in simulation; ``engine`` runs the trials."""
        raise ConfigError(f"{profile.path}: machine {self.name!r} has no tuning procedure")


class ModuleMachine(Machine):
    """A machine whose hooks are module-level names of its package's modules, imported on first use.

    Each ``*_module`` is a module name, absolute or relative to the module
    that defines the subclass (``".experiments"`` beside a package's
    ``__init__``); ``None``: the machine has none.
    """

    #: ``EXPERIMENTS`` (name -> one line) and ``run(profile, name, controllers, options)``
    experiments_module: str | None = None
    #: ``report(profile)`` and ``format_report(report)``
    design_module: str | None = None
    #: ``COLUMNS`` (name -> type) and ``trial_metrics(result, setup, controller)``
    metrics_module: str | None = None

    def _module(self, name: str | None):
        return importlib.import_module(name, type(self).__module__) if name else None

    @property
    def experiments(self) -> Mapping[str, str]:
        module = self._module(self.experiments_module)
        return module.EXPERIMENTS if module else {}

    def run(self, profile, name, controllers, options):
        module = self._module(self.experiments_module)
        if module is None:
            return super().run(profile, name, controllers, options)
        return module.run(profile, name, controllers, options)

    def report(self, profile):
        module = self._module(self.design_module)
        return module.report(profile) if module else super().report(profile)

    def format_report(self, report):
        return self._module(self.design_module).format_report(report)

    def metric_columns(self, profile):
        module = self._module(self.metrics_module)
        return dict(module.COLUMNS) if module else {}

    def trial_metrics(self, result, setup, controller):
        module = self._module(self.metrics_module)
        return module.trial_metrics(result, setup, controller) if module else {}
