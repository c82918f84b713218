"""``rtctl new NAME [--template tank-level|motor-speed|blank] [--dir D]``: a folder for your own machine.

Writes ``D/NAME/`` with the profile ``NAME.yaml`` (its first line points
yaml-language-server at ``schema.json``), the program ``program.py`` written
with :mod:`rtctl.blocks`, a plant (in the profile, or ``plant.py`` for
``motor-speed``), ``test_MODULE.py`` with :mod:`rtctl.testing`, a campaign
``campaign.yaml``, a ``README.md`` and ``schema.json`` (the profile's JSON
Schema, with its own program's and plant's Params).  Straight after, from
``D``: ``rtctl run --profile NAME/NAME.yaml --fast --duration 10``,
``rtctl hil test --profile NAME/NAME.yaml --link modbus-tcp``, ``pytest NAME``
and ``rtctl campaign NAME/campaign.yaml`` work.

An existing file is never overwritten: if any file it would write exists,
nothing is written (one line, exit 2).
"""

from __future__ import annotations

import argparse
import json
import re
from importlib import resources
from pathlib import Path

from rtctl.errors import ConfigError
from rtctl.templates import TEMPLATES

#: a machine's name: a folder, a profile name and (with - as _) a Python identifier
NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_-]{0,63}$")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("name", help="the machine's name: the folder, the profile's name (letters, digits, - and _)")
    parser.add_argument("--template", choices=tuple(TEMPLATES), default="tank-level",
                        help="default tank-level; " + "; ".join(f"{k}: {v}" for k, v in TEMPLATES.items()))
    parser.add_argument("--dir", default=".", metavar="D", help="where the folder NAME is made (default: here)")


def main(args: argparse.Namespace) -> int:
    written = create(args.name, args.template, Path(args.dir))
    folder = written[0].parent
    print(f"wrote {folder}/ from the {args.template} template: {', '.join(p.name for p in written)}")
    print(f"next, from {folder.parent}:")
    for command in (f"rtctl run --profile {args.name}/{args.name}.yaml --fast --duration 10",
                    f"rtctl hil test --profile {args.name}/{args.name}.yaml --link modbus-tcp",
                    f"pytest {args.name}", f"rtctl campaign {args.name}/campaign.yaml"):
        print(f"  {command}")
    return 0


def create(name: str, template: str, directory: Path) -> list[Path]:
    """Write the ``template`` folder for machine ``name`` under ``directory``; returns the files written.

    Raises
    ------
    ConfigError
        A bad name or template, or a file that already exists (then nothing is written).
    """
    if not NAME.match(name):
        raise ConfigError(f"new: expected a name of letters, digits, '-' and '_' starting with a letter "
                          f"(at most 64), found {name!r}")
    if template not in TEMPLATES:
        raise ConfigError(f"new: unknown template {template!r}; templates: {', '.join(TEMPLATES)}")
    module = name.replace("-", "_")
    folder = directory / name
    source = resources.files("rtctl.templates") / template
    files = {_target(entry.name, name, module): entry.read_text(encoding="utf-8")
             for entry in sorted(source.iterdir(), key=lambda e: e.name)
             if entry.is_file() and not entry.name.endswith((".pyc", ".pyo"))}
    files["schema.json"] = ""
    for filename in files:
        if (folder / filename).exists():
            raise ConfigError(f"new: {folder / filename} exists; rtctl new never overwrites a file "
                              f"(nothing was written; choose another name or --dir)")
    if folder.exists() and not folder.is_dir():
        raise ConfigError(f"new: {folder} exists and is not a folder (nothing was written)")
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for filename, text in files.items():
        if filename == "schema.json":
            continue
        path = folder / filename
        with open(path, "x", encoding="utf-8") as handle:  # "x": a file made meanwhile is not overwritten
            handle.write(text.replace("__NAME__", name).replace("__MODULE__", module))
        written.append(path)
    written.sort(key=lambda p: (p.name != f"{name}.yaml", p.name))
    written.append(_write_schema(folder / f"{name}.yaml", folder / "schema.json"))
    return written


def _target(filename: str, name: str, module: str) -> str:
    return {"profile.yaml": f"{name}.yaml", "test_profile.py": f"test_{module}.py"}.get(filename, filename)


def _write_schema(profile: Path, path: Path) -> Path:
    from rtctl.profile.json_schema import profile_schema

    document, problems = profile_schema(profile)
    if problems:
        raise ConfigError(f"new: the {profile.name} just written does not load its own plugins: {problems[0]}")
    with open(path, "x", encoding="utf-8") as handle:
        json.dump(document, handle, indent=2, ensure_ascii=False)
        handle.write("\n")
    return path
