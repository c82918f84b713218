"""Importing a plugin's target: a module by name, or a profile-relative file by path, and checking its type.

A ``./file.py`` reference is imported as the top-level module named by its
stem, its folder put first on ``sys.path``; the same file imported twice is one
module, and a Dask worker's shipped copy of it (identical bytes) counts as the
same file.  Another profile's file of the same stem (two machines' ``plant.py``
in one test session) replaces the module this lookup imported before; a stem
that names a module imported otherwise (``random.py``) is refused.  A ``module:attr`` reference is imported with the profile's folder
appended to ``sys.path`` (the import root).  The target then has to be what its
kind needs (:data:`BUILT_TYPES`).
"""

from __future__ import annotations

import importlib
import importlib.util
import inspect
import os
import sys
from pathlib import Path
from typing import Any

from rtctl.plugins.errors import WORDS, PluginError, described, failure, quoted, shown


#: module name -> the module this lookup imported from a file (another file of that stem may replace it)
_FROM_FILE: dict[str, Any] = {}

#: folder on the machine that shipped the files -> the folder holding their copies here (a Dask worker)
_SHIPPED: dict[str, str] = {}


def add_shipped(folder: str, copy: str) -> None:
    """Files from ``folder`` (on the machine that shipped them) are at ``copy`` here; ``copy`` joins sys.path."""
    _SHIPPED[folder] = copy
    if copy not in sys.path:
        sys.path.insert(0, copy)


def _shipped_copy(path: Path) -> Path:
    for folder, copy in _SHIPPED.items():
        if path.is_relative_to(folder):
            return Path(copy) / path.relative_to(folder)
    return path


def import_root(origin: str | os.PathLike | None) -> Path:
    """The folder references are relative to: the profile's (``origin`` its file), else the working directory."""
    if origin is None or str(origin) == "":
        return Path.cwd()
    path = Path(origin)
    return (path.parent if path.suffix in (".yaml", ".yml") or path.is_file() else path).resolve()


def add_import_root(base: Path) -> None:
    text = str(base)
    if text not in sys.path:
        sys.path.append(text)


def load(plugin: Any) -> Any:
    word = WORDS[plugin.kind]
    where, _, attribute = plugin.value.rpartition(":")
    if plugin.origin.startswith("file "):
        module = _import_file(plugin, Path(where))
    else:
        try:
            module = importlib.import_module(where)
        except ModuleNotFoundError as exc:
            if exc.name and (where == exc.name or where.startswith(exc.name + ".")):
                raise PluginError(f"{word} {quoted(plugin.name)}: no module named {quoted(exc.name)} "
                                  f"({plugin.origin})") from None
            raise failure(plugin, exc) from None
        except Exception as exc:  # the user's module raised while importing: show its own traceback
            raise failure(plugin, exc) from None
    target: Any = module
    for part in attribute.split("."):
        if not hasattr(target, part):
            names = [n for n in dir(target) if not n.startswith("_")]
            raise PluginError(f"{word} {quoted(plugin.name)}: module {module.__name__!r} has no attribute {quoted(part)}"
                              + (f" (it has {', '.join(names[:12])})" if names else ""))
        target = getattr(target, part)
    check_type(plugin, target)
    return target


def _is_file(path: Path) -> bool:
    """``path.is_file()``, False for a path the system cannot even look up (too long, a NUL byte)."""
    try:
        return path.is_file()
    except (OSError, ValueError):
        return False


def _import_file(plugin: Any, path: Path) -> Any:
    word = WORDS[plugin.kind]
    if not _is_file(path):
        path = _shipped_copy(path)
    if not _is_file(path):
        raise PluginError(f"{word} {quoted(plugin.name)}: no such file {shown(path)}")
    name = path.stem
    if not name.isidentifier():
        raise PluginError(f"{word} {quoted(plugin.name)}: {path.name} cannot be imported (its stem {name!r} "
                          "is not a Python identifier)")
    loaded = sys.modules.get(name)
    if loaded is not None:
        known = getattr(loaded, "__file__", None)
        if known and (_same_file(Path(known), path) or _same_bytes(Path(known), path)):
            return loaded
        if _FROM_FILE.get(name) is not loaded:
            raise PluginError(f"{word} {quoted(plugin.name)}: a different module named {name!r} is already imported "
                              f"(from {known or 'built in'}); rename {path.name}")
    folder = str(path.parent.resolve())
    if folder in sys.path:  # first, so that its own sibling modules win over another profile's
        sys.path.remove(folder)
    sys.path.insert(0, folder)
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    before = sys.modules.get(name)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException as exc:
        if before is None:
            del sys.modules[name]
        else:
            sys.modules[name] = before
        if isinstance(exc, (KeyboardInterrupt, SystemExit)):
            raise
        raise failure(plugin, exc) from None
    _FROM_FILE[name] = module
    return module


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.resolve() == b.resolve() or os.path.samefile(a, b)
    except OSError:
        return False


def _same_bytes(a: Path, b: Path) -> bool:
    """A copy of the same file (a Dask worker's uploaded copy of a profile-relative module)."""
    import hashlib

    try:
        return hashlib.sha256(a.read_bytes()).digest() == hashlib.sha256(b.read_bytes()).digest()
    except OSError:
        return False


#: the kinds whose target builds an object, and the contract that object fulfils
BUILT_TYPES = {"plant": ("rtctl.plant.model", "PlantModel"), "program": ("rtctl.control.program", "Program"),
                "transport": ("rtctl.transports.base", "Transport")}


def contract(kind: str) -> type:
    module, name = BUILT_TYPES[kind]
    return getattr(importlib.import_module(module), name)


def check_type(plugin: Any, target: Any) -> None:
    kind, word = plugin.kind, WORDS[plugin.kind]
    if kind == "machine":
        from rtctl.machine import Machine

        if not (isinstance(target, Machine) or (isinstance(target, type) and issubclass(target, Machine))):
            raise PluginError(f"{word} {plugin.name!r}: expected a Machine (rtctl.api.Machine) instance or "
                              f"subclass, found {described(target)}")
        return
    base = contract(kind)
    if kind == "plant":
        if not (isinstance(target, type) and issubclass(target, base)):
            raise PluginError(f"{word} {quoted(plugin.name)}: expected a PlantModel subclass, found {described(target)}")
        if inspect.isabstract(target):
            missing = ", ".join(sorted(target.__abstractmethods__))
            raise PluginError(f"{word} {quoted(plugin.name)}: {described(target)} does not define {missing}")
        return
    if isinstance(target, type):
        if not issubclass(target, base):
            raise PluginError(f"{word} {quoted(plugin.name)}: expected a {base.__name__} subclass or a factory "
                              f"function, found {described(target)}")
    elif not callable(target):
        raise PluginError(f"{word} {quoted(plugin.name)}: expected a {base.__name__} subclass or a factory function, "
                          f"found {described(target)}")
