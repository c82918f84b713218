"""``rtctl campaign SPEC.yaml``: a robustness campaign or parameter sweep on worker processes or Dask.

Loads and validates the spec, expands its trials, runs those not yet in the
results (``--output``, default ``results/NAME.parquet``) on worker processes of
this machine (``--workers``, default one per core), on an existing Dask cluster
(``--scheduler tcp://HOST:8786``) or in this process (``--inline``), with a
progress bar; then prints the summary (success rate per controller, the worst
cases and the ``rtctl sim`` command that reruns each) and writes the figures.
Exit 0 when every trial ran (whatever it scored), 1 when some failed to run,
2 for a bad spec or flag, 130 after Ctrl-C (the finished rows are kept; rerun
to resume).
"""

from __future__ import annotations

import argparse
import atexit
import gc
import os
import sys
import time

from rtctl.commands.arguments import check_writable, whole
from rtctl.errors import ConfigError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("spec", metavar="SPEC.yaml", help="campaign spec (see campaigns/ and docs/campaigns.md)")
    parser.add_argument("--output", metavar="DIR.parquet", help="results (default results/NAME.parquet)")
    parser.add_argument("--trials", type=int, help="random draws per grid point and controller (over the spec's)")
    parser.add_argument("--controller", action="append", help="controller(s) to run (over the spec's; repeatable)")
    parser.add_argument("--duration", help="simulated time per trial, e.g. '10 s' (over the spec's)")
    parser.add_argument("--seed", type=int, help="seed of the campaign's draws (over the spec's)")
    parser.add_argument("--time-limit", help="wall time per trial before it is stopped as failed, e.g. '60 s'")
    engine = parser.add_mutually_exclusive_group()
    engine.add_argument("--workers", type=int, help="worker processes on this machine (default: one per core)")
    engine.add_argument("--scheduler", metavar="tcp://HOST:8786", help="run on this Dask scheduler's cluster")
    engine.add_argument("--inline", action="store_true", help="run in this process, one trial after the other")
    parser.add_argument("--figures", metavar="PREFIX", help="figure files PREFIX-success.png, PREFIX-metrics.png "
                        "(default: beside the results)")
    parser.add_argument("--no-figures", action="store_true", help="do not draw figures")
    parser.add_argument("--worst", type=whole(0), default=3, help="worst cases listed per controller")
    parser.add_argument("--max-trials", type=whole(1), help="the most trials it may have (over the spec's max_trials, "
                        "default 100000)")
    parser.add_argument("--max-memory", metavar="SIZE", help="the most memory its estimate may reach, e.g. '4 GiB' "
                        "(over the spec's max_memory; default half of this machine's)")


def freeze_at_exit() -> None:
    """Python's collections at exit walk every object the campaign left (numpy, pyarrow, the rows): 20 ms on this
    2-core VM after the summary is printed, for memory the OS frees anyway.  Frozen (``gc.freeze``) they are not
    walked.  Called at exit (an ``atexit`` handler), so that a test or a notebook calling :func:`main` in its own
    process freezes nothing while that process runs on."""
    gc.freeze()


def main(args: argparse.Namespace) -> int:
    atexit.unregister(freeze_at_exit)       # once, however often a process calls this
    atexit.register(freeze_at_exit)
    # Python's recipe for a parent that forks without exec (the gc docs): no collections while it starts (its imports,
    # the spec, the design: some 60 young-generation collections of objects that all stay, 6-10 ms of CPU before the
    # first trial), then what the worker processes inherit frozen, out of their collections and this process's
    collecting = gc.isenabled()
    gc.disable()
    try:
        return _campaign(args, collecting)
    finally:
        if collecting:
            gc.enable()


def _campaign(args: argparse.Namespace, collecting: bool) -> int:
    from rtctl.campaign.engine import Engine

    if args.trials is not None and args.trials < 1:
        raise ConfigError(f"--trials: expected >= 1, found {args.trials}")
    engine = Engine(scheduler=args.scheduler, workers=args.workers, inline=args.inline)
    from rtctl.campaign import summary
    from rtctl.campaign.execute import default_output, run_campaign
    from rtctl.campaign.results import check_results_path, read_results
    from rtctl.campaign.size import check_memory
    from rtctl.campaign.spec import load_campaign
    from rtctl.campaign.trials import expand
    from rtctl.log.progress import Progress

    overrides = {key: value for key, value in (("controllers", args.controller), ("duration", args.duration),
                                               ("seed", args.seed), ("time_limit", args.time_limit),
                                               ("max_trials", args.max_trials), ("max_memory", args.max_memory))
                 if value is not None}
    campaign = load_campaign(args.spec, overrides)
    trials = expand(campaign, args.trials)
    output = args.output or default_output(campaign)
    check_results_path(output)  # the outputs before the first trial, not after the run
    if args.figures and not args.no_figures:
        for suffix in ("-success.png", "-metrics.png"):
            check_writable("--figures", args.figures + suffix)
    check_memory(campaign, len(trials), engine.local_workers)
    bar = Progress(label=campaign.spec.name, stream=sys.stderr)

    def progress(done: int, total: int, failed: int) -> None:
        bar.label = f"{campaign.spec.name} ({failed} failed)" if failed else campaign.spec.name
        bar(done, total)

    started = time.monotonic()
    interrupted = False
    with engine:            # a scheduler is connected to here, once the spec and the outputs are checked
        frozen = engine.pool is not None and not gc.get_freeze_count()
        if frozen:          # the worker processes are forked at the first trial
            gc.freeze()
        if collecting:
            gc.enable()
        print(f"campaign {campaign.spec.name}: {len(trials)} trials of {campaign.spec.duration:g} s "
              f"({', '.join(campaign.controllers)}) on {campaign.profile.name}, {engine.describe()}; "
              f"results {output}", file=sys.stderr)
        try:
            outcome = run_campaign(campaign, trials, output, engine, progress)
        except KeyboardInterrupt:
            interrupted = True
        finally:
            bar.close()
            if frozen:      # forked: this process's objects back in its collections (a test, a notebook runs on)
                gc.unfreeze()
    if interrupted:
        found = read_results(output)
        rows = summary.rows_of(found.to_pylist() if found is not None else (), {t.id: t.index for t in trials})
        print(f"interrupted: {len(rows)} of {len(trials)} trials are in {output}; run the same command again "
              f"to resume", file=sys.stderr)
        return 130
    rows = outcome.rows
    elapsed = time.monotonic() - started
    print(f"{outcome.ran} trials run in {elapsed:.1f} s ({outcome.skipped} already in {output}), "
          f"{outcome.failed} failed to run")
    print(summary.table(campaign, rows, args.spec, args.worst))
    if not args.no_figures and rows:
        prefix = args.figures or os.path.splitext(output.rstrip("/"))[0]
        for path in summary.figures(campaign, rows, prefix):
            print(f"figure written to {path}")
    return 1 if any(r["status"] == "failed" for r in rows) else 0
