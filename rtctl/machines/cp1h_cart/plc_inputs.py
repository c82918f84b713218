"""Rung 1 of both seed 000 PLC flows: the angle word and the cart position checked before anything acts.

Faults (the caller latches them and stops the pulses at once):

* ``ANGLE_OUT_OF_RANGE``: the angle sensor's word (read as a signed word of
  ``word_bits``) outside the sensor's valid range;
* ``ANGLE_FROZEN``: the word unchanged for ``frozen_scans`` scans while the
  signed pulse frequency has moved by at least ``frozen_frequency`` since it
  last changed.  A cart that changes speed must tilt the pendulum; a cart
  running at constant speed under a balanced pendulum legitimately leaves the
  word unchanged, so "pulses are being sent" alone would be a false alarm;
* ``TRAVEL_LIMIT``: the end-stop input set (when the profile has it) or
  |cart position| at ``travel_limit``.

Every comparison is written so that a NaN trips it (every comparison with NaN
is false).  No allocation per scan: the checked word is left in ``word``.
"""

from __future__ import annotations

from rtctl.image import ProcessImage
from rtctl.blocks.scl import signed_word

TRAVEL_LIMIT = "travel limit: cart at the end of the rail"
ANGLE_OUT_OF_RANGE = "angle sensor out of range"
ANGLE_FROZEN = "angle sensor frozen while pulses are being sent"


class InputRung:
    """The checks of rung 1, with the frozen-word counter they need (slots: read on every scan).

    Parameters
    ----------
    indices
        Angle, position and end-stop input indices (end stop -1: none), as
        :func:`~rtctl.machines.cp1h_cart.plc_flow.bind_channels` returns them first.
    word_bits
        Width of the signed angle word.
    valid
        Valid range of the angle word, counts (low, high).
    travel_limit
        |cart position| that is a fault, m (inf: none).
    frozen_scans, frozen_frequency
        Scans without a word change, and the change of the signed pulse
        frequency (Hz) over them, that mean a frozen sensor.
    """

    __slots__ = ("word_bits", "valid_low", "valid_high", "travel_limit", "frozen_scans", "frozen_frequency",
                 "angle_index", "position_index", "end_stop_index", "word", "last_word", "unchanged",
                 "frequency_at_change")

    def __init__(self, word_bits: int, valid: tuple[float, float], travel_limit: float,
                 frozen_scans: int, frozen_frequency: float) -> None:
        self.word_bits = word_bits
        self.valid_low, self.valid_high = valid
        self.travel_limit = travel_limit
        self.frozen_scans = frozen_scans
        self.frozen_frequency = frozen_frequency
        self.angle_index = self.position_index = 0
        self.end_stop_index = -1
        self.reset()

    def bind(self, angle_index: int, position_index: int, end_stop_index: int) -> None:
        self.angle_index, self.position_index, self.end_stop_index = angle_index, position_index, end_stop_index

    def reset(self) -> None:
        #: the angle word of the last check, counts
        self.word = 0
        self.last_word = float("nan")
        self.unchanged = 0
        self.frequency_at_change = 0.0

    def check(self, image: ProcessImage, signed_frequency: float) -> str | None:
        """The fault of this scan, or None; ``signed_frequency`` is the last pulse frequency sent, Hz (signed +x)."""
        word = signed_word(image.raw_inputs[self.angle_index], self.word_bits)
        self.word = word
        if not self.valid_low <= word <= self.valid_high:
            return ANGLE_OUT_OF_RANGE
        if word == self.last_word:
            self.unchanged = unchanged = self.unchanged + 1
            if unchanged >= self.frozen_scans:
                change = signed_frequency - self.frequency_at_change
                if not -self.frozen_frequency < change < self.frozen_frequency:
                    return ANGLE_FROZEN
        else:
            self.unchanged = 0
            self.frequency_at_change = signed_frequency
        self.last_word = word
        inputs = image.inputs
        position = inputs[self.position_index]
        limit = self.travel_limit
        if not -limit < position < limit:
            return TRAVEL_LIMIT
        end_stop = self.end_stop_index
        if end_stop >= 0 and not inputs[end_stop] < 0.5:
            return TRAVEL_LIMIT
        return None
