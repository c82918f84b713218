"""A test program with online parameters and block states, for the retain tests."""

from __future__ import annotations

from rtctl.errors import ConfigError
from tests.hmi.harness import ProportionalProgram


class CountingProgram(ProportionalProgram):
    """The HMI tests' proportional program plus two block states: a scan counter and an error integral.

    ``start`` resets both, as a PLC's cold start does, so a restored state
    must be set after it (the executor's ``retained``).
    """

    kind = "test-counting"

    def __init__(self) -> None:
        super().__init__()
        self.states = {"counter.cv": 0.0, "integral.value": 0.0}

    def start(self, t: float) -> None:
        self.states["counter.cv"] = 0.0
        self.states["integral.value"] = 0.0

    def scan(self, t, dt, image):
        reason = super().scan(t, dt, image)
        self.states["counter.cv"] += 1.0
        self.states["integral.value"] += self.trace[1] * dt
        return reason

    def retained_state(self) -> dict[str, float]:
        return dict(self.states)

    def restore_state(self, values: dict[str, float]) -> None:
        unknown = sorted(set(values) - set(self.states))
        if unknown:
            raise ConfigError(f"{self.kind}: no block state {unknown}")
        if values.get("counter.cv", 0.0) < 0.0:
            raise ConfigError(f"{self.kind}: counter.cv must be >= 0, found {values['counter.cv']}")
        self.states.update(values)
