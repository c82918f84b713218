"""Run a campaign's trials on an engine, streaming rows into its results and reporting progress.

Trials already in the results (by id) are skipped, so an interrupted campaign
resumes where it stopped.  A trial that fails (an error, its time limit, a
worker that died every time it ran it) is a row with ``status`` failed and its
reason; nothing a trial does stops the campaign.  On Ctrl-C the finished rows
are written before the KeyboardInterrupt goes on.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass

from rtctl.campaign import metrics
from rtctl.campaign.engine import Engine, reason
from rtctl.campaign.results import ResultsWriter, finished_ids, schema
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


def default_output(campaign: Campaign) -> str:
    return os.path.join("results", f"{campaign.spec.name}.parquet")


def row_schema(campaign: Campaign):
    return schema(parameter_columns(campaign), metrics.columns(setup_of(campaign)))


def failed_row(trial: Trial, reason: str) -> dict:
    """The row of a trial that never returned (its worker died, the cluster lost it)."""
    return {"id": trial.id, "index": trial.index, "draw": trial.draw, "controller": trial.controller,
            "seed": trial.seed, **dict(trial.applied), **dict(trial.values), "status": "failed",
            "reason": reason}


def run_campaign(campaign: Campaign, trials: list[Trial], output: str, engine: Engine,
                 progress: Callable[[int, int, int], None] | None = None) -> Outcome:
    """Run the trials not yet in ``output``; ``progress(done, total, failed)`` after each one."""
    done = finished_ids(output)
    todo = [t for t in trials if t.id not in done]
    outcome = Outcome(total=len(trials), skipped=len(trials) - len(todo))
    writer = ResultsWriter(output, row_schema(campaign))
    if todo:
        engine.ship(user_files(campaign.profile))   # the profile's own modules, for workers on other machines
    try:
        for i, ok, value in engine.completed(run_trial, todo, keys=[f"trial-{t.id}" for t in todo]):
            row = value if ok else failed_row(todo[i], reason(value))
            writer.add(row)
            outcome.ran += 1
            outcome.failed += row["status"] == "failed"
            if progress:
                progress(outcome.ran, len(todo), outcome.failed)
    finally:
        writer.close()
    return outcome
