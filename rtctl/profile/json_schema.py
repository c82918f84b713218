"""A JSON Schema (draft 2020-12) of the profile format, for editors (yaml-language-server) and CI.

Generated from the frozen dataclasses of :mod:`rtctl.profile.schema` and the
``Params`` of every installed plant, program and transport
(:func:`rtctl.plugins.available`), following the loader's own rules:

- a quantity field (``quantity("s")``) takes a number (SI) or a string
  ``"<number> <unit>"`` whose unit is one of its dimension's in
  :data:`rtctl.units.UNITS`, so ``period: 45 deg`` fails as the loader fails;
  a field in the channel's own unit (``"@unit"``) follows the ``unit`` key
  beside it (``if``/``then`` per dimension);
- ``Literal`` fields are enums, ``minimum``/``maximum`` the numbers' ranges,
  unknown keys are refused (``additionalProperties: false``), required keys
  are the fields without a default, descriptions are the fields' ``doc``;
- ``plant.params`` and ``controllers.*.params`` are chosen by ``plant.model``
  and ``kind`` (``if``/``then`` on the discriminator), ``io.links`` entries by
  transport name.  A reference (``./file.py:attr``) takes any params unless
  :func:`profile_schema` was given the profile that names it.

What the schema cannot say (cross references between keys, a channel the
plant does not have, a design with no solution) is still the loader's: run
``rtctl validate``.
"""

from __future__ import annotations

import dataclasses
import re
import types
import typing
from pathlib import Path
from typing import Any, Literal

from rtctl import plugins
from rtctl.errors import ConfigError
from rtctl.profile import schema
from rtctl.profile.loader import MAX_COUNT
from rtctl.units import UNITS

DRAFT = "https://json-schema.org/draft/2020-12/schema"
_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
#: profile key of each plugin kind's reference, and the dataclass holding it
_DISCRIMINATORS = {"plant": (schema.PlantConfig, "model"), "program": (schema.ControllerConfig, "kind")}


def quantity_pattern(dimension: str) -> str:
    """Regular expression of ``"<number> <unit>"`` for ``dimension`` (``"any"``: a unit of any dimension)."""
    if dimension == "any":
        symbols = {s for table in UNITS.values() for s in table}
    else:
        symbols = set(UNITS.get(dimension, {}))
    symbols.discard("")
    alternatives = "|".join(re.escape(s) for s in sorted(symbols, key=lambda s: (-len(s), s)))
    unit = rf"\s*(?:{alternatives})?" if alternatives else ""
    return rf"^\s*{_NUMBER}{unit}\s*$"


class _Generator:
    """Builds ``$defs`` as it walks the dataclasses; one definition per (dataclass, unit context)."""

    def __init__(self) -> None:
        self.defs: dict[str, dict] = {}
        self._names: dict[tuple[type, str | None], str] = {}
        self.problems: list[str] = []

    # -- dataclasses ---------------------------------------------------------------------
    def ref(self, tp: type, unit: str | None = None) -> dict:
        key = (tp, unit if _uses_unit(tp) else None)
        if key not in self._names:
            base = tp.__name__ if tp.__module__ == schema.__name__ else f"{tp.__module__}.{tp.__qualname__}"
            name = re.sub(r"[^A-Za-z0-9_.-]", "_", base + (f"@{key[1]}" if key[1] else ""))
            while name in self.defs:
                name += "_"
            self._names[key] = name
            self.defs[name] = {}
            self.defs[name].update(self.dataclass(tp, key[1]))
        return {"$ref": f"#/$defs/{self._names[key]}"}

    def dataclass(self, tp: type, unit: str | None) -> dict:
        hints = typing.get_type_hints(tp)
        fields = [f for f in dataclasses.fields(tp) if f.init and not (tp is schema.Profile and f.name == "path")]
        own_unit = any(f.name == "unit" for f in fields)
        out: dict[str, Any] = {"type": "object", "additionalProperties": False}
        doc = _first_paragraph(tp.__doc__)
        if doc and not doc.startswith(f"{tp.__name__}("):
            out["description"] = doc
        properties = {}
        for f in fields:
            properties[f.name] = self.field(f, hints[f.name], "any" if own_unit else unit)
            if f.name == "unit" and hints[f.name] is str:  # the loader takes a dimension of rtctl.units only
                properties[f.name]["enum"] = list(UNITS)
        out["properties"] = properties
        required = [f.name for f in fields if f.default is dataclasses.MISSING
                    and f.default_factory is dataclasses.MISSING]
        if required:
            out["required"] = required
        if own_unit and _uses_unit(tp, own=True):
            out["allOf"] = self.unit_branches(tp, fields, hints)
        return out

    def unit_branches(self, tp: type, fields, hints) -> list[dict]:
        """One ``if unit == D then`` per dimension: the own-unit fields' strings in D (absent: ``"1"``).

        The base properties check every number and the structure (units of any
        dimension); a branch only narrows the unit symbols of its strings.
        """
        dependent = [f for f in fields if f.name != "unit" and _depends_on_unit(f, hints[f.name])]
        branches = []
        for dimension in UNITS:
            condition = ({"properties": {"unit": {"const": dimension}}, "required": ["unit"]} if dimension != "1"
                         else {"anyOf": [{"properties": {"unit": {"const": "1"}}, "required": ["unit"]},
                                         {"not": {"required": ["unit"]}}]})
            then = {"properties": {f.name: self.in_unit(hints[f.name], f.metadata.get("unit") == "@unit", dimension)
                                   for f in dependent}}
            branches.append({"if": condition, "then": then})
        return branches

    def in_unit(self, tp: Any, own: bool, dimension: str) -> dict:
        """What narrows a value of type ``tp`` to ``dimension``'s unit symbols (``own``: a field in ``"@unit"``)."""
        origin, args = typing.get_origin(tp), typing.get_args(tp)
        if origin in (typing.Union, types.UnionType):
            options = [a for a in args if a is not type(None)]
            return self.in_unit(options[0], own, dimension) if len(options) == 1 else {}
        if dataclasses.is_dataclass(tp):
            hints = typing.get_type_hints(tp)
            return {"properties": {f.name: self.in_unit(hints[f.name], f.metadata.get("unit") == "@unit", dimension)
                                   for f in dataclasses.fields(tp) if _depends_on_unit(f, hints[f.name])}}
        if origin is tuple:
            if len(args) == 2 and args[1] is Ellipsis:
                return {"items": self.in_unit(args[0], own, dimension)}
            return {"prefixItems": [self.in_unit(a, own, dimension) for a in args]}
        if origin is dict:
            return {"additionalProperties": self.in_unit(args[1], own, dimension)}
        if tp is float and own:
            return self.unit(dimension)
        return {}

    def unit(self, dimension: str) -> dict:
        """A reference to the pattern of ``"<number> <unit>"`` in ``dimension`` (``""``: a plain number)."""
        name = re.sub(r"[^A-Za-z0-9_.-]", "_", f"unit.{dimension or 'none'}")
        if name not in self.defs:
            self.defs[name] = ({"pattern": quantity_pattern(dimension),
                                "description": f"a number (SI) or '<number> <unit>' in {dimension}"} if dimension
                               else {"pattern": rf"^\s*{_NUMBER}\s*$", "description": "a number"})
        return {"$ref": f"#/$defs/{name}"}

    def field(self, f: dataclasses.Field, tp: Any, unit: str | None) -> dict:
        meta = dict(f.metadata)
        out = self.type(tp, meta, unit)
        doc = meta.get("doc", "")
        dimension = meta.get("unit")
        if dimension == "@unit":
            dimension = unit if unit not in (None, "any") else "the channel's unit"
        if dimension and _is_quantity(tp):
            doc = (doc + "; " if doc else "") + (f"in {dimension}: a number (SI) or '<number> <unit>'"
                                                 if dimension != "1" else "a number, or '<number> %'")
        if doc:
            out = {**out, "description": doc}
        default = _json_default(f)
        if default is not dataclasses.MISSING:
            out = {**out, "default": default}
        return out

    # -- types ------------------------------------------------------------------------------
    def type(self, tp: Any, meta: dict, unit: str | None) -> dict:
        origin, args = typing.get_origin(tp), typing.get_args(tp)
        if origin in (typing.Union, types.UnionType):
            options = [self.type(a, meta, unit) for a in args if a is not type(None)]
            nullable = type(None) in args
            if len(options) == 1 and not nullable:
                return options[0]
            return {"anyOf": options + ([{"type": "null"}] if nullable else [])}
        if dataclasses.is_dataclass(tp):
            return self.ref(tp, unit)
        if tp is Any:
            return {}
        if origin is Literal:
            return {"enum": list(args)}
        if origin is tuple:
            if len(args) == 2 and args[1] is Ellipsis:
                bound = {"maxItems": meta["max_items"]} if meta.get("max_items") is not None else {}
                return {"type": "array", "items": self.type(args[0], meta, unit), **bound}
            return {"type": "array", "prefixItems": [self.type(a, meta, unit) for a in args],
                    "minItems": len(args), "maxItems": len(args), "items": False}
        if origin is dict:
            return {"type": "object", "additionalProperties": self.type(args[1], meta, unit)}
        if tp is bool:
            return {"type": "boolean"}
        if tp is str:
            return {"type": "string"}
        if tp is int:
            return {"type": "integer", **_range(meta, integer=True)}
        if tp is float:
            return self.quantity(meta, unit)
        return {}

    def quantity(self, meta: dict, unit: str | None) -> dict:
        dimension = meta.get("unit")
        if dimension == "@unit":
            dimension = unit or "1"
        number = {"type": "number", **_range(meta, integer=False)}
        return {"anyOf": [number, {"type": "string", **self.unit(dimension or "")}]}

    # -- plugins -----------------------------------------------------------------------------
    def params(self, kind: str, reference: str, origin: str | None = None) -> dict | None:
        try:
            params = plugins.params_type(kind, reference, origin)
        except ConfigError as exc:
            if not (kind == "transport" and "takes no link settings" in str(exc)):
                self.problems.append(f"{plugins.WORDS[kind]} {reference!r} left out: {str(exc).splitlines()[0]}")
            return None
        return self.ref(params)

    def discriminated(self, kind: str, references: dict[str, str | None]) -> None:
        """Add ``if <key> == NAME then params: NAME's Params`` to the dataclass holding ``kind``'s key."""
        holder, key = _DISCRIMINATORS[kind]
        definition = self.defs[self._names[(holder, None)]]
        branches = definition.setdefault("allOf", [])
        names = []
        for name, origin in references.items():
            params = self.params(kind, name, origin)
            if params is None:
                continue
            names.append(name)
            branches.append({"if": {"properties": {key: {"const": name}}, "required": [key]},
                             "then": {"properties": {"params": params}}})
        described = definition["properties"][key].get("description", "")
        definition["properties"][key] = {"type": "string", "description": described,
                                         "anyOf": [{"enum": sorted(set(names))}, {"pattern": ":"}]}
        definition["properties"]["params"] = {"type": "object",
                                              "description": f"the {key}'s Params (keys by {key})"}

    def links(self, references: dict[str, str | None]) -> None:
        io = self.defs[self._names[(schema.IOConfig, None)]]
        properties = {}
        for name, origin in references.items():
            params = self.params("transport", name, origin)
            if params is not None:
                properties[name] = params
        io["properties"]["links"] = {
            "type": "object", "description": "per-transport settings, keyed by transport name",
            "properties": properties, "patternProperties": {":": {"type": "object"}},
            "additionalProperties": False}


def profile_schema(profile: str | Path | None = None) -> tuple[dict, list[str]]:
    """The JSON Schema of a profile, and the plugins left out (one line each: a broken or clashing plugin).

    Parameters
    ----------
    profile
        A profile file whose own references (``./program.py:make``, ``my_pkg.plant:Tank``) are added
        with their Params.  It is read as YAML only, not validated: the schema helps to fix it.
    """
    generator = _Generator()
    name = generator.ref(schema.Profile)["$ref"].rpartition("/")[2]
    own = _references(profile) if profile is not None else {}
    for kind in ("plant", "program"):
        found = {p.name: None for p in plugins.available(kind)}
        found.update({r: str(profile) for r in own.get(kind, ())})
        generator.discriminated(kind, found)
    links = {p.name: None for p in plugins.available("transport")}
    links.update({r: str(profile) for r in own.get("transport", ())})
    generator.links(links)
    root = generator.defs.pop(name)  # at the top, not behind a $ref: what every editor reads
    document = {"$schema": DRAFT, "title": "rtctl machine profile",
                **root, "description": "A machine profile of rtctl (rtctl validate checks what a schema cannot).",
                "$defs": generator.defs}
    return document, generator.problems


def _references(path: str | Path) -> dict[str, list[str]]:
    """The plugin references (``module:attr``, ``./file.py:attr``) a profile file names, by kind."""
    import yaml

    try:
        data = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read the profile: {str(exc).splitlines()[0]}") from None
    found: dict[str, list[str]] = {"plant": [], "program": [], "transport": []}
    if not isinstance(data, dict):
        return found
    plant = data.get("plant")
    if isinstance(plant, dict) and isinstance(plant.get("model"), str):
        found["plant"].append(plant["model"])
    for config in (data.get("controllers") or {}).values() if isinstance(data.get("controllers"), dict) else ():
        if isinstance(config, dict) and isinstance(config.get("kind"), str):
            found["program"].append(config["kind"])
    io = data.get("io")
    if isinstance(io, dict) and isinstance(io.get("links"), dict):
        found["transport"].extend(k for k in io["links"] if isinstance(k, str))
    return {kind: [r for r in refs if plugins.is_reference(r)] for kind, refs in found.items()}


def _uses_unit(tp: type, own: bool = False, seen: frozenset = frozenset()) -> bool:
    """True when a field of ``tp`` (or of a dataclass under it, without its own unit) is in ``"@unit"``."""
    if tp in seen:
        return False
    hints = typing.get_type_hints(tp)
    fields = dataclasses.fields(tp)
    if not own and any(f.name == "unit" for f in fields):
        return False
    return any(_depends_on_unit(f, hints[f.name], seen | {tp}) for f in fields)


def _depends_on_unit(f: dataclasses.Field, tp: Any, seen: frozenset = frozenset()) -> bool:
    if f.metadata.get("unit") == "@unit":
        return True
    return any(dataclasses.is_dataclass(t) and _uses_unit(t, seen=seen) for t in _leaf_types(tp))


def _leaf_types(tp: Any) -> list:
    args = typing.get_args(tp)
    return [leaf for a in args for leaf in _leaf_types(a)] if args else [tp]


def _is_quantity(tp: Any) -> bool:
    return any(t is float for t in _leaf_types(tp))


def _range(meta: dict, integer: bool) -> dict:
    out = {}
    if meta.get("minimum") is not None:
        out["exclusiveMinimum" if meta.get("exclusive_minimum") else "minimum"] = meta["minimum"]
    if meta.get("maximum") is not None:
        out["maximum"] = meta["maximum"]
    elif integer:
        out["maximum"] = MAX_COUNT
    return out


def _json_default(f: dataclasses.Field) -> Any:
    value = f.default
    if value is dataclasses.MISSING:
        return value
    if isinstance(value, tuple) and all(isinstance(v, (str, int, float, bool)) for v in value):
        return list(value)
    if value is None or isinstance(value, (str, int, float, bool)):
        return value
    return dataclasses.MISSING


def _first_paragraph(doc: str | None) -> str:
    return " ".join((doc or "").strip().split("\n\n")[0].split())
