"""Run a campaign's trials on an engine, streaming rows into its results and reporting progress.

Trials already in the results (by id) are skipped, so an interrupted campaign
resumes where it stopped.  A trial that fails (an error, its time limit, a
worker that died every time it ran it) is a row with ``status`` failed and its
reason; nothing a trial does stops the campaign.  On Ctrl-C the finished rows
are written before the KeyboardInterrupt goes on.  The campaign's rows (those
found in the results and those run) come back with the outcome, as the
results hold them, for the summary: the results are not read back at the end.
"""

from __future__ import annotations

import itertools
import os
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field

from rtctl.campaign import metrics
from rtctl.campaign.summary import rows_of
from rtctl.campaign.engine import Engine, reason
from rtctl.campaign.results import ResultsWriter, read_results, row_columns, stored
from rtctl.campaign.runner import run_trial
from rtctl.campaign.spec import Campaign
from rtctl.campaign.trials import Trial, parameter_columns, setup_of
from rtctl.plugins.files import user_files


@dataclass
class Outcome:
    """What one call of :func:`run_campaign` did."""

    total: int
    skipped: int
    ran: int = 0
    failed: int = 0
    #: every row of the campaign's trials, in trial order, as :func:`~rtctl.campaign.results.read_results` gives
    #: them (:func:`rtctl.campaign.summary.rows_of`)
    rows: list[dict] = field(default_factory=list)


def default_output(campaign: Campaign) -> str:
    return os.path.join("results", f"{campaign.spec.name}.parquet")


def columns_of(campaign: Campaign) -> dict[str, str]:
    """Column name -> kind of the campaign's rows (:func:`rtctl.campaign.results.row_columns`)."""
    return row_columns(parameter_columns(campaign), metrics.columns(setup_of(campaign)))


def failed_row(trial: Trial, reason: str) -> dict:
    """The row of a trial that never returned (its worker died, the cluster lost it)."""
    return {"id": trial.id, "index": trial.index, "draw": trial.draw, "controller": trial.controller,
            "seed": trial.seed, **dict(trial.applied), **dict(trial.values), "status": "failed",
            "reason": reason}


def run_campaign(campaign: Campaign, trials: Sequence[Trial], output: str, engine: Engine,
                 progress: Callable[[int, int, int], None] | None = None) -> Outcome:
    """Run the trials not yet in ``output``; ``progress(done, total, failed)`` after each one.

    The trials are read as the engine takes them (a lazy :class:`~rtctl.campaign.trials.Trials`
    stays lazy) and each row is handed to the results as it comes back; ``done``
    counts the trials found in ``output`` as they are passed, and the ones run.
    The outcome's ``rows`` are the rows found and run, each as the results hold
    it (:func:`~rtctl.campaign.results.stored`).
    """
    found = read_results(output)
    done = set() if found is None else set(found.column("id").to_pylist())
    outcome = Outcome(total=len(trials), skipped=0)
    flying: dict[int, Trial] = {}      # the engine's index of a trial handed to it -> the trial, until it returns
    handed = itertools.count()
    order: dict[str, int] = {}         # trial id -> its index, for every trial passed
    ran: list[dict] = []

    def todo() -> Iterator[Trial]:
        for trial in trials:
            order[trial.id] = trial.index
            if trial.id in done:
                outcome.skipped += 1
            else:
                flying[next(handed)] = trial
                yield trial

    columns = columns_of(campaign)
    writer = ResultsWriter(output, columns)
    engine.ship(user_files(campaign.profile))   # the profile's own modules, for workers on other machines
    try:
        for i, ok, value in engine.completed(run_trial, todo(), key=lambda t: f"trial-{t.id}"):
            trial = flying.pop(i)
            row = value if ok else failed_row(trial, reason(value))
            writer.add(row)
            ran.append(stored(row, columns))
            outcome.ran += 1
            outcome.failed += row["status"] == "failed"
            if progress:
                progress(outcome.skipped + outcome.ran, outcome.total, outcome.failed)
    finally:
        writer.close()
    outcome.rows = rows_of([*(found.to_pylist() if outcome.skipped else ()), *ran], order)
    return outcome
