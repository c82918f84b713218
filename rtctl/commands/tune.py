"""``rtctl tune --profile quanser-rip --controller afo-lqr``: seed 002's parameter search in simulation.

See :mod:`rtctl.machines.quanser_rip.tuning` for the cost, the bounds and the search.  The
result is written as a profile override (``--output FILE``): a YAML mapping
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
from rtctl.profile.loader import load_profile


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--profile", required=True)
    parser.add_argument("--controller", required=True, help="controller to tune (kind lqr, fo-lqr or afo-lqr)")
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
    from rtctl.machines.quanser_rip.tuning import SEARCHED, SEED_START, tune

    profile = load_profile(args.profile)
    config = profile.controller_config(args.controller)
    if config.kind not in SEARCHED:
        raise ConfigError(f"--controller {args.controller!r}: expected a controller of kind "
                          f"{', '.join(SEARCHED)}, found kind {config.kind!r}")
    if args.max_trials < 1 or (args.workers is not None and args.workers < 1):
        raise ConfigError("--max-trials and --workers: expected >= 1")
    p = config.params
    current = dict(zip(("q_alpha", "q_theta", "q_alpha_rate", "q_theta_rate"), p.state_weights),
                   input_weight=p.input_weight, arm_order=p.arm_order, pendulum_order=p.pendulum_order,
                   arm_order_rate=p.arm_order_rate, pendulum_order_rate=p.pendulum_order_rate)
    start = dict(current)
    if args.start == "seed":
        start.update(SEED_START)
    bar = Progress(label=f"tune {args.controller}", stream=sys.stderr)

    def progress(done: int, total: int, best: float) -> None:
        bar.label = f"tune {args.controller} J_e,min {best:.6g}"
        bar(done, total)

    with Engine(scheduler=args.scheduler, workers=args.workers or 2, inline=args.inline) as engine:
        workers = args.workers or (engine.parallelism if args.scheduler else 2)
        result = tune(profile.path, args.controller, config.kind, start, max_trials=args.max_trials,
                      threshold=args.threshold, seed=args.seed, workers=workers, duration=args.duration,
                      error_unit=args.error_unit, progress=progress, engine=engine)
    bar.close()
    text = yaml.safe_dump(result.override(), sort_keys=False)
    summary = (f"# rtctl tune --profile {profile.name} --controller {args.controller} --seed {args.seed}: "
               f"{result.trials} trials, J_e {result.initial_cost:.6g} -> {result.best_cost:.6g} "
               f"(threshold {result.threshold:.6g}, stopped by {result.stopped_by})\n")
    if args.output:
        with open(args.output, "w", encoding="utf-8") as handle:
            handle.write(summary + text)
        print(f"{summary.strip()}\noverride written to {args.output}")
    else:
        print(summary + text, end="")
    return 0
