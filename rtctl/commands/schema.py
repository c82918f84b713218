"""``rtctl schema [--profile P]``: print the JSON Schema of the profile format (draft 2020-12).

For editors: yaml-language-server (VS Code's YAML extension and others) completes
and checks a profile whose first line is
``# yaml-language-server: $schema=schema.json``, with the schema written beside
it by ``rtctl schema --profile NAME/NAME.yaml > NAME/schema.json``.  With
``--profile`` the profile's own plugin references (``./program.py:make``) are
in the schema with their Params; without it, every installed plant, program
and transport is (see :mod:`rtctl.profile.json_schema`).
"""

from __future__ import annotations

import argparse
import json
import sys


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--profile", metavar="P",
                        help="a profile (name or path) whose own file and module references to include")
    parser.add_argument("--output", "-o", metavar="FILE", help="write the schema to FILE instead of stdout")


def main(args: argparse.Namespace) -> int:
    from rtctl.profile.json_schema import profile_schema
    from rtctl.profile.loader import find_profile

    path = find_profile(args.profile) if args.profile else None
    document, problems = profile_schema(path)
    for problem in problems:
        sys.stderr.write(f"rtctl schema: warning: {problem}\n")
    text = json.dumps(document, indent=2, ensure_ascii=False) + "\n"
    if args.output:
        with open(args.output, "w", encoding="utf-8") as handle:
            handle.write(text)
    else:
        sys.stdout.write(text)
    return 0
