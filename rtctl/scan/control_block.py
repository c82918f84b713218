"""The requests back from the housekeeping process, and the scan's answers: fixed slots in shared memory.

One request at a time (the housekeeping side queues the rest): a parameter
group as (name index, value) pairs, or a stop with its reason.  The
housekeeping side fills the slot and then bumps ``posted``; the scan compares
``posted`` with the last one it took (an integer compare per cycle), decodes
the group and posts it into its own :class:`~rtctl.scan.lifecycle.Mailbox`.
When the mailbox has applied or refused it, the scan writes the verdict (the
cycle, refused or not, the refusal's text or the ramping notes, the
mailbox's count of applied groups, the program's retained block states) and
then sets ``answered`` to the request's number.

Two text slots more: the program's ``status()`` as JSON (written by the scan
at most once a second, for the status line of a profile without ``status:``
figures; a sequence word, odd while writing) and the run's final fault or
stop reason.
"""

from __future__ import annotations

import mmap
import os

#: int64 words
POSTED, KIND, COUNT, ANSWERED, A_ROW, A_CYCLE, A_REFUSED, A_APPLIED, A_TEXT, STATUS_SEQ, STATUS_LEN, FINAL_LEN, \
    REQUEST_TEXT = range(13)
WORDS = 16
#: request kinds
CHANGE, STOP = 1, 2
#: the largest group, pairs; the longest texts, bytes
MAX_PAIRS = 64
TEXT_BYTES = 2048
_DOUBLES = 2 * MAX_PAIRS


class ControlBlock:
    """The request slot, the verdict and the text slots in one anonymous memory file.

    Parameters
    ----------
    fd
        The memory file (:meth:`create` makes one; the housekeeping process
        maps the descriptor it inherited).
    states
        How many retained block states a verdict carries (float64 each).
    """

    def __init__(self, fd: int, states: int) -> None:
        self.fd = fd
        self.states = states
        self._pairs_at = 8 * WORDS
        self._states_at = self._pairs_at + 8 * _DOUBLES
        self._texts_at = self._states_at + 8 * states
        self.nbytes = self._texts_at + 4 * TEXT_BYTES
        self._map = mmap.mmap(fd, self.nbytes)
        view = memoryview(self._map)
        self.words = view[:8 * WORDS].cast("q")
        self.pairs = view[self._pairs_at:self._states_at].cast("d")
        self.state_values = view[self._states_at:self._texts_at].cast("d")

    @classmethod
    def create(cls, states: int) -> ControlBlock:
        fd = os.memfd_create("rtctl-control", 0)
        os.ftruncate(fd, 8 * WORDS + 8 * _DOUBLES + 8 * states + 4 * TEXT_BYTES)
        return cls(fd, states)

    # -- texts ------------------------------------------------------------------------------
    def _put_text(self, slot: int, text: str) -> int:
        data = text.encode("utf-8", "replace")[:TEXT_BYTES]
        at = self._texts_at + slot * TEXT_BYTES
        self._map[at:at + len(data)] = data
        return len(data)

    def _text(self, slot: int, length: int) -> str:
        at = self._texts_at + slot * TEXT_BYTES
        return self._map[at:at + max(0, min(length, TEXT_BYTES))].decode("utf-8", "replace")

    # -- the housekeeping side ----------------------------------------------------------------
    def free(self) -> bool:
        """True when the scan has answered the last request (a new one may be posted)."""
        return self.words[ANSWERED] == self.words[POSTED]

    def post_change(self, pairs: list[tuple[int, float]]) -> int:
        """Post a group of (parameter index, SI value) pairs; returns its number."""
        for i, (index, value) in enumerate(pairs[:MAX_PAIRS]):
            self.pairs[2 * i] = index
            self.pairs[2 * i + 1] = value
        self.words[COUNT] = min(len(pairs), MAX_PAIRS)
        self.words[KIND] = CHANGE
        self.words[POSTED] += 1
        return self.words[POSTED]

    def post_stop(self, reason: str) -> int:
        """Ask the scan to stop with ``reason``; returns the request's number."""
        self.words[REQUEST_TEXT] = self._put_text(0, reason)
        self.words[KIND] = STOP
        self.words[POSTED] += 1
        return self.words[POSTED]

    def verdict(self) -> tuple[int, int, str | None, list[str], int, list[float]]:
        """(row, cycle, refusal or None, ramping notes, applied groups, retained states) of the last answer.

        ``row`` is the scan's cycle whose row follows the change (the reader
        completes the request once it has taken that row).
        """
        w = self.words
        text = self._text(1, w[A_TEXT])
        refused = text if w[A_REFUSED] else None
        notes = [] if w[A_REFUSED] or not text else text.split("\n")
        return w[A_ROW], w[A_CYCLE], refused, notes, w[A_APPLIED], list(self.state_values)

    def status(self) -> str | None:
        """The program's status() as the scan last published it (JSON), None while it is being written."""
        seq = self.words[STATUS_SEQ]
        if seq & 1:
            return None
        text = self._text(2, self.words[STATUS_LEN])
        return text if self.words[STATUS_SEQ] == seq else None

    def final_reason(self) -> str:
        return self._text(3, self.words[FINAL_LEN])

    # -- the scan side -------------------------------------------------------------------------
    def request(self) -> tuple[int, list[tuple[int, float]] | str]:
        """(kind, the pairs of a change or the reason of a stop) of the posted request."""
        w = self.words
        if w[KIND] == STOP:
            return STOP, self._text(0, w[REQUEST_TEXT])
        return CHANGE, [(int(self.pairs[2 * i]), self.pairs[2 * i + 1]) for i in range(w[COUNT])]

    def answer(self, number: int, row: int, cycle: int, refused: str | None, notes: list[str], applied: int,
               states: list[float]) -> None:
        """Write the verdict of request ``number``, then mark it answered."""
        w = self.words
        w[A_TEXT] = self._put_text(1, refused if refused is not None else "\n".join(notes))
        w[A_REFUSED] = refused is not None
        w[A_ROW], w[A_CYCLE], w[A_APPLIED] = row, cycle, applied
        for i, value in enumerate(states[:self.states]):
            self.state_values[i] = value
        w[ANSWERED] = number

    def publish_status(self, text: str) -> None:
        w = self.words
        w[STATUS_SEQ] += 1
        w[STATUS_LEN] = self._put_text(2, text)
        w[STATUS_SEQ] += 1

    def publish_final(self, reason: str) -> None:
        self.words[FINAL_LEN] = self._put_text(3, reason)

    def close(self) -> None:
        if self.fd is None:
            return
        for view in (self.words, self.pairs, self.state_values):
            view.release()
        self._map.close()
        os.close(self.fd)
        self.fd = None


