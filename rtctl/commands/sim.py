"""``rtctl sim --profile NAME --experiment E``: a machine's experiments on the simulated clock.

The experiments are the profile's machine's (``machine:``, the contract of
:mod:`rtctl.machine`); this command asks it for them, runs the one asked for
(or ``--all``), prints the table and optionally JSON and a plot.
"""

from __future__ import annotations

import argparse
import json
import sys

from rtctl.commands.arguments import check_writable, seconds
from rtctl.errors import ConfigError
from rtctl.log.progress import Progress
from rtctl.machine import SimOptions
from rtctl.plugins import require_machine
from rtctl.profile.loader import load_profile, read_override
from rtctl.scan.session import check_duration


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--profile", help="profile name or path (required unless --campaign)")
    parser.add_argument("--experiment", help="experiment name (see --list)")
    parser.add_argument("--override", metavar="FILE", help="YAML merged over the profile (e.g. from rtctl tune)")
    parser.add_argument("--all", action="store_true", help="run every experiment")
    parser.add_argument("--list", action="store_true", help="list the profile's experiments")
    parser.add_argument("--controller", action="append", help="controller(s) to compare (repeatable; default all the experiment uses)")
    parser.add_argument("--duration", type=seconds, help="override the experiment's duration, s")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", metavar="FILE", help="write the results as JSON ('-' for stdout)")
    parser.add_argument("--plot", metavar="FILE", help="write a PNG of the runs")
    parser.add_argument("--campaign", metavar="SPEC", help="rerun one trial of this campaign spec (with --trial)")
    parser.add_argument("--trial", type=int, help="index of the campaign trial to rerun")
    parser.add_argument("--workers", type=int, help="worker processes for repeated trials (default: cores)")
    parser.add_argument("--scheduler", metavar="tcp://HOST:8786", help="run repeated trials on this Dask cluster")


def main(args: argparse.Namespace) -> int:
    for flag, path in (("--json", args.json), ("--plot", args.plot)):
        if path and path != "-":
            check_writable(flag, path)
    if args.campaign or args.trial is not None:
        if not (args.campaign and args.trial is not None):
            raise ConfigError("--campaign and --trial go together")
        from rtctl.campaign.rerun import rerun

        return rerun(args.campaign, args.trial, args.plot, args.json)
    if not args.profile:
        raise ConfigError("--profile is required (or --campaign SPEC --trial N)")
    from rtctl.campaign.engine import Engine, using

    with Engine(scheduler=args.scheduler, workers=args.workers, lazy=True) as engine, using(engine):
        return _run(args)


def _run(args: argparse.Namespace) -> int:
    profile = load_profile(args.profile, read_override(args.override) if args.override else None)
    machine = require_machine(profile, "rtctl sim (its machine's experiments)")
    experiments = machine.experiments
    if not experiments:
        raise ConfigError(f"{profile.path}: machine {machine.name!r} has no experiments")
    if args.list:
        for name, text in experiments.items():
            print(f"{name:<20} {text}")
        return 0
    if args.all:
        names = list(experiments)
    elif args.experiment:
        if args.experiment not in experiments:
            raise ConfigError(f"--experiment {args.experiment!r}: {profile.name} has {', '.join(experiments)}")
        names = [args.experiment]
    else:
        names = [next(iter(experiments))]
    if args.controller:
        for name in args.controller:
            profile.controller_config(name)
    if args.duration is not None:
        check_duration(profile, args.duration, "--duration")
    results = []
    for name in names:
        progress = Progress(label=name, stream=sys.stderr)
        options = SimOptions(seed=args.seed, duration=args.duration, progress=progress)
        result = machine.run(profile, name, args.controller, options)
        progress.close()
        print(result.title)
        print(result.text)
        verdicts = _verdicts(profile, result)
        for key, verdict in verdicts.items():
            print(f"verdict {key}: {verdict.text()}")
        print()
        results.append((name, result, {key: v.result() for key, v in verdicts.items()}))
    if args.json:
        payload = {name: {"title": r.title, "ok": r.ok, **r.data, "verdicts": v} for name, r, v in results}
        text = json.dumps(payload, indent=2, default=float)
        if args.json == "-":
            print(text)
        else:
            with open(args.json, "w", encoding="utf-8") as handle:
                handle.write(text)
    if args.plot:
        from rtctl.log.plots import plot_results

        series = {f"{name}/{key}": run for name, r, _ in results for key, run in r.series.items()}
        plot_results(series, args.plot)
        print(f"plot written to {args.plot}")
    return 0 if all(r.ok for _, r, _ in results) else 1


def _verdicts(profile, result) -> dict:
    """The end-of-run verdict of each recorded run of an experiment (profiles with a ``balance:`` section)."""
    from rtctl.log.verdict import BalanceVerdict

    verdicts = {}
    for key, run in result.series.items():
        verdict = BalanceVerdict.of_run(profile, run) if hasattr(run, "inputs") else None
        if verdict is not None:
            verdicts[key] = verdict
    return verdicts
