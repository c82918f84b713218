"""Whether a plugin's ``Params`` dataclass is one a profile can fill: every field of a type the loader converts.

Checked when a profile names the plugin (:func:`rtctl.plugins.params_type`), so a field no YAML value can
give (``list[float]``, a class of the user's) is one line at load, not a surprise when the key is first used.
"""

from __future__ import annotations

import dataclasses
import functools
import types
import typing
from typing import Any

from rtctl.profile.fields import type_hints

#: the field types a profile value converts to (rtctl.profile.loader), besides Literal, unions with None,
#: tuples, dict[str, X] and nested dataclasses
_SCALARS = (bool, int, float, str)


@functools.cache
def params_problem(params: type) -> str:
    """Why the loader cannot fill ``params`` from a profile ("" when it can)."""
    try:
        hints = type_hints(params)
    except Exception as exc:  # an annotation naming something that is not imported
        return f"has an annotation that does not resolve ({type(exc).__name__}: {exc})"
    for field in dataclasses.fields(params):
        if not field.init:
            continue
        bad = _unconvertible(hints.get(field.name, Any))
        if bad is not None:
            return (f"field {field.name!r} has type {_type_name(bad)}, which a profile value cannot give "
                    "(expected bool, int, float, str, Literal[...], tuple[...], dict[str, ...], X | None "
                    "or a dataclass of these)")
    return ""


def _unconvertible(tp: Any, depth: int = 0) -> Any:
    """The part of type ``tp`` the profile loader cannot convert to, or None."""
    if tp is Any or tp in _SCALARS or depth > 8:
        return None
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin is typing.Literal:
        return None
    if origin in (typing.Union, types.UnionType):
        options = [a for a in args if a is not type(None)]
        return tp if len(options) != 1 else _unconvertible(options[0], depth + 1)
    if origin is tuple:
        inner = args[:1] if len(args) == 2 and args[1] is Ellipsis else args
        return next((bad for a in inner if (bad := _unconvertible(a, depth + 1)) is not None), None) if inner else tp
    if origin is dict:
        if not args or args[0] is not str:
            return tp
        return _unconvertible(args[1], depth + 1)
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        return None if not params_problem(tp) else tp
    return tp


def _type_name(tp: Any) -> str:
    return tp.__qualname__ if isinstance(tp, type) and not typing.get_args(tp) else repr(tp).replace("typing.", "")
