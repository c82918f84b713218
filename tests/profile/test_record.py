"""``@record`` behaves as ``@dataclass(frozen=True)``: equality, hashing, repr, frozenness, ``__init__``, with shared methods."""

from __future__ import annotations

import dataclasses
import inspect
from dataclasses import dataclass, field
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st

from rtctl.profile.record import record
from rtctl.profile.schema import LogConfig, Profile


def _pair(kw_only: bool = False) -> tuple[type, type]:
    """The same class body as ``@dataclass(frozen=True)`` and as ``@record`` (both named Point)."""
    def body() -> type:
        class Point:
            x: float = 0.0
            y: Any = None
            label: str = field(default="", compare=False)
            secret: str = field(default="s", repr=False)
            weight: float = field(default=1.0, hash=False)
            derived: int = field(default=0, init=False)
        return Point
    return dataclass(frozen=True, kw_only=kw_only)(body()), record(body(), kw_only=kw_only)


values = st.one_of(st.integers(-3, 3), st.floats(allow_nan=True), st.text(max_size=3), st.none())


@given(x=values, y=values, label=st.text(max_size=2), weight=st.floats(allow_nan=False, allow_infinity=False),
       x2=values, y2=values)
def test_eq_hash_and_repr_are_those_of_the_frozen_dataclass(x, y, label, weight, x2, y2):
    generated, shared = _pair()
    for a, b in [((x, y), (x2, y2)), ((x, y), (x, y))]:
        g1, g2 = generated(*a, label=label, weight=weight), generated(*b, weight=weight)
        s1, s2 = shared(*a, label=label, weight=weight), shared(*b, weight=weight)
        assert (s1 == s2) == (g1 == g2) and (s1 != s2) == (g1 != g2)
        assert repr(s1) == repr(g1) and repr(s2) == repr(g2)
        assert hash(s1) == hash(g1)
    assert (shared(x, y) == generated(x, y)) is False   # another class: NotImplemented both ways, then identity
    assert shared(x, y).__eq__(1) is NotImplemented


def test_frozen_kw_only_match_args_and_dataclass_functions_as_before():
    generated, shared = _pair(kw_only=True)
    point = shared(x=1.0, y=(2, 3))
    with pytest.raises(dataclasses.FrozenInstanceError, match="cannot assign to field 'x'"):
        point.x = 2.0
    with pytest.raises(TypeError) as refused:
        shared(1.0)
    with pytest.raises(TypeError) as refused_before:
        generated(1.0)
    assert str(refused.value) == str(refused_before.value)
    assert dataclasses.is_dataclass(shared) and shared.__match_args__ == generated.__match_args__
    assert dataclasses.replace(point, x=5.0) == shared(x=5.0, y=(2, 3))
    assert dataclasses.asdict(point) == dataclasses.asdict(generated(x=1.0, y=(2, 3)))


def test_a_recursive_repr_shows_dots_as_the_dataclass_does():
    generated, shared = _pair()
    g, s = generated(y=[]), shared(y=[])
    g.y.append(g)
    s.y.append(s)
    assert repr(s) == repr(g) and repr(s).endswith("Point(x=0.0, y=[...], label='', weight=1.0, derived=0)")


def test_methods_the_class_defines_are_kept():
    @record
    class Own:
        a: int = 0

        def __eq__(self, other):
            return True

        def __hash__(self):
            return 7

        def __repr__(self):
            return "own"

    assert Own(1) == Own(2) and hash(Own()) == 7 and repr(Own()) == "own"


def test_the_schema_classes_share_one_compiled_eq_hash_and_repr():
    for name in ("__eq__", "__hash__", "__repr__"):
        assert getattr(Profile, name).__code__ is getattr(LogConfig, name).__code__, name
    assert LogConfig() == LogConfig() and hash(LogConfig()) == hash(LogConfig())
    assert repr(LogConfig()).startswith("LogConfig(")


def test_init_signature_and_docstring_are_those_of_the_frozen_dataclass():
    def body() -> type:
        class Undocumented:
            a: int
            b: str = "x"
            items: list = field(default_factory=list)
            doubled: int = field(default=0, init=False)
            scale: float = field(default=1.0, kw_only=True)

            def __post_init__(self):
                object.__setattr__(self, "doubled", 2 * self.a)
        return Undocumented
    generated, shared = dataclass(frozen=True)(body()), record(body())
    assert shared.__doc__ == generated.__doc__ and shared.__doc__.startswith("Undocumented(a: 'int', b: 'str' = 'x'")
    assert inspect.signature(shared) == inspect.signature(generated)
    made, before = shared(3, scale=2.0), generated(3, scale=2.0)
    assert dataclasses.asdict(made) == dataclasses.asdict(before) == {"a": 3, "b": "x", "items": [], "doubled": 6,
                                                                      "scale": 2.0}
    assert made.items is not shared(3).items   # a new list from the factory for each instance
    assert shared.__init__ is shared.__dict__["__init__"]   # the generated one has replaced the stand-in
    for args, kwargs in [((), {}), ((1, "y", [], 4), {}), ((1,), {"doubled": 2})]:
        with pytest.raises(TypeError) as refused:
            shared(*args, **kwargs)
        with pytest.raises(TypeError) as refused_before:
            generated(*args, **kwargs)
        assert str(refused.value) == str(refused_before.value)


def test_a_record_keeps_its_own_init_and_refuses_a_dataclass_base_or_its_own_setattr():
    @record
    class Own:
        a: int = 0

        def __init__(self, doubled):
            object.__setattr__(self, "a", doubled // 2)

    assert Own(8).a == 4
    with pytest.raises(TypeError, match="derives from a dataclass"):
        record(type("Derived", (LogConfig,), {}))
    with pytest.raises(TypeError, match="Cannot overwrite attribute __setattr__ in class Settable"):
        record(type("Settable", (), {"__setattr__": object.__setattr__}))
