"""What the process that owns the worker processes loads before it forks them, so that every worker starts with it.

Imported by :meth:`rtctl.campaign.pool.ProcessPool.start`: the trial runner
with everything it imports, and the plugin registry (the installed
distributions' entry points, :func:`rtctl.plugins.available`), as a worker of
``multiprocessing.Pool`` (fork) inherits them from its parent.

Without the registry read before the fork, each worker read it again at its first trial, and
never from the on-disk cache (:mod:`rtctl.plugins.entry_points`): the cache is
valid for one ``sys.path``, and a worker's is its parent's after the profile's
folder joined it (the import root), so every worker parsed every installed
distribution's metadata, 0.18 s of CPU on a quiet 2-core VM (0.25-0.5 s of its
first trial's ``setup_s`` under load), and rewrote the cache for the next
command to miss in turn (docs/campaigns-history.md, "Why a trial ran slower").
"""

from __future__ import annotations

from rtctl import plugins
from rtctl.campaign import runner

__all__ = ["runner"]                # imported to be inherited by every worker forked after it

try:
    plugins.available("plant")      # reads the registry of every kind in one pass (then cached in this process)
except Exception:                   # noqa: BLE001  a broken installation: each trial reports it as its own error
    pass
