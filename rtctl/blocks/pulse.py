"""MV word -> pulse frequency and direction bit, as the CP1H program drives the servo.

PID(190)'s MV is unipolar (0..full scale).  rtctl's PLC flow runs the PID
with "50 % MV at zero deviation" (C+5 bit 03), so the MV's distance from
mid-scale is the speed demand and its side is the direction::

    deviation = (MV - centre) / half_span                 in [-1, 1]
    frequency = f_min + (f_max - f_min) * |deviation|      Hz, rounded to 1 Hz
    direction = 1 if deviation >= 0 else 0                (inverted by ``reverse``)

Seed 000 Fig. 5 gives the ranges per region: inverted region 0-7,500 Hz,
pendulum region 4,000-9,500 Hz (so in the pendulum region the cart never
stops).  The frequency is finally clamped to the CP1H pulse output's limit
(outputs 0/1: 100 kHz, outputs 2/3: 30 kHz).

With ``centre = 0`` the MV is taken as a plain unipolar speed (deviation =
MV / full scale) and the direction bit stays 1 (0 with ``reverse``).

Plain floats, results in attributes: nothing allocated per call.
"""

from __future__ import annotations

import math

from rtctl.blocks.block import Block
from rtctl.errors import ConfigError

#: CP1H built-in pulse outputs: maximum frequency by output number, Hz
CP1H_OUTPUT_LIMIT = {0: 100_000.0, 1: 100_000.0, 2: 30_000.0, 3: 30_000.0}


class PulseScaling(Block):
    """One region's MV -> (pulse frequency, direction) map.

    Parameters
    ----------
    full_scale
        MV full scale, counts (2**bits - 1).
    frequency_min, frequency_max
        Pulse frequency at zero and at full deviation, Hz.
    centre
        MV word of zero speed (full_scale / 2 with the 50 % option), or 0 for
        a unipolar MV.
    output
        CP1H pulse output number (0-3); sets the clamp.
    reverse
        Swap the direction bit (wiring / motor mounting).
    name
        Used in error messages.
    """

    __slots__ = ("centre", "half_span", "frequency_min", "frequency_span", "limit",
                 "reverse", "frequency", "direction")

    def __init__(self, full_scale: float, frequency_min: float, frequency_max: float, *,
                 centre: float | None = None, output: int = 0, reverse: bool = False,
                 name: str = "pulse output") -> None:
        if output not in CP1H_OUTPUT_LIMIT:
            raise ConfigError(f"{name}: CP1H pulse output must be 0-3, got {output}")
        limit = CP1H_OUTPUT_LIMIT[output]
        if not 0.0 <= frequency_min <= frequency_max:
            raise ConfigError(f"{name}: need 0 <= frequency_min <= frequency_max, "
                              f"got {frequency_min} Hz and {frequency_max} Hz")
        if frequency_max > limit:
            raise ConfigError(f"{name}: frequency_max {frequency_max:g} Hz exceeds the CP1H "
                              f"output {output} limit of {limit:g} Hz")
        if full_scale <= 0:
            raise ConfigError(f"{name}: MV full scale must be positive, got {full_scale}")
        self.centre = full_scale / 2.0 if centre is None else float(centre)
        self.half_span = (full_scale - self.centre) if self.centre > 0.0 else float(full_scale)
        self.frequency_min = float(frequency_min)
        self.frequency_span = float(frequency_max) - float(frequency_min)
        self.limit = limit
        self.reverse = reverse
        self.frequency = 0.0
        self.direction = 1.0

    def update(self, mv: float) -> float:
        """Convert one MV word; sets and returns ``frequency`` (Hz) and sets ``direction`` (0/1)."""
        deviation = (mv - self.centre) / self.half_span
        if deviation >= 0.0:
            magnitude = deviation
            forward = True
        else:
            magnitude = -deviation
            forward = False
        if magnitude > 1.0:
            magnitude = 1.0
        frequency = math.floor(self.frequency_min + self.frequency_span * magnitude + 0.5)
        if frequency > self.limit:
            frequency = self.limit
        self.frequency = frequency
        self.direction = 1.0 if forward != self.reverse else 0.0
        return frequency

    def mv_for(self, frequency: float, direction: float) -> float:
        """The MV word that asks for ``frequency`` Hz in ``direction`` (inverse, for tests and bumpless starts)."""
        if self.frequency_span == 0.0:
            magnitude = 0.0
        else:
            magnitude = min(max((frequency - self.frequency_min) / self.frequency_span, 0.0), 1.0)
        forward = (direction >= 0.5) != self.reverse
        return self.centre + (magnitude if forward else -magnitude) * self.half_span
