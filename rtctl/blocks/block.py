"""The function-block contract: online parameters with ranges, and the state worth retaining.

Every block in :mod:`rtctl.blocks` is one small class with ``__slots__``, one
instance per use, its state its own, called once per scan through
``update(...)``, which returns the block's main output (other outputs are
attributes).  Around that call every block offers the same four methods, so
the HMI map, the dashboard and the retain file can reach any block of any
program by ``block.parameter``:

``parameters()``
    ``{name: value}`` of what an operator may change online, SI units.
``set_parameter(name, value)``
    Check ``value`` against the parameter's :class:`Range` (and the block's
    own cross-checks: low <= high ...) and apply it; a refused value raises
    :class:`~rtctl.errors.ConfigError` before anything changes.
``retained()``
    ``{name: value}`` of the state worth keeping across a restart (a
    counter's CV, an integrator's sum, a PID's integral and mode).
``restore(values)``
    Put such a state back; every name and value is checked first, so a
    refused set changes nothing.

Nothing here runs in the scan: the checks allocate, ``update`` does not.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import ClassVar

from rtctl.errors import ConfigError
from rtctl.profile.record import record


@record
class Range:
    """The values a parameter or a retained state accepts.

    Parameters
    ----------
    low, high
        Bounds, inclusive unless ``low_open`` / ``high_open``.
    unit
        SI unit of the value, for messages and docs (``"s"``, ``"1"`` ...).
    low_open, high_open
        Exclude the bound itself (a time constant > 0).
    infinite
        Accept ±inf (an integral time of inf: no integral action).
    whole
        Accept whole numbers only (a counter's preset, a 0/1 switch).
    """

    low: float = -math.inf
    high: float = math.inf
    unit: str = "1"
    low_open: bool = False
    high_open: bool = False
    infinite: bool = False
    whole: bool = False

    def check(self, owner: str, name: str, value: float) -> float:
        """``value`` as a float if it is in range, else ConfigError naming owner, name, range and value."""
        try:
            x = float(value)
        except (TypeError, ValueError):
            raise ConfigError(f"{owner}: {name} expected a number in {self.text()}, found {value!r}") from None
        if math.isnan(x) or (math.isinf(x) and not self.infinite) or (self.whole and math.isfinite(x)
                                                                       and x != int(x)):
            raise ConfigError(f"{owner}: {name} expected {self.text()}, found {value!r}")
        below = x <= self.low if self.low_open else x < self.low
        above = x >= self.high if self.high_open else x > self.high
        if below or above:
            raise ConfigError(f"{owner}: {name} expected {self.text()}, found {value!r}")
        return x

    def text(self) -> str:
        """The range as a reader writes it: ``0 < x <= inf s``."""
        kind = "a whole number" if self.whole else "a number"
        lo = "" if self.low == -math.inf else f"{self.low:g} {'<' if self.low_open else '<='} "
        hi = "" if self.high == math.inf else f" {'<' if self.high_open else '<='} {self.high:g}"
        finite = "" if self.infinite else " (finite)"
        unit = "" if self.unit == "1" else f", {self.unit}"
        return f"{kind} {lo}x{hi}{finite}{unit}"


#: shared ranges
TIME = Range(0.0, unit="s")
POSITIVE_TIME = Range(0.0, unit="s", low_open=True)
ANY = Range()
SWITCH = Range(0.0, 1.0, whole=True)


class Block:
    """Base of every function block: the parameter and retain contract (see the module doc).

    A subclass lists its online parameters in ``ranges`` (attribute name ->
    :class:`Range`) and its retained state in ``retained_ranges``; by default
    both are plain attributes of the instance.  A block whose parameters
    depend on each other overrides :meth:`_cross_check`; one whose values are
    derived overrides :meth:`_apply` / :meth:`_restore`.
    """

    __slots__ = ()
    #: online parameters: attribute name -> range
    ranges: ClassVar[Mapping[str, Range]] = {}
    #: retained state: attribute name -> range
    retained_ranges: ClassVar[Mapping[str, Range]] = {}

    @property
    def label(self) -> str:
        """How messages name this block: its ``name`` when it has one, else its class."""
        return getattr(self, "name", None) or type(self).__name__

    # -- parameters -----------------------------------------------------------------
    def parameters(self) -> dict[str, float]:
        """Online parameters by name, current values in SI units."""
        return {name: float(getattr(self, name)) for name in self.ranges}

    def set_parameter(self, name: str, value: float) -> None:
        """Apply one online change; ConfigError, and nothing changed, for an unknown name or a refused value."""
        x = self.check_parameter(name, value)
        self._apply(name, x)

    def check_parameter(self, name: str, value: float) -> float:
        """The value ``set_parameter`` would apply, checked (ConfigError when refused); changes nothing."""
        limits = self.ranges.get(name)
        if limits is None:
            raise ConfigError(f"{self.label}: no online parameter {name!r}; it has {sorted(self.ranges)}")
        x = limits.check(self.label, name, value)
        self._cross_check(name, x)
        return x

    def _cross_check(self, name: str, value: float) -> None:
        """Refuse ``value`` for ``name`` given the other parameters (ConfigError); default: nothing to check."""

    def _apply(self, name: str, value: float) -> None:
        setattr(self, name, value)

    # -- retained state -------------------------------------------------------------------
    def retained(self) -> dict[str, float]:
        """State worth keeping across a restart, by name."""
        return {name: float(getattr(self, name)) for name in self.retained_ranges}

    def check_restore(self, values: Mapping[str, float]) -> dict[str, float]:
        """``values`` checked for :meth:`restore`: every name known, every value in range; changes nothing."""
        unknown = sorted(set(values) - set(self.retained_ranges))
        if unknown:
            raise ConfigError(f"{self.label}: no retained state {', '.join(map(repr, unknown))}; "
                              f"it keeps {sorted(self.retained_ranges)}")
        return {name: self.retained_ranges[name].check(self.label, name, value) for name, value in values.items()}

    def restore(self, values: Mapping[str, float]) -> None:
        """Put a retained state back (all of it checked before any of it is applied)."""
        self._restore(self.check_restore(values))

    def _restore(self, values: Mapping[str, float]) -> None:
        for name, value in values.items():
            setattr(self, name, value)
