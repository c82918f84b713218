"""``@record``: ``@dataclass(frozen=True)`` whose methods are shared or made on first use, not compiled per class.

Python 3.11's :func:`dataclasses.dataclass` writes the source of every
generated method and compiles it with ``exec``, one method at a time, per
class: for a frozen class ``__init__``, ``__repr__``, ``__eq__``,
``__setattr__``, ``__delattr__`` and ``__hash__``.  The profile schema and the
plugins' ``Params`` are many such classes, all created when ``rtctl run``
starts, some of them never instantiated by it.  :func:`record` lets
:mod:`dataclasses` find the fields (defaults, ``field()`` options, ``kw_only``,
``__match_args__``, the docstring) and compiles nothing else per class; the
class gets:

- ``__init__``: the same function ``@dataclass(frozen=True)`` generates, one
  ``exec`` the first time it is looked up (the first instance,
  :func:`inspect.signature`, the generated docstring of a class without one),
  then set on the class in place of the stand-in;
- ``__setattr__`` / ``__delattr__``: closures over the class and its field
  names, raising :class:`dataclasses.FrozenInstanceError` as the generated ones
  do;
- ``__eq__``: the tuples of the ``compare`` fields when ``other`` is of the
  very same class, else ``NotImplemented``;
- ``__hash__``: ``hash`` of the tuple of the fields with ``hash=True``, or
  ``compare`` when ``hash`` is None;
- ``__repr__``: ``QualName(field=value!r, ...)`` over the ``repr`` fields,
  ``...`` for an object already being shown by the same thread.

A method the class body defines itself is kept, as :mod:`dataclasses` keeps it
(``__setattr__`` and ``__delattr__`` are refused, as for any frozen
dataclass).  What differs is only ``__dataclass_params__``, which records
``eq=False, repr=False`` (nothing in rtctl reads it); that a record does not
derive from another dataclass (none does; refused); and that a required
positional field after one with a default is refused at the first use (a
``SyntaxError``), not at the class statement.
"""

from __future__ import annotations

import _thread
import dataclasses
import operator
from collections.abc import Callable
from typing import Any, TypeVar

T = TypeVar("T", bound=type)


def record(cls: T | None = None, /, *, kw_only: bool = False) -> Any:
    """``@dataclass(frozen=True, kw_only=kw_only)`` with shared methods and an ``__init__`` made on first use."""
    if cls is None:
        return lambda inner: record(inner, kw_only=kw_only)
    if any(dataclasses.is_dataclass(base) for base in cls.__mro__[1:]):
        raise TypeError(f"record {cls.__qualname__} derives from a dataclass; a record's bases are plain classes")
    for name in ("__setattr__", "__delattr__"):
        if name in cls.__dict__:
            raise TypeError(f"Cannot overwrite attribute {name} in class {cls.__name__}")
    explicit_hash = cls.__dict__.get("__hash__", dataclasses.MISSING)
    has_explicit_hash = not (explicit_hash is dataclasses.MISSING
                             or (explicit_hash is None and "__eq__" in cls.__dict__))
    if "__init__" not in cls.__dict__:
        cls.__init__ = _InitOnFirstUse(cls)   # before dataclasses: a class without a docstring gets its signature
    made = dataclasses.dataclass(cls, init=False, kw_only=kw_only, eq=False, repr=False)
    made.__dataclass_params__.init = made.__dataclass_params__.frozen = True
    fields = dataclasses.fields(made)
    names = tuple(f.name for f in fields)
    compared = _values([f.name for f in fields if f.compare])
    hashed = _values([f.name for f in fields if (f.compare if f.hash is None else f.hash)])
    shown = [f.name for f in fields if f.repr]

    def __setattr__(self: Any, name: str, value: Any) -> None:
        if type(self) is made or name in names:
            raise dataclasses.FrozenInstanceError(f"cannot assign to field {name!r}")
        super(made, self).__setattr__(name, value)

    def __delattr__(self: Any, name: str) -> None:
        if type(self) is made or name in names:
            raise dataclasses.FrozenInstanceError(f"cannot delete field {name!r}")
        super(made, self).__delattr__(name)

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

    _attach(made, __setattr__)
    _attach(made, __delattr__)
    for method in (__eq__, __repr__):
        if method.__name__ not in made.__dict__:
            _attach(made, method)
    if not has_explicit_hash:
        _attach(made, __hash__)
    return made


class _InitOnFirstUse:
    """A record's ``__init__`` until it is first looked up, then the generated one in its place."""

    __slots__ = ("cls",)

    def __init__(self, cls: type) -> None:
        self.cls = cls

    def __get__(self, obj: Any, owner: type | None = None) -> Any:
        init = _generated_init(self.cls)
        type.__setattr__(self.cls, "__init__", init)
        return init.__get__(obj, owner)


def _generated_init(cls: type) -> Callable[..., None]:
    """The ``__init__`` ``@dataclass(frozen=True)`` generates for ``cls`` (Python 3.11's ``dataclasses._init_fn``).

    The same parameters (positional, then ``*`` and the ``kw_only`` ones; the
    default, or a sentinel for a ``default_factory``), annotations and body
    (``object.__setattr__`` for each field, the ``__post_init__`` call with the
    ``InitVar`` values), compiled in one ``exec``.
    """
    every = list(cls.__dataclass_fields__.values())   # type: ignore[attr-defined]
    fields = [f for f in every if f._field_type is not _CLASSVAR]
    self_name = "__dataclass_self__" if "self" in cls.__dataclass_fields__ else "self"   # type: ignore[attr-defined]
    closure: dict[str, Any] = {"__dataclass_HAS_DEFAULT_FACTORY__": _HAS_DEFAULT_FACTORY,
                               "__dataclass_builtins_object__": object}
    positional, keyword, body = [], [], []
    for f in fields:
        default = f"__dataclass_dflt_{f.name}__"
        if f.default_factory is not dataclasses.MISSING:
            closure[default] = f.default_factory
            value = (f"{default}() if {f.name} is __dataclass_HAS_DEFAULT_FACTORY__ else {f.name}" if f.init
                     else f"{default}()")
        elif f.init:
            if f.default is not dataclasses.MISSING:
                closure[default] = f.default
            value = f.name
        else:
            continue   # read from the class attribute, the default
        if f._field_type is not _INITVAR:
            body.append(f"__dataclass_builtins_object__.__setattr__({self_name},{f.name!r},{value})")
    for f in fields:
        if f.init:
            text = f.name if f.default is f.default_factory is dataclasses.MISSING else (
                f"{f.name}=__dataclass_dflt_{f.name}__" if f.default_factory is dataclasses.MISSING
                else f"{f.name}=__dataclass_HAS_DEFAULT_FACTORY__")
            (keyword if f.kw_only else positional).append(text)
    if hasattr(cls, "__post_init__"):
        body.append(f"{self_name}.__post_init__({','.join(f.name for f in fields if f._field_type is _INITVAR)})")
    parameters = ",".join([self_name, *positional, *(["*", *keyword] if keyword else [])])
    source = (f"def __create_fn__({', '.join(closure)}):\n def __init__({parameters}):\n"
              + "".join(f"  {line}\n" for line in body or ["pass"]) + " return __init__")
    namespace: dict[str, Any] = {}
    exec(source, {}, namespace)
    init = namespace["__create_fn__"](**closure)
    init.__annotations__ = {**{f.name: f.type for f in fields if f.init}, "return": None}
    init.__qualname__ = f"{cls.__qualname__}.__init__"
    return init


#: the kinds of a pseudo-field in ``__dataclass_fields__`` (module constants of :mod:`dataclasses` since 3.7)
_CLASSVAR = dataclasses._FIELD_CLASSVAR   # type: ignore[attr-defined]
_INITVAR = dataclasses._FIELD_INITVAR   # type: ignore[attr-defined]
_HAS_DEFAULT_FACTORY = dataclasses._HAS_DEFAULT_FACTORY   # type: ignore[attr-defined]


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
