"""The dashboard's count of its answers: every refusal, every busy answer, every error, each apart.

Counted in the web process, where every HTTP answer is made, by its status
(the runtime's own refusals come back through it too):

==========  ===============================================================
refused     a 4xx answer but 429: bad request, bad query, too large, the
            write rules (401/403/415), a value out of range (422), a
            conflict (409), an unknown path or method (404/405)
busy        429 (too many new sessions) and 503 (too many changes waiting,
            the runtime did not answer in time), and an event stream refused
            a live slot (answered 200 with a ``refused`` event: a browser
            cannot read an error status's body)
errors      a 5xx answer but 503: the dashboard's own failure
==========  ===============================================================

The runtime gets the figures (:meth:`AnswerTally.figures`) with each status
update that changed them and once more as the web process ends; ``rtctl run``
prints them at the run's end and writes them to ``--stats-json``.
"""

from __future__ import annotations

from collections import Counter

#: HTTP statuses that mean "busy: come back later"
BUSY = (429, 503)


def answer_class(status: int) -> str | None:
    """``refused``, ``busy``, ``errors`` or None (an answer that is none of them: 1xx-3xx)."""
    if status in BUSY:
        return "busy"
    if 400 <= status < 500:
        return "refused"
    if status >= 500:
        return "errors"
    return None


class AnswerTally:
    """Counts of the dashboard's answers by class and by HTTP status, and a version that moves with them."""

    def __init__(self) -> None:
        self.by_status: Counter[int] = Counter()
        self.streams_refused = 0
        self.version = 0

    def answered(self, status: int) -> None:
        """One HTTP answer with ``status`` was sent."""
        if answer_class(status) is not None:
            self.by_status[status] += 1
            self.version += 1

    def stream_refused(self) -> None:
        """An event stream was refused a live slot (a busy answer with status 200)."""
        self.streams_refused += 1
        self.version += 1

    def figures(self) -> dict:
        """``{"refused", "busy", "errors": counts, "by_status": {"400": n ...}, "streams_refused": n}``."""
        totals = {"refused": 0, "busy": self.streams_refused, "errors": 0}
        for status, count in self.by_status.items():
            totals[answer_class(status)] += count
        return {**totals, "by_status": {str(s): self.by_status[s] for s in sorted(self.by_status)},
                "streams_refused": self.streams_refused}
