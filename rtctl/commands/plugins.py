"""``rtctl plugins [--profile P] [--kind K] [--json]``: every plant, program, transport and machine rtctl finds.

One line per plugin: its name, its origin (``built-in``, ``package NAME
VERSION`` or, for a profile's own references, ``file PATH`` / ``module M``)
and its summary line.  A name that two distributions claim is listed once per
claim and marked ``CLASH``: a profile naming it is refused until one is
uninstalled.  With ``--profile`` the references that profile names follow,
each with the key that names it; one that does not resolve shows its error
line (and the command exits 2).  The profile is read as YAML, not validated,
so a profile whose plugin is broken can still be listed.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

from rtctl import plugins
from rtctl.plugins.files import references
from rtctl.errors import ConfigError

#: kind -> heading of its section
HEADINGS = {"plant": "plants", "program": "programs", "transport": "transports", "machine": "machines"}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--profile", help="also list the module:attr and ./file.py:attr references of this profile")
    parser.add_argument("--kind", choices=tuple(plugins.GROUPS), help="list only this kind")
    parser.add_argument("--json", action="store_true", help="print one JSON document instead of the table")


def main(args: argparse.Namespace) -> int:
    kinds = [args.kind] if args.kind else list(plugins.GROUPS)
    rows = [_installed_row(p, len(plugins.claims(p.kind, p.name)) > 1) for kind in kinds
            for p in plugins.available(kind)]
    referenced: list[dict[str, Any]] = []
    if args.profile:
        referenced = _profile_rows(args.profile, kinds)
    status = 2 if any(r["error"] for r in rows + referenced) else 0
    if args.json:
        print(json.dumps({"installed": rows, "profile": args.profile and referenced}, indent=2))
        return status
    for kind in kinds:
        found = [r for r in rows if r["kind"] == kind]
        print(f"{HEADINGS[kind]}:")
        _print_rows(found, f"  (none installed in group {plugins.GROUPS[kind]})")
    if args.profile:
        print(f"referenced by {args.profile}:")
        _print_rows(referenced, "  (no references)")
    return status


def _installed_row(plugin: plugins.Plugin, clash: bool) -> dict[str, Any]:
    row = {"kind": plugin.kind, "name": plugin.name, "origin": plugin.origin, "target": plugin.value,
           "clash": clash, "summary": "", "error": None}
    try:
        row["summary"] = plugin.summary()
    except ConfigError as exc:      # a plugin that does not load is listed with the reason, not dropped
        row["error"] = str(exc).splitlines()[0]
    return row


def _profile_rows(profile: str, kinds: list[str]) -> list[dict[str, Any]]:
    from rtctl.profile.loader import find_profile, read_override

    path = find_profile(profile)
    data = read_override(str(path))
    rows = []
    for key, kind, reference in references(data):
        if kind not in kinds:
            continue
        row = {"key": key, "kind": kind, "name": reference, "origin": "", "target": "", "clash": False,
               "summary": "", "error": None}
        try:
            plugin = plugins.find(kind, reference, str(path))
            row.update(origin=plugin.origin, target=plugin.value)
            plugins.resolve(kind, reference, str(path))
            row["summary"] = plugin.summary()
        except ConfigError as exc:
            row["error"] = str(exc).splitlines()[0]
        rows.append(row)
    return rows


def _print_rows(rows: list[dict[str, Any]], empty: str) -> None:
    if not rows:
        print(empty)
        return
    names = [(f"{r['key']}: " if "key" in r else "") + r["name"] for r in rows]
    width = max(len(n) for n in names)
    origin_width = max(len(r["origin"]) for r in rows)
    for name, row in zip(names, rows):
        text = f"ERROR: {row['error']}" if row["error"] else row["summary"]
        mark = "  CLASH" if row["clash"] else ""
        print(f"  {name:<{width}}  {row['origin']:<{origin_width}}  {text}{mark}".rstrip())
