"""``rtctl design --profile NAME [--json]``: the design behind a profile's controllers (its machine's report)."""

from __future__ import annotations

import argparse
import json

from rtctl.plugins import require_machine
from rtctl.profile.loader import load_profile


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--profile", required=True)
    parser.add_argument("--json", action="store_true", help="print the report as JSON")


def main(args: argparse.Namespace) -> int:
    profile = load_profile(args.profile)
    machine = require_machine(profile, "rtctl design (its machine's design report)")
    report = machine.report(profile)
    print(json.dumps(report, indent=2, default=float) if args.json else machine.format_report(report))
    return 0
