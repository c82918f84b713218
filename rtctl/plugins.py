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
import importlib
import importlib.util
import inspect
import os
import sys
import traceback
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rtctl import entry_points
from rtctl.plugin_params import params_problem
from rtctl.errors import ConfigError, RtctlError

#: kind -> entry-point group
GROUPS: dict[str, str] = {
    "plant": "rtctl.plants",
    "program": "rtctl.programs",
    "transport": "rtctl.transports",
    "machine": "rtctl.machines",
}
#: kind -> what a profile calls it in messages
WORDS: dict[str, str] = {"plant": "plant model", "program": "controller kind", "transport": "transport",
                         "machine": "machine"}
#: the distribution whose entry points are rtctl's built-ins
BUILT_IN = "rtctl"
_RTCTL_ROOT = str(Path(__file__).resolve().parent)
#: the standard library's files (dataclasses' generated __init__, importlib): left out of a user's traceback
_LIBRARY_FILES = (str(Path(dataclasses.__file__).parent) + os.sep,)


class PluginError(ConfigError):
    """A reference that cannot be resolved: unknown, missing, of the wrong type, or failing on import."""


@dataclass(frozen=True)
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
        return _load(self)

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
    transport), kept on disk between runs by :mod:`rtctl.entry_points`.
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
        raise PluginError(f"expected the name of a {word} or a module:attribute reference, found {_quoted(reference)}")
    if not is_reference(reference):
        points = _entry_points(kind)
        if reference not in points:
            known = ", ".join(sorted(points)) or "none installed"
            raise PluginError(f"unknown {word} {_quoted(reference)}; known: {known} "
                              f"(or a module:attribute or ./file.py:attribute reference)")
        claims = points[reference]
        if len(claims) > 1:
            raise PluginError(f"{word} {_quoted(reference)} is claimed by more than one distribution "
                              f"({'; '.join(f'{p.origin}: {p.value}' for p in claims)}); uninstall one or "
                              f"name the target as module:attribute")
        return claims[0]
    where, _, attribute = reference.rpartition(":")
    if not where or not attribute or not all(part.isidentifier() for part in attribute.split(".")):
        raise PluginError(f"{word} reference {_quoted(reference)}: expected module:attribute or ./file.py:attribute")
    if where.endswith(".py") or "/" in where or os.sep in where:
        path = Path(where)
        if not path.is_absolute():
            path = import_root(origin) / path
        return Plugin(kind, reference, f"{path}:{attribute}", f"file {_shown(path)}")
    if not all(part.isidentifier() for part in where.split(".")):
        raise PluginError(f"{word} reference {_quoted(reference)}: {_quoted(where)} is not a module name "
                          "(a file is written ./file.py:attribute)")
    return Plugin(kind, reference, reference, f"module {_shown(where, 120)} (import root {import_root(origin)})")


def resolve(kind: str, reference: str, origin: str | os.PathLike | None = None) -> Any:
    """Import and return the target ``reference`` names, checked for ``kind``."""
    return _resolved(kind, reference, origin)[1]


def _resolved(kind: str, reference: str, origin: str | os.PathLike | None) -> tuple[Plugin, Any]:
    plugin = find(kind, reference, origin)
    if not plugin.origin.startswith("file "):
        _add_import_root(import_root(origin))
    return plugin, plugin.load()


def params_type(kind: str, reference: str, origin: str | os.PathLike | None = None) -> type:
    """The frozen ``Params`` dataclass of a plugin (see the table above)."""
    target = resolve(kind, reference, origin)
    params = getattr(target, "Params", None)
    if params is None and not isinstance(target, type):
        params = getattr(sys.modules.get(getattr(target, "__module__", ""), None), "Params", None)
    if params is None:
        if kind == "transport":
            raise PluginError(f"transport {_quoted(reference)} takes no link settings (it defines no Params)")
        raise PluginError(f"{WORDS[kind]} {_quoted(reference)}: {_described(target)} defines no Params dataclass")
    if not (isinstance(params, type) and dataclasses.is_dataclass(params)):
        raise PluginError(f"{WORDS[kind]} {_quoted(reference)}: its Params is {_described(params)}, expected a dataclass "
                          "(@dataclass(frozen=True, kw_only=True) with fields from rtctl.api)")
    problem = params_problem(params)
    if problem:
        raise PluginError(f"{WORDS[kind]} {_quoted(reference)}: {params.__module__}.{params.__qualname__} {problem}")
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
        raise _located(_failure(plugin, exc, what), origin, key) from None
    if kind in _BUILT_TYPES:
        expected = _contract(kind)
        if not isinstance(built, expected):
            raise _located(PluginError(f"{WORDS[kind]} {_quoted(reference)}: {_described(target)} returned "
                                       f"{_described(built)}, expected a {expected.__name__}"), origin, key)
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
    if isinstance(exc, RtctlError) or _is_rtctl_file(getattr(module, "__file__", None) or ""):
        return None
    name = f"{params.__module__}.{params.__qualname__}"
    plugin = Plugin(kind or "params", reference or name, name, f"module {params.__module__}")
    return _failure(plugin, exc, f"in {params.__qualname__}.__post_init__" if reference else "checking its settings")


# -- user modules shipped from another machine (a Dask worker's copies) ----------------------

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


# -- loading --------------------------------------------------------------------------------

def import_root(origin: str | os.PathLike | None) -> Path:
    """The folder references are relative to: the profile's (``origin`` its file), else the working directory."""
    if origin is None or str(origin) == "":
        return Path.cwd()
    path = Path(origin)
    return (path.parent if path.suffix in (".yaml", ".yml") or path.is_file() else path).resolve()


def _add_import_root(base: Path) -> None:
    text = str(base)
    if text not in sys.path:
        sys.path.append(text)


def _load(plugin: Plugin) -> Any:
    word = WORDS[plugin.kind]
    where, _, attribute = plugin.value.rpartition(":")
    if plugin.origin.startswith("file "):
        module = _import_file(plugin, Path(where))
    else:
        try:
            module = importlib.import_module(where)
        except ModuleNotFoundError as exc:
            if exc.name and (where == exc.name or where.startswith(exc.name + ".")):
                raise PluginError(f"{word} {_quoted(plugin.name)}: no module named {_quoted(exc.name)} "
                                  f"({plugin.origin})") from None
            raise _failure(plugin, exc) from None
        except Exception as exc:  # the user's module raised while importing: show its own traceback
            raise _failure(plugin, exc) from None
    target: Any = module
    for part in attribute.split("."):
        if not hasattr(target, part):
            names = [n for n in dir(target) if not n.startswith("_")]
            raise PluginError(f"{word} {_quoted(plugin.name)}: module {module.__name__!r} has no attribute {_quoted(part)}"
                              + (f" (it has {', '.join(names[:12])})" if names else ""))
        target = getattr(target, part)
    _check_type(plugin, target)
    return target


def _is_file(path: Path) -> bool:
    """``path.is_file()``, False for a path the system cannot even look up (too long, a NUL byte)."""
    try:
        return path.is_file()
    except (OSError, ValueError):
        return False


def _import_file(plugin: Plugin, path: Path) -> Any:
    word = WORDS[plugin.kind]
    if not _is_file(path):
        path = _shipped_copy(path)
    if not _is_file(path):
        raise PluginError(f"{word} {_quoted(plugin.name)}: no such file {_shown(path)}")
    name = path.stem
    if not name.isidentifier():
        raise PluginError(f"{word} {_quoted(plugin.name)}: {path.name} cannot be imported (its stem {name!r} "
                          "is not a Python identifier)")
    loaded = sys.modules.get(name)
    if loaded is not None:
        known = getattr(loaded, "__file__", None)
        if known and (_same_file(Path(known), path) or _same_bytes(Path(known), path)):
            return loaded
        raise PluginError(f"{word} {_quoted(plugin.name)}: a different module named {name!r} is already imported "
                          f"(from {known or 'built in'}); rename {path.name}")
    folder = str(path.parent.resolve())
    if folder not in sys.path:
        sys.path.insert(0, folder)
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException as exc:
        del sys.modules[name]
        if isinstance(exc, (KeyboardInterrupt, SystemExit)):
            raise
        raise _failure(plugin, exc) from None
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


def _is_rtctl_file(filename: str) -> bool:
    return filename.startswith(_RTCTL_ROOT + os.sep)


def _failure(plugin: Plugin, exc: BaseException, what: str = "while importing") -> PluginError:
    """One line naming the reference, then the user's own traceback (rtctl's, importlib's, Dask's frames left out)."""
    frames = [f for f in traceback.extract_tb(exc.__traceback__)
              if not _is_rtctl_file(f.filename) and not f.filename.startswith(_LIBRARY_FILES)
              and not f.filename.startswith("<") and "/importlib/" not in f.filename]
    lines = traceback.format_list(frames) + traceback.format_exception_only(type(exc), exc)
    text = "".join(lines).rstrip()
    first = "".join(traceback.format_exception_only(type(exc), exc)).strip().splitlines()[-1]
    word = WORDS.get(plugin.kind, "Params")
    return PluginError(f"{word} {_quoted(plugin.name)} raised {type(exc).__name__} {what} ({plugin.origin}): "
                       f"{first.partition(': ')[2] or first}\nTraceback (most recent call last):\n{text}")


#: the kinds whose target builds an object, and the contract that object fulfils
_BUILT_TYPES = {"plant": ("rtctl.plant.model", "PlantModel"), "program": ("rtctl.control.program", "Program"),
                "transport": ("rtctl.transports.base", "Transport")}


def _contract(kind: str) -> type:
    module, name = _BUILT_TYPES[kind]
    return getattr(importlib.import_module(module), name)


def _check_type(plugin: Plugin, target: Any) -> None:
    kind, word = plugin.kind, WORDS[plugin.kind]
    if kind == "machine":
        from rtctl.machine import Machine

        if not (isinstance(target, Machine) or (isinstance(target, type) and issubclass(target, Machine))):
            raise PluginError(f"{word} {plugin.name!r}: expected a Machine (rtctl.api.Machine) instance or "
                              f"subclass, found {_described(target)}")
        return
    base = _contract(kind)
    if kind == "plant":
        if not (isinstance(target, type) and issubclass(target, base)):
            raise PluginError(f"{word} {_quoted(plugin.name)}: expected a PlantModel subclass, found {_described(target)}")
        if inspect.isabstract(target):
            missing = ", ".join(sorted(target.__abstractmethods__))
            raise PluginError(f"{word} {_quoted(plugin.name)}: {_described(target)} does not define {missing}")
        return
    if isinstance(target, type):
        if not issubclass(target, base):
            raise PluginError(f"{word} {_quoted(plugin.name)}: expected a {base.__name__} subclass or a factory "
                              f"function, found {_described(target)}")
    elif not callable(target):
        raise PluginError(f"{word} {_quoted(plugin.name)}: expected a {base.__name__} subclass or a factory function, "
                          f"found {_described(target)}")


def _quoted(text: Any, limit: int = 120) -> str:
    """``repr(text)`` cut to ``limit`` characters: a reference in a message stays one short line."""
    shown = repr(text)
    return shown if len(shown) <= limit else shown[:limit - 4] + "...'"


def _shown(path: Any, limit: int = 240) -> str:
    """A path for a message: as it is when printable, else its repr; cut to ``limit`` characters."""
    text = str(path)
    text = text if text.isprintable() else repr(text)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _described(value: Any) -> str:
    if isinstance(value, type):
        return f"class {value.__module__}.{value.__qualname__}"
    if callable(value):
        return f"function {getattr(value, '__module__', '?')}.{getattr(value, '__qualname__', '?')}"
    return f"a {type(value).__name__}"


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
