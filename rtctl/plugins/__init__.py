"""One lookup for plants, programs, transports and machines: rtctl's own and a user's alike.

A profile names a plugin by one of three kinds of **reference**:

``name``
    an entry point of the kind's group (:data:`GROUPS`), read with
    :mod:`importlib.metadata` as python-can reads ``can.interface``.  rtctl's
    own plants, programs and transports are entry points of its own
    distribution (``pyproject.toml``), found by the same code path.
``package.module:attribute``
    imported as Python imports it.  The profile's folder is appended to
    ``sys.path`` first (the *import root*, as uvicorn's ``--app-dir``), so a
    module beside the profile is found with no packaging, and an installed
    package of the same name wins.
``./file.py:attribute`` (or ``../dir/file.py:attribute``, or an absolute path)
    that file, relative to the profile's folder, imported as the top-level
    module named by its stem with its folder on ``sys.path`` (so it can import
    its neighbours, and a Dask worker that received the file imports it by the
    same name).

Nothing is imported until a profile names it, so ``rtctl`` starts fast and
optional backends stay optional.  Every problem is one :class:`PluginError`
line naming the reference; an exception raised inside the user's own module
shows that module's traceback below the line (rtctl's frames left out).

What each kind's target must be:

========== ================================================================ =======================
kind       target                                                           ``Params``
========== ================================================================ =======================
plant      a :class:`~rtctl.plant.model.PlantModel` subclass, built as      ``target.Params``
           ``target(params)``
program    a :class:`~rtctl.control.program.Program` subclass or a factory, ``target.Params``, else
           called as ``target(params, profile)`` and returning a Program    its module's ``Params``
transport  a :class:`~rtctl.transports.base.Transport` subclass or a        as for programs; none:
           factory, called as ``target(url, profile)``                      no ``io.links`` entry
machine    a :class:`~rtctl.machine.Machine` instance or subclass (built    --
           with no arguments): experiments, design report, campaign metrics
========== ================================================================ =======================
"""

from __future__ import annotations

import dataclasses
import functools
import os
import sys
import typing
from pathlib import Path
from typing import Any

from rtctl.errors import ConfigError, RtctlError
from rtctl.plugins import entry_points
from rtctl.plugins.errors import WORDS, PluginError, described, failure, is_rtctl_file, quoted, shown
from rtctl.plugins.loading import BUILT_TYPES, add_import_root, add_shipped, contract, import_root, load
from rtctl.plugins.params import params_problem
from rtctl.profile.record import record

__all__ = ["BUILT_IN", "GROUPS", "WORDS", "Plugin", "PluginError", "add_shipped", "available", "build", "claims",
           "find", "import_root", "is_reference", "machine_of", "params_type", "require_machine", "resolve",
           "user_code_error"]

#: kind -> entry-point group
GROUPS: dict[str, str] = {
    "plant": "rtctl.plants",
    "program": "rtctl.programs",
    "transport": "rtctl.transports",
    "machine": "rtctl.machines",
}
#: the distribution whose entry points are rtctl's built-ins
BUILT_IN = "rtctl"



@record
class Plugin:
    """One plugin found by :func:`available` or :func:`find`.

    Attributes
    ----------
    kind
        ``"plant"``, ``"program"``, ``"transport"`` or ``"machine"``.
    name
        The entry-point name, or the reference as written in the profile.
    value
        ``module:attribute`` (entry point), or ``path/to/file.py:attribute``.
    origin
        ``"built-in"``, ``"package NAME VERSION"`` or ``"file PATH"``.
    """

    kind: str
    name: str
    value: str
    origin: str

    def load(self) -> Any:
        """Import and return the target (checked for its kind)."""
        return load(self)

    def summary(self) -> str:
        """The target's one-line summary.

        Its ``summary`` attribute; for a factory whose return annotation is a
        class, that class's ``summary``; else the first line of the docstring
        (the factory's, then its class's).
        """
        target = self.load()
        candidates = [target]
        if not isinstance(target, type) and callable(target):
            try:
                returned = typing.get_type_hints(target).get("return")
            except Exception:  # an annotation that does not resolve: the docstring is enough
                returned = None
            if isinstance(returned, type):
                candidates.insert(0, returned)
        for candidate in candidates:
            text = getattr(candidate, "summary", None)
            if isinstance(text, str) and text.strip():
                return text.strip().splitlines()[0]
        for candidate in reversed(candidates):
            text = (getattr(candidate, "__doc__", None) or "").strip()
            if text:
                return text.splitlines()[0].replace("``", "")
        return ""

    @property
    def is_built_in(self) -> bool:
        return self.origin == "built-in"


# -- entry points ----------------------------------------------------------------------------

def _entry_points(kind: str) -> dict[str, tuple[Plugin, ...]]:
    """Every entry point of ``kind``'s group by name (several when distributions clash)."""
    return _all_entry_points()[kind]


@functools.cache
def _all_entry_points() -> dict[str, dict[str, tuple[Plugin, ...]]]:
    """The entry points of every kind, read in one pass over the installed distributions.

    One pass, not one per group (a run looks up a plant, a program and a
    transport), kept on disk between runs by :mod:`rtctl.plugins.entry_points`.
    """
    kinds = {group: kind for kind, group in GROUPS.items()}
    found: dict[str, dict[str, list[Plugin]]] = {kind: {} for kind in GROUPS}
    for group, name, value, dist_name, version in entry_points.read(tuple(GROUPS.values())):
        origin = "built-in" if dist_name == BUILT_IN else f"package {dist_name} {version}"
        plugin = Plugin(kinds[group], name, value, origin)
        if plugin not in found[plugin.kind].setdefault(name, []):
            found[plugin.kind][name].append(plugin)
    return {kind: {name: tuple(sorted(claims, key=lambda p: p.origin != "built-in")) for name, claims in names.items()}
            for kind, names in found.items()}


def available(kind: str) -> list[Plugin]:
    """Every installed plugin of ``kind`` (built-in first, then by name); clashing names appear once each."""
    plugins = [p for group in _entry_points(kind).values() for p in group]
    return sorted(plugins, key=lambda p: (p.origin != "built-in", p.name, p.origin))


def claims(kind: str, name: str) -> tuple[Plugin, ...]:
    """Every installed plugin named ``name`` (more than one: a clash, shown by ``rtctl plugins``)."""
    return _entry_points(kind).get(name, ())


def is_reference(text: str) -> bool:
    """True for ``module:attr`` and ``./file.py:attr``; False for an entry-point name."""
    return ":" in text


def find(kind: str, reference: str, origin: str | os.PathLike | None = None) -> Plugin:
    """The plugin ``reference`` names; ``origin`` is the profile file relative paths start from.

    Raises
    ------
    PluginError
        Unknown name, a name two distributions claim, or a malformed reference.
    """
    if kind not in GROUPS:
        raise KeyError(kind)
    word = WORDS[kind]
    if not isinstance(reference, str) or not reference.strip():
        raise PluginError(f"expected the name of a {word} or a module:attribute reference, found {quoted(reference)}")
    if not is_reference(reference):
        points = _entry_points(kind)
        if reference not in points:
            known = ", ".join(sorted(points)) or "none installed"
            raise PluginError(f"unknown {word} {quoted(reference)}; known: {known} "
                              f"(or a module:attribute or ./file.py:attribute reference)")
        claims = points[reference]
        if len(claims) > 1:
            raise PluginError(f"{word} {quoted(reference)} is claimed by more than one distribution "
                              f"({'; '.join(f'{p.origin}: {p.value}' for p in claims)}); uninstall one or "
                              f"name the target as module:attribute")
        return claims[0]
    where, _, attribute = reference.rpartition(":")
    if not where or not attribute or not all(part.isidentifier() for part in attribute.split(".")):
        raise PluginError(f"{word} reference {quoted(reference)}: expected module:attribute or ./file.py:attribute")
    if where.endswith(".py") or "/" in where or os.sep in where:
        path = Path(where)
        if not path.is_absolute():
            path = import_root(origin) / path
        return Plugin(kind, reference, f"{path}:{attribute}", f"file {shown(path)}")
    if not all(part.isidentifier() for part in where.split(".")):
        raise PluginError(f"{word} reference {quoted(reference)}: {quoted(where)} is not a module name "
                          "(a file is written ./file.py:attribute)")
    return Plugin(kind, reference, reference, f"module {shown(where, 120)} (import root {import_root(origin)})")


def resolve(kind: str, reference: str, origin: str | os.PathLike | None = None) -> Any:
    """Import and return the target ``reference`` names, checked for ``kind``."""
    return _resolved(kind, reference, origin)[1]


def _resolved(kind: str, reference: str, origin: str | os.PathLike | None) -> tuple[Plugin, Any]:
    plugin = find(kind, reference, origin)
    if not plugin.origin.startswith("file "):
        add_import_root(import_root(origin))
    return plugin, plugin.load()


def params_type(kind: str, reference: str, origin: str | os.PathLike | None = None) -> type:
    """The frozen ``Params`` dataclass of a plugin (see the table above)."""
    target = resolve(kind, reference, origin)
    params = getattr(target, "Params", None)
    if params is None and not isinstance(target, type):
        params = getattr(sys.modules.get(getattr(target, "__module__", ""), None), "Params", None)
    if params is None:
        if kind == "transport":
            raise PluginError(f"transport {quoted(reference)} takes no link settings (it defines no Params)")
        raise PluginError(f"{WORDS[kind]} {quoted(reference)}: {described(target)} defines no Params dataclass")
    if not (isinstance(params, type) and dataclasses.is_dataclass(params)):
        raise PluginError(f"{WORDS[kind]} {quoted(reference)}: its Params is {described(params)}, expected a dataclass "
                          "(@dataclass(frozen=True, kw_only=True) with fields from rtctl.api)")
    problem = params_problem(params)
    if problem:
        raise PluginError(f"{WORDS[kind]} {quoted(reference)}: {params.__module__}.{params.__qualname__} {problem}")
    return params


def build(kind: str, reference: str, origin: str | os.PathLike | None, *args: Any, key: tuple = (),
          **kwargs: Any) -> Any:
    """Resolve ``reference`` and call its target with ``args`` (a factory, a class): the built object.

    ``key`` is the profile key that names ``reference`` (``("plant", "model")``):
    an error then starts with the profile's file, line and key.  rtctl's own
    errors (:class:`~rtctl.errors.RtctlError`, e.g. a design a factory refuses)
    pass unchanged.  Anything else a user's plugin raises is one
    :class:`PluginError` line naming the reference, with the plugin's own
    traceback below it; a built-in's exception (a bug in rtctl) propagates.
    """
    try:
        plugin, target = _resolved(kind, reference, origin)
    except PluginError as exc:
        raise _located(exc, origin, key) from None
    try:
        built = target(*args, **kwargs)
    except RtctlError:
        raise
    except Exception as exc:
        if plugin.is_built_in:
            raise
        what = "building it" if isinstance(target, type) else "in its factory"
        raise _located(failure(plugin, exc, what), origin, key) from None
    if kind in BUILT_TYPES:
        expected = contract(kind)
        if not isinstance(built, expected):
            raise _located(PluginError(f"{WORDS[kind]} {quoted(reference)}: {described(target)} returned "
                                       f"{described(built)}, expected a {expected.__name__}"), origin, key)
    return built


def _located(exc: PluginError, origin: str | os.PathLike | None, key: tuple) -> PluginError:
    """``exc`` behind the profile's ``file:line: key:`` (as the loader writes it)."""
    if not key or origin is None:
        return exc
    from rtctl.profile.loader import locate

    return PluginError(f"{locate(str(origin), key)}: {exc}")


def user_code_error(params: type, exc: BaseException, kind: str | None = None,
                    reference: str | None = None) -> PluginError | None:
    """The error for ``exc`` raised by a user's ``Params`` (its ``__post_init__``); None for rtctl's own.

    ``kind`` and ``reference`` name the plugin whose Params it is, when known.
    """
    module = sys.modules.get(params.__module__)
    if isinstance(exc, RtctlError) or is_rtctl_file(getattr(module, "__file__", None) or ""):
        return None
    name = f"{params.__module__}.{params.__qualname__}"
    plugin = Plugin(kind or "params", reference or name, name, f"module {params.__module__}")
    return failure(plugin, exc, f"in {params.__qualname__}.__post_init__" if reference else "checking its settings")


# -- a profile's machine ---------------------------------------------------------------------

def machine_of(profile: Any) -> Any:
    """The :class:`~rtctl.machine.Machine` ``profile`` names (``machine:``), or ``None`` when it names none."""
    if not profile.machine:
        return None
    target = resolve("machine", profile.machine, profile.path)
    return target() if isinstance(target, type) else target


def require_machine(profile: Any, what: str) -> Any:
    """The profile's machine, or a ConfigError saying ``what`` needs one."""
    machine = machine_of(profile)
    if machine is None:
        raise ConfigError(f"{profile.path}: profile {profile.name!r} names no machine (the 'machine:' key), "
                          f"which {what} needs")
    return machine
