"""Field helpers for the frozen dataclasses profiles load into.

Every numeric field states its dimension and range, so the loader can accept
``"10 ms"`` or ``0.01`` for a time, reject ``"45 deg"`` there, and name the
range in its message::

    @dataclass(frozen=True)
    class Params:
        cart_mass: float = quantity("kg", minimum=0.0, exclusive_minimum=True,
                                    doc="mass of the cart")
        period: float = quantity("s", 0.01, minimum=1e-4, maximum=1.0)

A field with no default is required.
"""

from __future__ import annotations

import dataclasses
import functools
import typing
from typing import Any

MISSING = dataclasses.MISSING


def quantity(dimension: str, default: Any = MISSING, *, minimum: float | None = None,
             maximum: float | None = None, exclusive_minimum: bool = False,
             doc: str = "") -> Any:
    """A float (or tuple of floats) in SI ``dimension`` (see :data:`rtctl.units.UNITS`); ``"1"`` for none."""
    return _field(default, unit=dimension, minimum=minimum, maximum=maximum,
                  exclusive_minimum=exclusive_minimum, doc=doc)


def number(default: Any = MISSING, *, minimum: float | None = None, maximum: float | None = None,
           exclusive_minimum: bool = False, doc: str = "") -> Any:
    """A plain int or float field (counts, gains) with an optional range."""
    return _field(default, minimum=minimum, maximum=maximum, exclusive_minimum=exclusive_minimum, doc=doc)


def option(default: Any = MISSING, *, max_items: int | None = None, doc: str = "") -> Any:
    """Any other field (str, bool, Literal, nested dataclass, tuple, dict); ``max_items`` bounds a list's length."""
    return _field(default, doc=doc, **({"max_items": max_items} if max_items is not None else {}))


def _field(default: Any, **metadata: Any) -> Any:
    if isinstance(default, (list, dict)):
        raise TypeError("use a tuple or a default_factory-free frozen value")
    if default is MISSING:
        return dataclasses.field(metadata=metadata)
    return dataclasses.field(default=default, metadata=metadata)


@functools.lru_cache(maxsize=256)
def type_hints(tp: type) -> dict[str, Any]:
    """``typing.get_type_hints(tp)``, evaluated once per type (each call compiles every annotation string again).

    Read only: one dict is shared by every caller for ``tp``.
    """
    return typing.get_type_hints(tp)
