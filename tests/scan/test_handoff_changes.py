"""The hand-off's change records: what changes rarely reaches the mirror at its exact cycle, written only then.

The scan side (:class:`~rtctl.scan.handoff.Handoff`, its process not started)
and the housekeeping side (:class:`~rtctl.housekeeping.mirror.Mirror`) share
the rings in one process here.  Every cycle the test notes what the scan has
at ``on_cycle`` (counters, GC figures, parameters' values) and changes some of
it; a housekeeper in the mirror notes what it sees at each row: the two must
be the same, row by row, with one change record per cycle that changed.
"""

from __future__ import annotations

import dataclasses
import os

from benchmarks.bench_handoff import _executor
from rtctl.housekeeping.mirror import Mirror
from rtctl.profile.loader import load_profile
from rtctl.scan.handoff import CHANGES, Handoff
from rtctl.scan.rings import WRITTEN

COUNTERS = CHANGES[:5]


def _figures(stats, parameters: dict) -> tuple:
    g = stats.gc
    return (*(getattr(stats, name) for name in COUNTERS), g.count, g.total, g.minimum, g.maximum,
            *parameters.values())


class _Seen:
    """A housekeeper in the mirror: what each row shows."""

    def __init__(self, mirror: Mirror) -> None:
        self.mirror = mirror
        self.rows: list[tuple] = []

    def on_cycle(self, n, t, image, program) -> None:
        self.rows.append((n, *_figures(self.mirror.stats, program.parameters())))


def _link(monkeypatch):
    profile = load_profile("quanser-rip")
    executor = _executor(profile)
    link = Handoff(dataclasses.replace(profile, hmi=None, web=None), {"controller": profile.controller})
    monkeypatch.setattr(link._child, "start", lambda *args, **kwargs: None)     # the mirror is this process
    link.start(executor)
    setup = link._setup(executor, link.ring.width, link.ring.capacity)
    for shared in ("ring", "changes", "control"):    # the mirror's own descriptors, as the process inherits them
        setup[shared] = (os.dup(setup[shared][0]), *setup[shared][1:])
    mirror = Mirror(setup)
    seen = _Seen(mirror)
    mirror.housekeepers = (seen,)
    return executor, link, mirror, seen


def test_counters_gc_figures_and_parameters_reach_the_mirror_at_their_cycle_in_one_record_per_change(monkeypatch):
    executor, link, mirror, seen = _link(monkeypatch)
    stats, program = executor.stats, executor.program
    name = next(iter(program.parameters()))
    scan = []
    try:
        for n in range(40):
            if n == 3:
                stats.overruns_host += 1
                stats.missed_slots += 2
            if n in (5, 6):
                stats.safe_cycles += 1
                stats.io_bad_cycles += 1
            if n == 9:                      # a GC pass as the GC callback reports it
                stats.gc_callback("start", {})
                stats.gc_callback("stop", {})
            if n == 12:
                stats.overruns_runtime += 1
            if n == 15:
                request = mirror.mailbox.post(((name, program.parameters()[name] + 1e-3),))
            scan.append((n, *_figures(stats, program.parameters())))
            link.on_cycle(n, n * executor.period_s, executor.image, program)
            if executor.mailbox.pending():
                executor.mailbox.drain(n, program.set_parameter, program.parameters, executor.period_s)
            mirror.pump()
            mirror.beat()
        assert request.done.is_set() and request.error is None
        assert seen.rows == scan
        changed = sum(1 for before, row in zip(scan, scan[1:]) if before[1:] != row[1:])
        assert 6 <= changed < 20                             # a parameter step, or a ramp of a few cycles
        assert link.changes.header[WRITTEN] == 1 + changed   # the first cycle's record, then one per change
    finally:
        link.stop()
        mirror.close()
