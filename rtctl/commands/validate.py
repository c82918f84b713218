"""``rtctl validate PROFILE``: every check ``rtctl run`` makes before its first cycle; non-zero on error.

The checks are :func:`rtctl.scan.preflight.preflight`'s, with every controller
built and designed, so "ok" here means ``rtctl run --profile PROFILE`` starts
(``--controller`` any of them), unless the link cannot be opened or the
machine cannot hold the period -- which only opening the link and measuring
can tell.
"""

from __future__ import annotations

import argparse

from rtctl.profile.loader import load_profile
from rtctl.scan.preflight import preflight
from rtctl.scan.runtime import transport_scheme


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("profile", help="profile name (firmware_profiles/NAME.yaml) or path")
    parser.add_argument("--load-only", action="store_true", help="check the file only; do not build controllers")
    parser.add_argument("--io", metavar="URL", help="check this I/O backend instead of the profile's io.backend")


def main(args: argparse.Namespace) -> int:
    profile = load_profile(args.profile)
    field_only = profile.plant is None and args.io is None and transport_scheme(profile.io.backend) == "sim"
    if not args.load_only:
        preflight(profile, url=args.io, every_controller=True, transport=not field_only)
    print(f"{profile.path}: ok ({profile.name}: {len(profile.io.inputs)} inputs, {len(profile.io.outputs)} outputs, "
          f"controllers {', '.join(profile.controllers)}; default {profile.controller})"
          + ("; no plant: it runs on field I/O only (rtctl run --io URL)" if profile.plant is None else ""))
    return 0
