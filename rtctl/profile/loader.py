"""Load a machine profile from YAML into the frozen dataclasses of :mod:`rtctl.profile.schema`.

Everything is checked here, before anything runs: unknown keys, wrong types,
values out of range, missing required fields, unknown plugins.  Each problem is
one :class:`~rtctl.errors.ConfigError` line naming the file, line, key path,
what was expected and what was found.
"""

from __future__ import annotations

import dataclasses
import math
import os
import sys
import types
import typing
from pathlib import Path
from typing import Any, Literal


from rtctl import plugins
from rtctl.errors import ConfigError, FieldError
from rtctl.profile.checks import check_plant_names, check_profile
from rtctl.profile.fields import type_hints
from rtctl.profile.yaml_source import dotted, read_yaml
from rtctl.profile.schema import ControllerConfig, PlantConfig, Profile
from rtctl.units import parse_quantity

PROFILE_SUFFIX = ".yaml"
#: the largest whole number a field without its own maximum takes (counts, sizes, seeds)
MAX_COUNT = 2**31 - 1


def profile_dirs() -> list[Path]:
    """Where ``--profile NAME`` is looked for, in order."""
    dirs = [Path(p) for p in os.environ.get("RTCTL_PROFILES", "").split(os.pathsep) if p]
    dirs.append(Path.cwd() / "firmware_profiles")
    dirs.append(Path(__file__).resolve().parents[2] / "firmware_profiles")
    dirs.append(Path(sys.prefix) / "share" / "rtctl" / "firmware_profiles")
    unique: list[Path] = []
    for d in dirs:
        if d not in unique:
            unique.append(d)
    return unique


def find_profile(name_or_path: str) -> Path:
    """Resolve a profile name (``cp1h-cart``) or a path to its YAML file."""
    candidate = Path(name_or_path)
    if candidate.suffix in (".yaml", ".yml") or os.sep in name_or_path:
        if candidate.is_file():
            return candidate
        raise ConfigError(f"{name_or_path}: no such profile file")
    for directory in profile_dirs():
        path = directory / f"{name_or_path}{PROFILE_SUFFIX}"
        if path.is_file():
            return path
    known = sorted({p.stem for p in list_profiles()})
    hint = _close_matches(name_or_path, known)
    raise ConfigError(f"no profile {name_or_path!r} in {', '.join(str(d) for d in profile_dirs() if d.is_dir())}"
                      + (f"; did you mean {hint[0]!r}?" if hint else f"; known: {', '.join(known)}"))


def list_profiles() -> list[Path]:
    """Every profile file on the search path (first one of each name wins)."""
    seen: dict[str, Path] = {}
    for directory in profile_dirs():
        if directory.is_dir():
            for path in sorted(directory.glob(f"*{PROFILE_SUFFIX}")):
                seen.setdefault(path.stem, path)
    return list(seen.values())


def load_profile(name_or_path: str, overrides: dict[str, Any] | None = None) -> Profile:
    """Load, validate and freeze a profile.

    Parameters
    ----------
    name_or_path
        A name found by :func:`find_profile` or a path to a YAML file.
    overrides
        Nested mapping merged over the file's contents before validation
        (e.g. a tuning result or ``{"io": {"backend": URL}}``).
    """
    path = find_profile(name_or_path)
    data, marks = read_yaml(path)
    if overrides:
        data = _merge(data, overrides)
    converter = _Converter(str(path), marks)
    profile = converter.convert(data, Profile, ())
    profile = dataclasses.replace(profile, path=str(path))
    _check_cross_references(profile, converter)
    check_profile(profile, converter.error)
    _check_watched_signals(profile, converter)
    return profile


def read_override(path: str) -> dict[str, Any]:
    """A profile override file (e.g. what ``rtctl tune --output`` writes): a YAML mapping."""
    data, _ = read_yaml(Path(path))
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: an override must be a mapping of profile keys, found {type(data).__name__}")
    return data


def merge_overrides(*overrides: dict[str, Any] | None) -> dict[str, Any] | None:
    """Merge override mappings, later ones winning; None when there are none."""
    merged: Any = None
    for override in overrides:
        if override:
            merged = _merge(merged, override) if merged else override
    return merged


def convert_field(params_type: type, name: str, text: str, where: str) -> Any:
    """One field of a settings dataclass from text (a URL query value), checked like a profile value.

    ``where`` starts the error line, e.g. ``"io URL ?baud="``.
    """
    field = next(f for f in dataclasses.fields(params_type) if f.name == name)
    field_type = type_hints(params_type)[name]
    value: Any = text
    options = [a for a in typing.get_args(field_type) if a is not type(None)] or [field_type]
    if options[0] is int:
        try:
            value = int(text, 0)
        except ValueError:
            raise ConfigError(f"{where}{text}: expected a whole number") from None
    elif options[0] is bool:
        value = {"true": True, "1": True, "false": False, "0": False}.get(text.lower(), text)
    converter = _Converter(where.rstrip("=?"), {})
    try:
        return converter.convert(value, field_type, (name,), dict(field.metadata))
    except ConfigError as exc:
        raise ConfigError(f"{where}{text}: {str(exc).split(': ', 2)[-1]}") from None


def locate(path: str, keypath: tuple) -> str:
    """``file:line: dotted.key`` of ``keypath`` in the profile at ``path`` (for errors found after loading)."""
    try:
        _, marks = read_yaml(Path(path))
    except ConfigError:
        marks = {}
    where = _Converter(path, marks).error(keypath, "", "").args[0].split(": ", 1)[0]
    return f"{where}: {dotted(keypath)}"


def _merge(base: Any, override: Any) -> Any:
    if isinstance(base, dict) and isinstance(override, dict):
        merged = dict(base)
        for key, value in override.items():
            merged[key] = _merge(base[key], value) if key in base else value
        return merged
    return override


def _close_matches(word: str, choices: list[str]) -> list[str]:
    """The "did you mean" of an error: ``difflib.get_close_matches(word, choices, n=1)`` (difflib only then)."""
    import difflib

    return difflib.get_close_matches(word, choices, n=1)


def _short_repr(value: Any, limit: int = 80) -> str:
    """repr(value), cut to ``limit`` characters (a huge number or string stays one short line)."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > 10**30:
        return f"<an integer of about {int(value.bit_length() * 0.30103) + 1} digits>"
    text = repr(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."




# -- conversion --------------------------------------------------------------------------

class _Converter:
    def __init__(self, filename: str, marks: dict[tuple, int]) -> None:
        self.filename = filename
        self.marks = marks
        #: a plugin's Params type -> (kind, reference) of the plugin, for errors its __post_init__ raises
        self.plugins_of: dict[type, tuple[str, str]] = {}

    def error(self, keypath: tuple, expected: str, found: Any) -> ConfigError:
        line = None
        for n in range(len(keypath), -1, -1):
            if keypath[:n] in self.marks:
                line = self.marks[keypath[:n]]
                break
        where = f"{self.filename}:{line}" if line else self.filename
        shown = found if isinstance(found, str) and found.startswith("<") else _short_repr(found)
        return ConfigError(f"{where}: {dotted(keypath) or 'top level'}: expected {expected}, found {shown}")

    def plugin_error(self, keypath: tuple, exc: ConfigError) -> ConfigError:
        """A plugin lookup's error, behind the profile line and key that named the reference."""
        line = self.error(keypath, "", "").args[0].split(": ", 1)[0]
        return plugins.PluginError(f"{line}: {dotted(keypath)}: {exc}")

    def convert(self, value: Any, tp: Any, keypath: tuple, meta: dict | None = None,
                unit: str | None = None) -> Any:
        meta = meta or {}
        origin = typing.get_origin(tp)
        args = typing.get_args(tp)
        if origin in (typing.Union, types.UnionType):
            options = [a for a in args if a is not type(None)]
            if value is None and type(None) in args:
                return None
            if len(options) == 1:
                return self.convert(value, options[0], keypath, meta, unit)
            raise self.error(keypath, f"one of {options}", value)
        if dataclasses.is_dataclass(tp):
            return self.convert_dataclass(value, tp, keypath, unit)
        if tp is Any:
            return value
        if origin is Literal:
            if value not in args:
                raise self.error(keypath, "one of " + ", ".join(repr(a) for a in args), value)
            return value
        if origin is tuple:
            if not isinstance(value, list):
                raise self.error(keypath, "a list", value)
            if meta.get("max_items") is not None and len(value) > meta["max_items"]:
                raise self.error(keypath, f"at most {meta['max_items']} items", f"<{len(value)} items>")
            if len(args) == 2 and args[1] is Ellipsis:
                return tuple(self.convert(v, args[0], keypath + (i,), meta, unit) for i, v in enumerate(value))
            if len(value) != len(args):
                raise self.error(keypath, f"a list of {len(args)} values", value)
            return tuple(self.convert(v, a, keypath + (i,), meta, unit) for i, (v, a) in enumerate(zip(value, args)))
        if origin is dict:
            if not isinstance(value, dict):
                raise self.error(keypath, "a mapping", value)
            return {k: self.convert(v, args[1], keypath + (k,), meta, unit) for k, v in value.items()}
        if tp is bool:
            if not isinstance(value, bool):
                raise self.error(keypath, "true or false", value)
            return value
        if tp is str:
            if not isinstance(value, str):
                raise self.error(keypath, "a string", value)
            return value
        if tp is int:
            if isinstance(value, bool) or not isinstance(value, int):
                raise self.error(keypath, "a whole number", value)
            return self.check_range(value, keypath, meta)
        if tp is float:
            return self.check_range(self.quantity(value, keypath, meta, unit), keypath, meta)
        raise self.error(keypath, f"a value of type {tp}", value)

    def quantity(self, value: Any, keypath: tuple, meta: dict, unit: str | None) -> float:
        dimension = meta.get("unit")
        if dimension == "@unit":
            dimension = unit or "1"
        try:
            if dimension is None:
                if isinstance(value, bool) or not isinstance(value, (int, float, str)):
                    raise ValueError("a number")
                return float(value)
            return parse_quantity(value, dimension)
        except (ValueError, KeyError, OverflowError) as exc:
            expected = str(exc) if dimension else "a number"
            raise self.error(keypath, expected.removesuffix(f", got {value!r}").split(", got ")[0], value) from None

    def check_range(self, value: float, keypath: tuple, meta: dict) -> Any:
        """Refuse NaN and +-inf (no profile field takes them) and values outside the field's range.

        A whole number without a stated maximum is bounded by :data:`MAX_COUNT`.
        """
        if isinstance(value, float) and not math.isfinite(value):
            raise self.error(keypath, "a finite number", value)
        low, high = meta.get("minimum"), meta.get("maximum")
        if high is None and isinstance(value, int):
            high = MAX_COUNT
        if low is not None and (value < low or (meta.get("exclusive_minimum") and value == low)):
            op = ">" if meta.get("exclusive_minimum") else ">="
            raise self.error(keypath, f"a value {op} {low:g} (SI)", value)
        if high is not None and value > high:
            raise self.error(keypath, f"a value <= {high:g} (SI)", value)
        return value

    def convert_dataclass(self, value: Any, tp: type, keypath: tuple, inherited_unit: str | None = None) -> Any:
        if isinstance(value, tp):
            return value
        if not isinstance(value, dict):
            raise self.error(keypath, f"a mapping of {tp.__name__} settings", value)
        fields = {f.name: f for f in dataclasses.fields(tp) if f.init}
        hints = type_hints(tp)
        for key in value:
            if key not in fields or (tp is Profile and key == "path"):
                hint = _close_matches(str(key), list(fields))
                raise self.error(keypath + (key,), "a known key" + (f" (did you mean {hint[0]!r}?)" if hint else
                                 f" ({', '.join(fields)})"), f"<unknown key {key!r}>")
        unit = value.get("unit") if isinstance(value.get("unit"), str) else inherited_unit
        if unit is not None and "unit" in fields:
            from rtctl.units import UNITS
            if unit not in UNITS:
                raise self.error(keypath + ("unit",), f"a dimension ({', '.join(UNITS)})", unit)
        kwargs: dict[str, Any] = {}
        for name, field in fields.items():
            sub = keypath + (name,)
            if name not in value:
                if field.default is dataclasses.MISSING and field.default_factory is dataclasses.MISSING:
                    raise self.error(sub, f"a value for required key {name!r}", "<nothing>")
                continue
            field_type = hints[name]
            if name == "params" and tp in (PlantConfig, ControllerConfig):
                field_type = self.plugin_params(tp, value, keypath)
            elif name == "links" and tp.__name__ == "IOConfig":
                kwargs[name] = self.convert_links(value[name], sub)
                continue
            kwargs[name] = self.convert(value[name], field_type, sub, dict(field.metadata), unit)
        try:
            return tp(**kwargs)
        except FieldError as exc:
            raise self.error(keypath + exc.key, exc.expected, exc.found) from None
        except Exception as exc:
            user = plugins.user_code_error(tp, exc, *self.plugins_of.get(tp, ()))
            if user is not None:        # a user's Params refused its settings: its traceback, behind the line
                raise self.plugin_error(keypath, user) from None
            if not isinstance(exc, (TypeError, ValueError)):
                raise
            raise self.error(keypath, f"consistent {tp.__name__} settings", f"<{exc}>") from None

    def plugin_params(self, tp: type, value: dict, keypath: tuple) -> type:
        key, kind = ("model", "plant") if tp is PlantConfig else ("kind", "program")
        name = value.get(key)
        if not isinstance(name, str):
            raise self.error(keypath + (key,), f"the name of a {kind}", name)
        try:
            params = plugins.params_type(kind, name, self.filename)
        except ConfigError as exc:
            raise self.plugin_error(keypath + (key,), exc) from None
        self.plugins_of[params] = (kind, name)
        return params

    def convert_links(self, value: Any, keypath: tuple) -> dict[str, Any]:
        if value is None:
            return {}
        if not isinstance(value, dict):
            raise self.error(keypath, "a mapping of transport name to its settings", value)
        links = {}
        for name, settings in value.items():
            try:
                params = plugins.params_type("transport", name, self.filename)
            except ConfigError as exc:
                raise self.plugin_error(keypath + (name,), exc) from None
            links[name] = self.convert(settings, params, keypath + (name,))
        return links


def _check_cross_references(profile: Profile, converter: _Converter) -> None:
    if profile.controller not in profile.controllers:
        raise converter.error(("controller",), f"one of the controllers ({', '.join(profile.controllers)})",
                              profile.controller)
    names = [c.name for c in profile.io.inputs] + [c.name for c in profile.io.outputs]
    for i, name in enumerate(names):
        if name in names[:i]:
            raise converter.error(("io",), "unique channel names", name)
    if profile.plant is not None:
        try:
            plugins.resolve("plant", profile.plant.model, profile.path)
        except ConfigError as exc:
            raise converter.plugin_error(("plant", "model"), exc) from None
    try:
        scheme = profile.io.backend.split("://", 1)[0]
        if not plugins.find("transport", scheme, profile.path).is_built_in:
            plugins.resolve("transport", scheme, profile.path)  # a user's: imported and checked now
    except ConfigError as exc:
        raise converter.plugin_error(("io", "backend"), exc) from None
    check_plant_names(profile, converter.error)
    if profile.machine is not None:
        try:
            plugins.resolve("machine", profile.machine, profile.path)
        except ConfigError as exc:
            raise converter.plugin_error(("machine",), exc) from None


def _check_watched_signals(profile: Profile, converter: _Converter) -> None:
    """``status`` sources and units, ``hmi`` register controllers and ``balance`` channels name what the profile has."""
    from rtctl.units import unit_factor

    dimensions = {f"input:{c.name}": c.unit for c in profile.io.inputs}
    dimensions.update({f"output:{c.name}": c.unit for c in profile.io.outputs})
    for i, field in enumerate(profile.status):
        for key in ("source", "negative_when"):
            source = getattr(field, key)
            if source is not None and source not in dimensions and not source.startswith("trace:"):
                raise converter.error(("status", i, key), "input:NAME or output:NAME of a channel "
                                      f"({', '.join(dimensions)}) or trace:NAME", source)
        try:
            unit_factor(field.display_unit, dimensions.get(field.source, "any"))
        except ValueError as exc:
            raise converter.error(("status", i, "display_unit"), str(exc).split(", got ")[0], field.display_unit) from None
    for i, register in enumerate(profile.hmi.registers if profile.hmi else ()):
        for name in register.controllers:
            if name not in profile.controllers:
                raise converter.error(("hmi", "registers", i, "controllers"),
                                      f"controllers of the profile ({', '.join(profile.controllers)})", name)
    if profile.balance is not None:
        for key in ("angle", "position"):
            name = getattr(profile.balance, key)
            if name is not None and f"input:{name}" not in dimensions:
                raise converter.error(("balance", key), f"an input channel ({', '.join(c.name for c in profile.io.inputs)})",
                                      name)
