"""A profile's YAML read into plain Python values, with the line of every key path.

Bounded and strict: at most :data:`MAX_PROFILE_BYTES` of UTF-8 text, at most
:data:`MAX_NODES` values (aliases counted each time they are used, so an alias
bomb is refused, not expanded) and :data:`MAX_DEPTH` levels; only plain YAML
values (no tags such as ``!!python/...``); merge keys ``<<`` resolved.  Each
problem is one :class:`~rtctl.errors.ConfigError` line with the file and line.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml
from yaml.composer import Composer
from yaml.resolver import Resolver

from rtctl.errors import ConfigError

try:                        # libyaml's parser (5 x faster); the composer above it stays Python, to bound it
    from yaml.cyaml import CParser as _Parser
except ImportError:         # PyYAML without libyaml: its pure-Python reader, scanner and parser
    class _Parser(yaml.reader.Reader, yaml.scanner.Scanner, yaml.parser.Parser):
        def __init__(self, stream: str) -> None:
            yaml.reader.Reader.__init__(self, stream)
            yaml.scanner.Scanner.__init__(self)
            yaml.parser.Parser.__init__(self)


def dotted(keypath: tuple) -> str:
    text = ""
    for part in keypath:
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else str(part))
    return text


#: the largest profile file read, bytes, and the most YAML nodes (after aliases) and nesting levels in it
MAX_PROFILE_BYTES = 4 * 1024 * 1024
MAX_NODES = 40_000
MAX_DEPTH = 64

_MAP_TAG = "tag:yaml.org,2002:map"
_SEQ_TAG = "tag:yaml.org,2002:seq"
_MERGE_TAG = "tag:yaml.org,2002:merge"
#: the scalar tags a profile may carry (plain YAML values); anything else (``!foo``, ``!!python/...``) is refused
_TIMESTAMP_TAG = "tag:yaml.org,2002:timestamp"
_SCALAR_TAGS = {f"tag:yaml.org,2002:{name}" for name in ("str", "int", "float", "bool", "null")}


def read_yaml(path: Path) -> tuple[Any, dict[tuple, int]]:
    """The file's values and ``{key path: line}``; a malformed, oversized or binary file is one ConfigError line."""
    text = read_text(path)
    loader = _BoundedLoader(text)
    try:
        node = loader.get_single_node()
    except _TooLarge as exc:
        raise ConfigError(f"{path}:{exc.line}: expected {exc.expected}, found {exc.found}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"{path}:{mark.line + 1}" if mark else str(path)
        problem = getattr(exc, "problem", None) or str(exc)
        if "nesting depth" in problem:  # libyaml's own bound (1000 levels), met first when its scanner looks ahead
            raise ConfigError(f"{where}: expected at most {MAX_DEPTH} levels of nesting, found deeper nesting") from None
        raise ConfigError(f"{where}: malformed YAML: {problem}") from None
    finally:
        loader.dispose()
    if node is None:
        raise ConfigError(f"{path}: the profile is empty")
    marks: dict[tuple, int] = {}
    return _Builder(path, marks).build(node, ()), marks


def read_text(path: Path) -> str:
    """The file as UTF-8 text; a binary, non-UTF-8 or oversized file is one ConfigError line."""
    try:
        with open(path, "rb") as handle:
            data = handle.read(MAX_PROFILE_BYTES + 1)
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read profile: {exc.strerror or exc}") from None
    if len(data) > MAX_PROFILE_BYTES:
        raise ConfigError(f"{path}: expected a profile of at most {MAX_PROFILE_BYTES // 1024 // 1024} MiB, "
                          "found a larger file")
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise ConfigError(f"{path}: expected UTF-8 text, found UTF-16 (a byte-order mark); save it as UTF-8")
    if b"\x00" in data:
        raise ConfigError(f"{path}: expected UTF-8 text, found a binary file (NUL byte at offset {data.index(0)})")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        raise ConfigError(f"{path}:{line}: expected UTF-8 text, found byte 0x{data[exc.start]:02x} "
                          f"(latin-1 or another encoding?); save it as UTF-8") from None
    return text.removeprefix("\ufeff")


class _TooLarge(Exception):
    """More than :data:`MAX_DEPTH` levels or :data:`MAX_NODES` nodes met while composing, at ``line`` (1-based)."""

    def __init__(self, line: int, expected: str, found: str) -> None:
        super().__init__(line)
        self.line, self.expected, self.found = line, expected, found


class _BoundedLoader(Composer, _Parser, Resolver):
    """YAML text -> nodes (the safe resolver), composing stops at the first node deeper than :data:`MAX_DEPTH` or past :data:`MAX_NODES`.

    The composer pulls events as it needs them, so a file of 100 000 ``[`` is
    refused after reading about :data:`MAX_DEPTH` of them, in at most
    ``MAX_DEPTH`` levels of Python recursion, and a file of a million short
    list items after :data:`MAX_NODES` of them (aliases are counted later, by
    the builder, each time they are used).
    """

    def __init__(self, stream: str) -> None:
        _Parser.__init__(self, stream)
        Composer.__init__(self)
        Resolver.__init__(self)
        self.depth = 0
        self.nodes = 0

    def compose_node(self, parent, index):
        self.nodes += 1
        if self.depth > MAX_DEPTH:
            raise _TooLarge(self.peek_event().start_mark.line + 1, f"at most {MAX_DEPTH} levels of nesting",
                            "deeper nesting")
        if self.nodes > MAX_NODES:
            raise _TooLarge(self.peek_event().start_mark.line + 1, f"at most {MAX_NODES} YAML values", "more")
        self.depth += 1
        try:
            return super().compose_node(parent, index)
        finally:
            self.depth -= 1


_CONSTRUCTOR = yaml.constructor.SafeConstructor()
#: tag -> the safe constructor's function for that plain scalar, called directly: ``construct_object`` would
#: also keep every node and its value in the shared constructor's ``constructed_objects``, for good
_SCALAR_CONSTRUCTORS = {tag: yaml.constructor.SafeConstructor.yaml_constructors[tag] for tag in _SCALAR_TAGS}


class _Builder:
    """YAML nodes -> plain Python values, recording each key path's line; merge keys ``<<`` resolved.

    Bounded: at most :data:`MAX_DEPTH` levels and :data:`MAX_NODES` nodes (aliases count
    each time they are used, so an alias bomb is refused, not expanded).
    """

    def __init__(self, path: Path, marks: dict[tuple, int]) -> None:
        self.path = path
        self.marks = marks
        self.nodes = 0

    def fail(self, node: yaml.Node, keypath: tuple, expected: str, found: str) -> ConfigError:
        return ConfigError(f"{self.path}:{node.start_mark.line + 1}: {dotted(keypath) or 'top level'}: "
                           f"expected {expected}, found {found}")

    def build(self, node: yaml.Node, keypath: tuple, depth: int = 0) -> Any:
        self.nodes += 1
        if self.nodes > MAX_NODES:
            raise self.fail(node, keypath, f"at most {MAX_NODES} YAML values", "more (aliases expanded)")
        if depth > MAX_DEPTH:
            raise self.fail(node, keypath, f"at most {MAX_DEPTH} levels of nesting", "deeper nesting")
        self.marks.setdefault(keypath, node.start_mark.line + 1)
        if isinstance(node, yaml.MappingNode):
            if node.tag != _MAP_TAG:
                raise self.fail(node, keypath, "a plain mapping", f"tag {node.tag!r}")
            return self.mapping(node, keypath, depth)
        if isinstance(node, yaml.SequenceNode):
            if node.tag != _SEQ_TAG:
                raise self.fail(node, keypath, "a plain list", f"tag {node.tag!r}")
            return [self.build(v, keypath + (i,), depth + 1) for i, v in enumerate(node.value)]
        if node.tag == _TIMESTAMP_TAG:
            return node.value  # an unquoted date in a description: its text
        construct = _SCALAR_CONSTRUCTORS.get(node.tag)
        if construct is None:
            raise self.fail(node, keypath, "a plain value (string, number, true/false, null)", f"tag {node.tag!r}")
        try:
            return construct(_CONSTRUCTOR, node)
        except (yaml.YAMLError, ValueError, OverflowError) as exc:
            raise self.fail(node, keypath, "a readable value", f"{node.value!r} ({exc})") from None

    def mapping(self, node: yaml.MappingNode, keypath: tuple, depth: int) -> dict[str, Any]:
        result: dict[str, Any] = {}
        merges = []
        for key_node, value_node in node.value:
            if key_node.tag == _MERGE_TAG:
                merges.extend(value_node.value if isinstance(value_node, yaml.SequenceNode) else [value_node])
                continue
            key = self.build(key_node, keypath, depth + 1) if isinstance(key_node, yaml.ScalarNode) else key_node
            if not isinstance(key, str):
                shown = repr(key) if isinstance(key, (int, float, bool)) or key is None else "a mapping or list"
                raise self.fail(key_node, keypath, "keys that are strings", shown)
            if key in result:
                raise self.fail(key_node, keypath + (key,), "each key once", "a duplicate key")
            self.marks.setdefault(keypath + (key,), key_node.start_mark.line + 1)
            result[key] = self.build(value_node, keypath + (key,), depth + 1)
        for source in merges:  # '<<: *anchor': the anchor's keys, where not given explicitly (first merge wins)
            value = self.build(source, keypath, depth + 1)
            if not isinstance(value, dict):
                raise self.fail(source, keypath, "a mapping (or a list of mappings) after '<<'", type(value).__name__)
            for key, item in value.items():
                result.setdefault(key, item)
        return result
