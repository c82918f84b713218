"""Run one trial: the worker side of a campaign.

The controller is designed once per distinct configuration (profile, spec
settings, controller and its swept parameters) and kept in a per-process cache
(:func:`design`); each trial then runs a fresh copy of that never-scanned
program, so the set-up (imports, profile, design, Kalman and filter
coefficients) is paid once per worker, not per trial, and not at all in a
worker process forked after the command's memory estimate designed it.  The program is designed
on the profile's nominal plant; the trial's plant carries the drawn parameter
errors, as a controller designed on a datasheet meets the real machine.

Each trial's run is freed when it ends (its housekeepers, the recorder and
the time limit, let go of its executor, so no reference cycle waits for the
garbage collector), so a worker holds one trial's recorded run at a time.

A trial never raises: an error (a drawn value out of a parameter's range, a
controller that cannot be designed, a bug) or its wall-time limit ends it as a
failed row with the reason.
"""

from __future__ import annotations

import copy
import dataclasses
import os
import socket
import time
from collections import OrderedDict
from typing import Any

from rtctl.campaign.metrics import trial_metrics
from rtctl.campaign.trials import Setup, Trial
from rtctl.plant.parameters import check_value
from rtctl.scan.runtime import build_program
from rtctl.scan.session import SimulationResult, simulate
from rtctl.transports.sim import LinkImpairment

CACHE_SIZE = 16
_CACHE: OrderedDict[tuple, tuple[Any, Any, bool]] = OrderedDict()
#: cycles between two looks at the wall clock
LIMIT_CHECK_CYCLES = 256


class TimeLimit:
    """Housekeeper that stops a run once it has taken more than ``limit`` s of wall time."""

    def __init__(self, limit: float) -> None:
        self.limit = limit
        self.exceeded = False

    def start(self, executor) -> None:
        self.executor = executor
        self.deadline = time.perf_counter() + self.limit

    def on_cycle(self, n: int, t: float, image, program) -> None:
        if n % LIMIT_CHECK_CYCLES == 0 and time.perf_counter() > self.deadline:
            self.exceeded = True
            self.executor.request_stop("time limit")

    def stop(self) -> None:
        self.executor = None    # the run is over: hold its executor no longer (run_trial frees it)


def design(setup: Setup, controller: str, tuned: tuple[tuple[str, float], ...] = ()):
    """(profile with the controller parameters ``tuned``, its never-scanned program, whether it can be copied).

    Designed once per configuration and kept in this process's cache.  A
    program that cannot be copied holds a solver handle (the MPC's DAQP
    model): each trial then builds its own.  The campaign command's memory
    estimate asks here for each controller's design before the worker
    processes are forked, so they inherit it and their first trial designs
    nothing (:func:`rtctl.campaign.size.signals_per_cycle`).
    """
    key = (setup.key, controller, tuned)
    if key in _CACHE:
        _CACHE.move_to_end(key)
        return _CACHE[key]
    profile = setup.profile
    if tuned:
        config = profile.controllers[controller]
        params = config.params
        for name, value in tuned:
            check_value(type(params), name, value)
        config = dataclasses.replace(config, params=dataclasses.replace(params, **dict(tuned)))
        profile = dataclasses.replace(profile, controllers={**profile.controllers, controller: config})
    pristine = build_program(profile, controller)
    try:
        copy.deepcopy(pristine)
        copyable = True
    except TypeError:           # holds a solver handle that cannot be copied (the MPC's DAQP model)
        copyable = False
    _CACHE[key] = (profile, pristine, copyable)
    while len(_CACHE) > CACHE_SIZE:
        _CACHE.popitem(last=False)
    return profile, pristine, copyable


def prepared(trial: Trial):
    """(profile with the trial's controller parameters, a fresh program), designed once per configuration."""
    tuned = tuple((k.removeprefix("controller."), v) for k, v in trial.applied if k.startswith("controller."))
    profile, pristine, copyable = design(trial.setup, trial.controller, tuned)
    program = copy.deepcopy(pristine) if copyable else build_program(profile, trial.controller)
    return profile, program


def plant_of(profile, trial: Trial):
    """``profile`` with the trial's plant parameters, sensor noise and disturbances applied."""
    values = dict(trial.applied)
    params = profile.plant.params
    changes = {k.removeprefix("plant."): v for k, v in values.items() if k.startswith("plant.")}
    for name, value in changes.items():
        check_value(type(params), name, value)
    noise = {k.removeprefix("noise."): v for k, v in values.items() if k.startswith("noise.")}
    for name, value in noise.items():
        if value < 0.0:
            raise ValueError(f"noise.{name}: expected a std dev >= 0, found {value}")
    inputs = tuple(dataclasses.replace(c, noise=noise[c.name]) if c.name in noise else c for c in profile.io.inputs)
    plant = dataclasses.replace(profile.plant, params=dataclasses.replace(params, **changes),
                                disturbances=disturbances_of(trial))
    return dataclasses.replace(profile, plant=plant, io=dataclasses.replace(profile.io, inputs=inputs))


def disturbances_of(trial: Trial) -> tuple:
    """The trial's disturbances: the campaign's, with swept fields replaced."""
    disturbances = list(trial.setup.disturbances)
    for target, value in trial.applied:
        if target.startswith("disturbances["):
            index, field = target.removeprefix("disturbances[").split("].")
            disturbances[int(index)] = dataclasses.replace(disturbances[int(index)], **{field: value})
    return tuple(disturbances)


def link_of(trial: Trial) -> LinkImpairment | None:
    values = {k.removeprefix("link."): v for k, v in trial.applied if k.startswith("link.")}
    if not values:
        return None
    for name, value in values.items():
        if value < 0.0 or (name == "drop" and value > 1.0):
            raise ValueError(f"link.{name}: expected a value in [0, {'1' if name == 'drop' else 'inf'}], found {value}")
    return LinkImpairment(seed=trial.seed, **values)


def simulate_trial(trial: Trial, limit: TimeLimit | None = None, built=None) -> SimulationResult:
    """The trial's closed-loop run on the simulated clock (raises for invalid drawn values).

    ``built`` is what :func:`prepared` returned for this trial (default: asked for here).
    """
    profile, program = built or prepared(trial)
    initial = dict(trial.setup.initial)
    initial.update({k.removeprefix("initial."): v for k, v in trial.applied if k.startswith("initial.")})
    return simulate(plant_of(profile, trial), trial.controller, duration=trial.setup.duration, initial=initial,
                    seed=trial.seed, program=program, link=link_of(trial), housekeepers=(limit,) if limit else ())


def simulate_run(arguments: dict[str, Any]) -> SimulationResult:
    """``simulate(**arguments)`` (for experiments that hand their repeated runs to the engine)."""
    return simulate(**arguments)


def run_trial(trial: Trial) -> dict[str, Any]:
    """One row: the trial's identity, parameters, seed, status, metrics and timings."""
    row: dict[str, Any] = {"id": trial.id, "index": trial.index, "draw": trial.draw,
                           "controller": trial.controller, "seed": trial.seed, **dict(trial.applied), **dict(trial.values),
                           "worker": f"{socket.gethostname()}:{os.getpid()}"}
    started = time.perf_counter()
    limit = TimeLimit(trial.setup.time_limit)
    try:
        built = prepared(trial)
        row["setup_s"] = time.perf_counter() - started
        ran = time.perf_counter()
        result = simulate_trial(trial, limit, built)
        row["sim_s"] = time.perf_counter() - ran
        if limit.exceeded:
            row.update(status="failed", reason=f"time limit {trial.setup.time_limit:g} s exceeded at "
                                               f"t = {result.t[-1] if len(result.t) else 0.0:.3f} s simulated")
        else:
            row.update(status="ok", reason=None, **trial_metrics(result, trial.setup, trial.controller))
    except Exception as exc:  # a trial never stops the campaign: its error is its result
        row.update(status="failed", reason=f"{type(exc).__name__}: {exc}".splitlines()[0])
    row["wall_s"] = time.perf_counter() - started
    return row
