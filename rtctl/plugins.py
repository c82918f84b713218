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
import hashlib
import importlib
import importlib.metadata
import importlib.util
import os
import sys
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rtctl.errors import ConfigError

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
        """The target's one-line summary (its ``summary`` attribute or the first line of its docstring)."""
        target = self.load()
        text = getattr(target, "summary", None)
        if not isinstance(text, str) or not text:
            text = (getattr(target, "__doc__", None) or "").strip()
        return text.splitlines()[0] if text else ""


# -- entry points ----------------------------------------------------------------------------

@functools.cache
def _entry_points(kind: str) -> dict[str, tuple[Plugin, ...]]:
    """Every entry point of ``kind``'s group by name (several when distributions clash)."""
    found: dict[str, list[Plugin]] = {}
    for point in importlib.metadata.entry_points(group=GROUPS[kind]):
        dist = getattr(point, "dist", None)
        dist_name = dist.metadata["Name"] if dist is not None else "?"
        origin = "built-in" if dist_name == BUILT_IN else f"package {dist_name} {dist.version if dist else '?'}"
        plugin = Plugin(kind, point.name, point.value, origin)
        if plugin not in found.setdefault(point.name, []):
            found[point.name].append(plugin)
    return {name: tuple(plugins) for name, plugins in found.items()}


def available(kind: str) -> list[Plugin]:
    """Every installed plugin of ``kind`` (built-in first, then by name); clashing names appear once each."""
    plugins = [p for group in _entry_points(kind).values() for p in group]
    return sorted(plugins, key=lambda p: (p.origin != "built-in", p.name, p.origin))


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
        raise PluginError(f"expected the name of a {word} or a module:attribute reference, found {reference!r}")
    if not is_reference(reference):
        points = _entry_points(kind)
        if reference not in points:
            known = ", ".join(sorted(points)) or "none installed"
            raise PluginError(f"unknown {word} {reference!r}; known: {known} "
                              f"(or a module:attribute or ./file.py:attribute reference)")
        claims = points[reference]
        if len(claims) > 1:
            raise PluginError(f"{word} {reference!r} is claimed by more than one distribution "
                              f"({'; '.join(f'{p.origin}: {p.value}' for p in claims)}); uninstall one or "
                              f"name the target as module:attribute")
        return claims[0]
    where, _, attribute = reference.rpartition(":")
    if not where or not attribute or not all(part.isidentifier() for part in attribute.split(".")):
        raise PluginError(f"{word} reference {reference!r}: expected module:attribute or ./file.py:attribute")
    if where.endswith(".py") or "/" in where or os.sep in where:
        path = Path(where)
        if not path.is_absolute():
            path = _base(origin) / path
        return Plugin(kind, reference, f"{path}:{attribute}", f"file {path}")
    if not all(part.isidentifier() for part in where.split(".")):
        raise PluginError(f"{word} reference {reference!r}: {where!r} is not a module name "
                          "(a file is written ./file.py:attribute)")
    return Plugin(kind, reference, reference, f"module {where} (import root {_base(origin)})")


def resolve(kind: str, reference: str, origin: str | os.PathLike | None = None) -> Any:
    """Import and return the target ``reference`` names, checked for ``kind``."""
    plugin = find(kind, reference, origin)
    if not plugin.origin.startswith("file "):
        _add_import_root(_base(origin))
    return plugin.load()


def params_type(kind: str, reference: str, origin: str | os.PathLike | None = None) -> type:
    """The frozen ``Params`` dataclass of a plugin (see the table above)."""
    target = resolve(kind, reference, origin)
    params = getattr(target, "Params", None)
    if params is None and not isinstance(target, type):
        params = getattr(sys.modules.get(getattr(target, "__module__", ""), None), "Params", None)
    if params is None:
        if kind == "transport":
            raise PluginError(f"transport {reference!r} takes no link settings (it defines no Params)")
        raise PluginError(f"{WORDS[kind]} {reference!r}: {_described(target)} defines no Params dataclass")
    if not (isinstance(params, type) and dataclasses.is_dataclass(params)):
        raise PluginError(f"{WORDS[kind]} {reference!r}: its Params is {_described(params)}, expected a dataclass "
                          "(@dataclass(frozen=True, kw_only=True) with fields from rtctl.api)")
    return params


# -- loading --------------------------------------------------------------------------------

def _base(origin: str | os.PathLike | None) -> Path:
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
                raise PluginError(f"{word} {plugin.name!r}: no module named {exc.name!r} "
                                  f"({plugin.origin})") from None
            raise _failure(plugin, exc) from None
        except Exception as exc:  # the user's module raised while importing: show its own traceback
            raise _failure(plugin, exc) from None
    target: Any = module
    for part in attribute.split("."):
        if not hasattr(target, part):
            names = [n for n in dir(target) if not n.startswith("_")]
            raise PluginError(f"{word} {plugin.name!r}: module {module.__name__!r} has no attribute {part!r}"
                              + (f" (it has {', '.join(names[:12])})" if names else ""))
        target = getattr(target, part)
    _check_type(plugin, target)
    return target


def _import_file(plugin: Plugin, path: Path) -> Any:
    word = WORDS[plugin.kind]
    if not path.is_file():
        raise PluginError(f"{word} {plugin.name!r}: no such file {path}")
    name = path.stem
    if not name.isidentifier():
        raise PluginError(f"{word} {plugin.name!r}: {path.name} cannot be imported (its stem {name!r} "
                          "is not a Python identifier)")
    loaded = sys.modules.get(name)
    if loaded is not None:
        known = getattr(loaded, "__file__", None)
        if known and (_same_file(Path(known), path) or _same_bytes(Path(known), path)):
            return loaded
        raise PluginError(f"{word} {plugin.name!r}: a different module named {name!r} is already imported "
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
    try:
        return hashlib.sha256(a.read_bytes()).digest() == hashlib.sha256(b.read_bytes()).digest()
    except OSError:
        return False


def _failure(plugin: Plugin, exc: BaseException) -> PluginError:
    """One line naming the reference, then the user's own traceback (rtctl's and importlib's frames left out)."""
    frames = [f for f in traceback.extract_tb(exc.__traceback__)
              if not f.filename.startswith(_RTCTL_ROOT) and "importlib" not in f.filename
              and not f.filename.startswith("<frozen")]
    lines = traceback.format_list(frames) + traceback.format_exception_only(type(exc), exc)
    text = "".join(lines).rstrip()
    return PluginError(f"{WORDS[plugin.kind]} {plugin.name!r} raised while importing "
                       f"({plugin.origin}):\nTraceback (most recent call last):\n{text}")


def _check_type(plugin: Plugin, target: Any) -> None:
    kind, word = plugin.kind, WORDS[plugin.kind]
    if kind == "machine":
        from rtctl.machine import Machine

        if not (isinstance(target, Machine) or (isinstance(target, type) and issubclass(target, Machine))):
            raise PluginError(f"{word} {plugin.name!r}: expected a Machine (rtctl.api.Machine) instance or "
                              f"subclass, found {_described(target)}")
        return
    if kind == "plant":
        from rtctl.plant.model import PlantModel

        if not (isinstance(target, type) and issubclass(target, PlantModel)):
            raise PluginError(f"{word} {plugin.name!r}: expected a PlantModel subclass, found {_described(target)}")
        return
    if kind == "program":
        from rtctl.control.program import Program as base
    else:
        from rtctl.transports.base import Transport as base
    if isinstance(target, type):
        if not issubclass(target, base):
            raise PluginError(f"{word} {plugin.name!r}: expected a {base.__name__} subclass or a factory "
                              f"function, found {_described(target)}")
    elif not callable(target):
        raise PluginError(f"{word} {plugin.name!r}: expected a {base.__name__} subclass or a factory function, "
                          f"found {_described(target)}")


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
