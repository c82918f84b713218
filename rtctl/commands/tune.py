"""``rtctl tune --profile quanser-rip --controller afo-lqr``: the machine's tuning procedure in simulation.

The procedure is the profile's machine's (the ``tune`` hook of
:mod:`rtctl.machine`; quanser-rip's is seed 002's search, section II-C, in
:mod:`rtctl.machines.quanser_rip.tuning`).  The result is written as a
profile override (``--output FILE``).  With ``--search NAME=LOW:HIGH`` (and
``--reference SIGNAL=VALUE``) any profile's controller is searched instead,
machine or none: :mod:`rtctl.campaign.search`.  The override is a YAML mapping ``controllers: {NAME:
{params: {...}}}`` that ``load_profile(name, overrides=...)`` merges over the
profile.
"""

from __future__ import annotations

import argparse
import math
import sys

import yaml

from rtctl.commands.arguments import seconds
from rtctl.errors import ConfigError
from rtctl.log.progress import Progress
from rtctl.machine import TuneOptions, TuningOutcome
from rtctl.plugins import require_machine
from rtctl.profile.loader import load_profile
from rtctl.scan.session import check_duration


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--profile", required=True)
    parser.add_argument("--controller", required=True,
                        help="controller to tune (quanser-rip: kind lqr, fo-lqr or afo-lqr)")
    parser.add_argument("--max-trials", type=int, default=30, help="k_max, trials in all (seed: 30)")
    parser.add_argument("--threshold", type=float,
                        help="stop when J_e,min reaches this (default: 0.01 x the initial cost, as the seed)")
    parser.add_argument("--start", choices=("seed", "profile"), default="seed",
                        help="seed: S = 1, M = diag(1,1,1,1) (section II-C); profile: the profile's values")
    parser.add_argument("--duration", type=seconds, default=10.0, help="trial length, s (seed: 10)")
    parser.add_argument("--error-unit", choices=("rad", "deg"), default="rad", help="unit of e in J_e")
    parser.add_argument("--seed", type=int, default=0, help="seed of the search's random directions")
    parser.add_argument("--workers", type=int,
                        help="candidates per round, run in parallel on that many worker processes of this machine "
                             "(default 2; with --scheduler: the cluster's worker threads)")
    parser.add_argument("--scheduler", metavar="tcp://HOST:8786", help="run the trials on this Dask cluster")
    parser.add_argument("--inline", action="store_true", help="run the trials in this process")
    parser.add_argument("--output", metavar="FILE", help="write the override YAML here (default: stdout)")
    parser.add_argument("--search", action="append", metavar="NAME=LOW:HIGH",
                        help="any profile: search this controller parameter in [LOW, HIGH] (SI; repeatable) "
                             "instead of the machine's procedure")
    parser.add_argument("--reference", action="append", metavar="SIGNAL=VALUE",
                        help="with --search: the cost is the integral of the squared error of this state or "
                             "input channel from VALUE (SI; repeatable)")


def main(args: argparse.Namespace) -> int:
    from rtctl.campaign.engine import Engine

    profile = load_profile(args.profile)
    profile.controller_config(args.controller)
    check_duration(profile, args.duration, "--duration")
    if args.max_trials < 1 or (args.workers is not None and args.workers < 1):
        raise ConfigError("--max-trials and --workers: expected >= 1")
    if args.reference and not args.search:
        raise ConfigError("--reference goes with --search")
    if args.search:
        from rtctl.campaign.search import check_search

        bounds = {name: (low, high) for name, (low, high) in (_pair("--search", t, ranged=True) for t in args.search)}
        references = dict(_pair("--reference", t) for t in args.reference or ())
        start = check_search(profile, args.controller, bounds, references)
        machine = None
    else:
        machine = require_machine(profile, "rtctl tune (its machine's tuning procedure, or --search)")
    bar = Progress(label=f"tune {args.controller}", stream=sys.stderr)

    def progress(done: int, total: int, best: float) -> None:
        bar.label = f"tune {args.controller} best cost {best:.6g}"
        bar(done, total)

    with Engine(scheduler=args.scheduler, workers=args.workers or 2, inline=args.inline) as engine:
        options = TuneOptions(max_trials=args.max_trials, threshold=args.threshold, start=args.start,
                              duration=args.duration, error_unit=args.error_unit, seed=args.seed,
                              workers=args.workers or (engine.parallelism if args.scheduler else 2),
                              progress=progress)
        if machine is None:
            outcome = _search(profile, args, start, bounds, references, options, engine)
        else:
            outcome = machine.tune(profile, args.controller, options, engine)
    bar.close()
    text = yaml.safe_dump(outcome.override, sort_keys=False)
    summary = (f"# rtctl tune --profile {profile.name} --controller {args.controller} --seed {args.seed}: "
               f"{outcome.summary}\n")
    if args.output:
        with open(args.output, "w", encoding="utf-8") as handle:
            handle.write(summary + text)
        print(f"{summary.strip()}\noverride written to {args.output}")
    else:
        print(summary + text, end="")
    return 0


def _pair(flag: str, text: str, ranged: bool = False):
    """``NAME=VALUE`` (or ``NAME=LOW:HIGH``) as (name, float) or (name, (low, high)); one line if malformed."""
    name, _, value = text.partition("=")
    try:
        numbers = tuple(float(v) for v in value.split(":"))
    except ValueError:
        numbers = ()
    if not name or len(numbers) != (2 if ranged else 1) or not all(math.isfinite(v) for v in numbers):
        raise ConfigError(f"{flag} {text!r}: expected {'NAME=LOW:HIGH' if ranged else 'SIGNAL=VALUE'} "
                          "with finite SI numbers")
    return name, (numbers if ranged else numbers[0])


def _search(profile, args, start, bounds, references, options: TuneOptions, engine) -> TuningOutcome:
    from rtctl.campaign.search import search

    result = search(profile.path, args.controller, start, bounds, references, max_trials=options.max_trials,
                    threshold=options.threshold, seed=options.seed, workers=options.workers,
                    duration=options.duration, progress=options.progress, engine=engine)
    return TuningOutcome(result.override(), f"{result.trials} trials, J {result.initial_cost:.6g} -> "
                                            f"{result.best_cost:.6g} (stopped by {result.stopped_by})")
