"""``@record``: ``@dataclass(frozen=True)`` whose ``__eq__``, ``__hash__`` and ``__repr__`` are shared, not compiled.

Python 3.11's :func:`dataclasses.dataclass` writes the source of every
generated method and compiles it with ``exec``, one method at a time, per
class: for a frozen class ``__init__``, ``__repr__``, ``__eq__``,
``__setattr__``, ``__delattr__`` and ``__hash__``.  The profile schema and the
plugins' ``Params`` are many such classes, all created when ``rtctl run``
starts.  :func:`record` lets :mod:`dataclasses` generate ``__init__`` and the
frozen ``__setattr__`` / ``__delattr__`` as before, and gives the class
``__eq__``, ``__hash__`` and ``__repr__`` made from closures over its field
names, which behave as the generated ones do:

- ``__eq__``: the tuples of the ``compare`` fields when ``other`` is of the
  very same class, else ``NotImplemented``;
- ``__hash__``: ``hash`` of the tuple of the fields with ``hash=True``, or
  ``compare`` when ``hash`` is None;
- ``__repr__``: ``QualName(field=value!r, ...)`` over the ``repr`` fields,
  ``...`` for an object already being shown by the same thread.

A method the class body defines itself is kept, as :mod:`dataclasses` keeps it.
What differs is only ``__dataclass_params__``, which records ``eq=False,
repr=False`` (nothing in rtctl reads it).
"""

from __future__ import annotations

import _thread
import dataclasses
import operator
from collections.abc import Callable
from typing import Any, TypeVar

T = TypeVar("T", bound=type)


def record(cls: T | None = None, /, *, kw_only: bool = False) -> Any:
    """``@dataclass(frozen=True, kw_only=kw_only)`` with the shared ``__eq__``, ``__hash__`` and ``__repr__``."""
    if cls is None:
        return lambda inner: record(inner, kw_only=kw_only)
    explicit_hash = cls.__dict__.get("__hash__", dataclasses.MISSING)
    has_explicit_hash = not (explicit_hash is dataclasses.MISSING
                             or (explicit_hash is None and "__eq__" in cls.__dict__))
    made = dataclasses.dataclass(cls, frozen=True, kw_only=kw_only, eq=False, repr=False)
    fields = dataclasses.fields(made)
    compared = _values([f.name for f in fields if f.compare])
    hashed = _values([f.name for f in fields if (f.compare if f.hash is None else f.hash)])
    shown = [f.name for f in fields if f.repr]

    def __eq__(self: Any, other: Any) -> Any:
        if other.__class__ is self.__class__:
            return compared(self) == compared(other)
        return NotImplemented

    def __hash__(self: Any) -> int:
        return hash(hashed(self))

    showing: set[tuple[int, int]] = set()   # (object, thread) being shown: a recursive repr is "..."

    def __repr__(self: Any) -> str:
        key = id(self), _thread.get_ident()
        if key in showing:
            return "..."
        showing.add(key)
        try:
            return (self.__class__.__qualname__ + "("
                    + ", ".join(f"{name}={getattr(self, name)!r}" for name in shown) + ")")
        finally:
            showing.discard(key)

    for method in (__eq__, __repr__):
        if method.__name__ not in made.__dict__:
            _attach(made, method)
    if not has_explicit_hash:
        _attach(made, __hash__)
    return made


def _values(names: list[str]) -> Callable[[Any], tuple]:
    """The function of an object giving the tuple of its attributes ``names``."""
    if len(names) >= 2:
        return operator.attrgetter(*names)
    if names:
        name = names[0]
        return lambda obj: (getattr(obj, name),)
    return lambda obj: ()


def _attach(cls: type, method: Callable) -> None:
    method.__qualname__ = f"{cls.__qualname__}.{method.__name__}"
    setattr(cls, method.__name__, method)
