"""Where trials run: worker processes on this machine, or a Dask cluster of any size.

``Engine()`` runs them on one worker process per core of this machine
(:class:`rtctl.campaign.pool.ProcessPool`: forked from this process, one item
at a time each, no Dask: the model of ``multiprocessing.Pool``, measured
against it in ``bench_campaign``); ``Engine(scheduler="tcp://HOST:8786")`` connects to a
Dask cluster started with ``dask scheduler`` / ``dask worker`` (or
dask-kubernetes, dask-jobqueue: anything with a scheduler address), for many
machines.  ``Engine(inline=True)`` runs the same functions one after the other
in this process (the baseline of the benchmark, and what library calls get
when no engine is in use).

Work is handed over as a function and an iterable of picklable items (read
as it is needed, a few per worker thread ahead); :meth:`Engine.completed`
yields ``(index, ok, value)`` as items finish (``value`` is the result, or the
exception it raised), :meth:`Engine.map` returns the results in order.  A worker that dies has its items rerun on another
worker (the pool forks a fresh one; on a cluster the scheduler reruns them); an
item that keeps killing workers comes back as failed.  :func:`run_trials` is what experiments call:
it uses the engine a command put in place with :func:`using`, else runs inline.
"""

from __future__ import annotations

import contextlib
import itertools
import os
import pickle
import uuid
from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import Any

from rtctl.errors import ConfigError

_current: Engine | None = None
#: items handed to the cluster per worker thread at a time (one running, the others queued behind it)
IN_FLIGHT = 4
_END = object()


class Engine:
    """Where trials run.

    Parameters
    ----------
    scheduler
        Address of a running Dask scheduler (``tcp://HOST:8786``); None runs on worker processes here.
    workers
        Worker processes on this machine (default: one per core).
    inline
        Run in this process, one item after the other.
    lazy
        Start at the first submission, not on entry (commands whose experiments
        may not hand over any trials).  Only a ``scheduler`` needs Dask: the
        lean runtime install of a Pi runs ``rtctl sim`` and ``rtctl tune`` on
        the worker processes too.
    """

    def __init__(self, scheduler: str | None = None, workers: int | None = None, inline: bool = False,
                 lazy: bool = False) -> None:
        if workers is not None and workers < 1:
            raise ConfigError(f"--workers: expected >= 1, found {workers}")
        self.scheduler = scheduler
        self.workers = workers or os.cpu_count() or 1
        self.inline = inline
        self.lazy = lazy
        self.client = None
        self.pool = None

    # -- life cycle -------------------------------------------------------------------------
    def __enter__(self) -> Engine:
        if not self.lazy:
            self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def start(self) -> None:
        """Make the worker processes ready to fork (the trial runner imported here) or connect to the scheduler.

        A no-op when inline or started.
        """
        if self.inline or self.client is not None or self.pool is not None:
            return
        if not self.scheduler:
            from rtctl.campaign.pool import ProcessPool

            self.pool = ProcessPool(self.workers)
            self.pool.start()
            return
        try:
            from distributed import Client
        except ImportError:
            raise ConfigError("--scheduler needs Dask: pip install 'rtctl[campaign]'") from None
        try:
            self.client = Client(self.scheduler, timeout="10s")
        except (OSError, TimeoutError) as exc:
            raise ConfigError(f"--scheduler {self.scheduler}: cannot connect: {exc}") from None

    def close(self) -> None:
        """Stop the worker processes or close the client (the cluster itself runs on)."""
        if self.client is not None:
            self.client.close()
            self.client = None
        if self.pool is not None:
            self.pool.close()
            self.pool = None

    @property
    def parallelism(self) -> int:
        """Items that run at the same time (total worker threads)."""
        if self.inline:
            return 1
        self.start()
        return self.pool.workers if self.pool else max(1, sum(self.client.nthreads().values()))

    @property
    def local_workers(self) -> int:
        """Worker processes of this engine on this machine; 1 inline, and 1 on a scheduler's cluster (the most one
        of its workers, elsewhere, holds at a time)."""
        return 1 if self.inline or self.scheduler else self.workers

    def describe(self) -> str:
        if self.inline:
            return "inline (this process)"
        if self.scheduler:
            return f"Dask scheduler {self.scheduler} ({self.parallelism} worker threads)"
        return f"{self.workers} worker processes on this machine"

    def worker_pids(self) -> dict[str, int]:
        """Worker name (a cluster's: its address) -> process id (for tests that kill one)."""
        self.start()
        return self.pool.pids() if self.pool else self.client.run(os.getpid)

    def ship(self, files: dict[str, dict[str, bytes]]) -> None:
        """Make a user's own modules (``{folder: {relative path: bytes}}``) importable on every worker.

        A no-op inline and for no files.  The worker processes on this machine
        import them from the folders themselves; a cluster's workers get copies
        (:mod:`rtctl.campaign.shipping`).
        """
        if not files or self.inline:
            return
        self.start()
        if self.pool:
            self.pool.ship(list(files))
            return
        from rtctl.campaign.shipping import UserModules

        self.client.register_plugin(UserModules(files))

    # -- work ----------------------------------------------------------------------------------
    def completed(self, function: Callable[[Any], Any], items: Iterable[Any],
                  key: Callable[[Any], str] | None = None) -> Iterator[tuple[int, bool, Any]]:
        """Run ``function(item)`` for each item; yield ``(index, ok, result or exception)`` as each finishes.

        ``items`` is read as it is needed: two items per worker process here (one running, one queued), at
        most :data:`IN_FLIGHT` items per worker thread on a cluster, so a long
        (lazy) stream is never held whole and its first results come back at
        once.  ``key(item)`` names an item's task on the cluster (unique per
        item; default a counter).
        """
        stream = iter(items)
        first = next(stream, _END)
        if first is _END:
            return
        stream = itertools.chain((first,), stream)
        self.start()
        if self.pool:
            yield from self.pool.completed(function, stream)
            return
        if self.inline:
            for i, item in enumerate(stream):
                try:
                    value = function(item)
                except Exception as exc:
                    yield i, False, exc
                else:
                    yield i, True, value
            return
        from distributed import as_completed

        tag = uuid.uuid4().hex[:8]
        numbered = enumerate(stream)
        pending: dict[str, tuple[int, Any]] = {}
        # this client's loop: as_completed otherwise waits on the default client's (the newest one in the
        # process), and with two clients open results then arrive only when that other loop wakes (s late)
        finished = as_completed(loop=self.client.loop)

        def submit() -> None:
            """Hand the next item, if there is one, to the cluster."""
            entry = next(numbered, None)
            if entry is not None:
                i, item = entry
                # as bytes: the scheduler unpickles a task's arguments, and it may not have the user's modules that a
                # trial's profile holds (only the workers get them, shipped); the worker unpickles them in call_pickled
                future = self.client.submit(call_pickled, pickle.dumps((function, item)),
                                            key=f"{key(item)}-{tag}" if key else f"rtctl-{tag}-{i}", pure=False)
                pending[future.key] = (i, future)
                finished.add(future)

        try:
            for _ in range(IN_FLIGHT * self.parallelism):
                submit()
            for future in finished:
                i, _ = pending.pop(future.key)
                ok = future.status == "finished"
                value = future.result() if ok else future.exception()
                future.release()
                submit()
                yield i, ok, value
        finally:
            self.client.cancel([f for _, f in pending.values()])

    def map(self, function: Callable[[Any], Any], items: Sequence[Any]) -> list[Any]:
        """``[function(item) for item in items]`` on the engine; raises on the first failure."""
        with using(self):
            return run_trials(function, items)


def call_pickled(payload: bytes) -> Any:
    """``function(item)`` of a pickled ``(function, item)`` (a cluster's task, see :meth:`Engine.completed`)."""
    function, item = pickle.loads(payload)
    return function(item)


def reason(exc: BaseException) -> str:
    """One line saying why an item failed."""
    name = type(exc).__name__
    if name == "KilledWorker":
        return "KilledWorker: the trial's worker process died every time it ran (allowed failures exceeded)"
    return f"{name}: {exc}".splitlines()[0]


@contextlib.contextmanager
def using(engine: Engine) -> Iterator[Engine]:
    """Make ``engine`` the one :func:`run_trials` uses inside the ``with`` block."""
    global _current
    previous, _current = _current, engine
    try:
        yield engine
    finally:
        _current = previous


def run_trials(function: Callable[[Any], Any], items: Sequence[Any],
               progress: Callable[[int, int], None] | None = None) -> list[Any]:
    """``[function(item) for item in items]`` on the engine in use (see :func:`using`), else in this process.

    ``function`` must be importable by name (a module-level function or a
    ``functools.partial`` of one) and ``items`` picklable, so that they can
    travel to a worker.  ``progress(done, total)`` is called as items finish.
    """
    engine = _current or Engine(inline=True)
    results: list[Any] = [None] * len(items)
    for done, (i, ok, value) in enumerate(engine.completed(function, items), start=1):
        if not ok:
            raise value
        results[i] = value
        if progress:
            progress(done, len(items))
    return results
