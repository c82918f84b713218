"""``rtctl tune --profile quanser-rip --controller afo-lqr``: the machine's tuning procedure in simulation.

The procedure is the profile's machine's (the ``tune`` hook of
:mod:`rtctl.machine`; quanser-rip's is seed 002's search, section II-C, see
:mod:`rtctl.machines.quanser_rip.tuning`).  The result is written as a profile override (``--output FILE``): a YAML mapping
``controllers: {NAME: {params: {...}}}`` that ``load_profile(name,
overrides=...)`` merges over the profile.
"""

from __future__ import annotations

import argparse
import sys

import yaml

from rtctl.commands.arguments import seconds
from rtctl.errors import ConfigError
from rtctl.log.progress import Progress
from rtctl.machine import TuneOptions, require_machine
from rtctl.profile.loader import load_profile


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--profile", required=True)
    parser.add_argument("--controller", required=True, help="controller to tune (quanser-rip: kind lqr, fo-lqr or afo-lqr)")
    parser.add_argument("--max-trials", type=int, default=30, help="k_max, trials in all (seed: 30)")
    parser.add_argument("--threshold", type=float,
                        help="stop when J_e,min reaches this (default: 0.01 x the initial cost, as the seed)")
    parser.add_argument("--start", choices=("seed", "profile"), default="seed",
                        help="seed: S = 1, M = diag(1,1,1,1) (section II-C); profile: the profile's values")
    parser.add_argument("--duration", type=seconds, default=10.0, help="trial length, s (seed: 10)")
    parser.add_argument("--error-unit", choices=("rad", "deg"), default="rad", help="unit of e in J_e")
    parser.add_argument("--seed", type=int, default=0, help="seed of the search's random directions")
    parser.add_argument("--workers", type=int,
                        help="candidates per round, run in parallel on a Dask LocalCluster of that many worker "
                             "processes (default 2; with --scheduler: the cluster's worker threads)")
    parser.add_argument("--scheduler", metavar="tcp://HOST:8786", help="run the trials on this Dask cluster")
    parser.add_argument("--inline", action="store_true", help="run the trials in this process")
    parser.add_argument("--output", metavar="FILE", help="write the override YAML here (default: stdout)")


def main(args: argparse.Namespace) -> int:
    from rtctl.campaign.engine import Engine

    profile = load_profile(args.profile)
    profile.controller_config(args.controller)
    machine = require_machine(profile, "rtctl tune (its machine's tuning procedure)")
    if args.max_trials < 1 or (args.workers is not None and args.workers < 1):
        raise ConfigError("--max-trials and --workers: expected >= 1")
    bar = Progress(label=f"tune {args.controller}", stream=sys.stderr)

    def progress(done: int, total: int, best: float) -> None:
        bar.label = f"tune {args.controller} best cost {best:.6g}"
        bar(done, total)

    with Engine(scheduler=args.scheduler, workers=args.workers or 2, inline=args.inline) as engine:
        options = TuneOptions(max_trials=args.max_trials, threshold=args.threshold, start=args.start,
                              duration=args.duration, error_unit=args.error_unit, seed=args.seed,
                              workers=args.workers or (engine.parallelism if args.scheduler else 2),
                              progress=progress)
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
