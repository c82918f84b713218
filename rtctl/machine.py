"""What an experiment returns to ``rtctl sim``, and the options it is given."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class SimOptions:
    """Options of ``rtctl sim`` an experiment honours."""

    seed: int = 0
    duration: float | None = None
    progress: Callable[[int, int], None] | None = None


@dataclass
class ExperimentResult:
    """One experiment's outcome: the table as printed, its data, and the runs behind it."""

    title: str
    text: str
    data: dict[str, Any]
    ok: bool = True
    series: dict[str, Any] = field(default_factory=dict)
