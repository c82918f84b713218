"""Worker processes on this machine for the campaign engine: items handed one by one, over each worker's pipe.

What ``--workers N`` runs on (and ``rtctl tune``, ``rtctl sim``'s experiments)
when no ``--scheduler`` is given.  The workers are forked from the calling
process, as a forked ``multiprocessing.Pool``'s are, at the first item (and a
killed one's replacement at once): they start with everything the caller has
imported and read, the trial runner and the plugin registry included
(:meth:`ProcessPool.start` imports :mod:`rtctl.campaign.preload` here
first), so a worker is ready in milliseconds.  Before, they were forked
from a ``multiprocessing`` fork server, a fresh interpreter that imported the
same modules again beside the command's own imports: ~0.3 s of CPU more before
the first trial, on the same cores (docs/campaigns.md, "Fixed work").  Each
worker closes its copies of the parent's ends of the pipes at once, so it sees
its pipe close when the parent is gone, however it went.  The first workers are
forked before the caller has started any thread (the campaign command imports
pyarrow at its first Parquet part, after them); a replacement forked later may
fork a process with threads, as ``multiprocessing.Pool`` replaces its workers.

Each worker holds :data:`DEPTH` items at a time: the one it runs and the next,
queued on its pipe, so it starts that one as soon as it has sent a result,
without waiting for this process (busy writing results, or not scheduled at
once on a machine whose every core runs a worker); a further item is handed to
it as each result comes back, so the trials spread evenly whatever their
length.  A worker that dies (killed, out of memory, a crash in C code) was
running one item, the first it held; its items are handed to a fresh worker,
and an item that was running on a worker that died more than
:data:`ALLOWED_FAILURES` times comes back as failed with a
:class:`KilledWorker` (Dask's rule, its ``allowed-failures`` default).
Workers ignore SIGINT: Ctrl-C at a terminal reaches the whole process group,
and the process that owns the pool stops it (:meth:`ProcessPool.close`).
"""

from __future__ import annotations

import importlib
import multiprocessing
import pickle
import signal
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from multiprocessing.connection import Connection, wait
from typing import Any

#: deaths of a worker an item may be on before it comes back failed (as Dask's ``allowed-failures``)
ALLOWED_FAILURES = 3
#: items a worker holds at a time: the one it runs and the next, queued on its pipe, so that it never waits for this
#: process between two items
DEPTH = 2
#: s a worker has to exit after it is told to, before it is terminated
EXIT_GRACE = 5.0


class KilledWorker(Exception):
    """An item was on a worker that died more than :data:`ALLOWED_FAILURES` times."""


def _serve(conn: Connection, folders: list[str], parent_ends: list[Connection]) -> None:
    """A worker: run each ``(function, item)`` received and send back ``(ok, result or exception)``.

    ``parent_ends`` are the parent's ends of the workers' pipes, this one's
    included, inherited by the fork: closed first, so that only the parent
    holds them and the pipe reads end when the parent goes.
    """
    from rtctl import plugins

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for end in parent_ends:
        end.close()
    for folder in folders:
        plugins.add_shipped(folder, folder)
    while True:
        try:
            data = conn.recv_bytes()
        except (EOFError, OSError):
            return
        try:
            message = pickle.loads(data)
            if message is None:
                return
            kind, payload = message
            if kind == "ship":
                for folder in payload:
                    plugins.add_shipped(folder, folder)
                continue
            function, item = payload
            reply = (True, function(item))
        except Exception as exc:
            reply = (False, exc)
        try:
            conn.send(reply)
        except Exception as exc:     # a result or an exception that does not pickle: its reason travels
            conn.send((False, RuntimeError(f"{type(exc).__name__}: {exc}")))


class _Worker:
    """One worker process and the parent's end of its pipe."""

    def __init__(self, context, folders: list[str], parent_ends: list[Connection]) -> None:
        self.conn, child = context.Pipe()
        self.process = context.Process(target=_serve, args=(child, folders, [*parent_ends, self.conn]), daemon=True,
                                       name="rtctl-worker")
        self.process.start()
        child.close()

    def alive(self) -> bool:
        """Its process runs: its sentinel is not ready.  Not ``Process.is_alive()``: that asks ``waitpid``, which
        says "running" for ever once something else in this process has reaped the worker (seen in the test suite
        after tests/benchmarks and tests/blocks: the sentinel ready, ``is_alive()`` true, the dead worker never
        replaced, its items failed as KilledWorker)."""
        return not wait([self.process.sentinel], 0)

    def stop(self, graceful: bool) -> None:
        """Tell the worker to exit (graceful) or terminate it; wait for it either way."""
        if graceful:
            try:
                self.conn.send(None)
            except OSError:
                pass
            self.process.join(EXIT_GRACE)
        if self.alive():
            self.process.terminate()
        self.process.join()
        self.conn.close()


class ProcessPool:
    """``workers`` worker processes on this machine (see the module docstring).

    Parameters
    ----------
    workers
        Worker processes (items that run at the same time).
    """

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self.context = multiprocessing.get_context("fork")
        self.slots: list[_Worker | None] = [None] * workers
        self.folders: list[str] = []

    def start(self) -> None:
        """Import the trial runner and read the plugin registry here (:mod:`rtctl.campaign.preload`), for the workers
        to inherit (they are forked at the first item)."""
        importlib.import_module("rtctl.campaign.preload")

    def worker(self, slot: int) -> _Worker:
        """The live worker of ``slot``, forked now if it has none or its process died."""
        worker = self.slots[slot]
        if worker is None or not worker.alive():
            if worker is not None:
                worker.stop(graceful=False)
            ends = [other.conn for other in self.slots if other is not None and other is not worker]
            worker = self.slots[slot] = _Worker(self.context, self.folders, ends)
        return worker

    def pids(self) -> dict[str, int]:
        """Worker name -> process id (each worker started if it is not)."""
        return {f"worker-{slot}": self.worker(slot).process.pid for slot in range(self.workers)}

    def ship(self, folders: Iterable[str]) -> None:
        """Put these folders first on every worker's ``sys.path`` as the profile's own modules (now and later)."""
        new = [folder for folder in folders if folder not in self.folders]
        self.folders.extend(new)
        for worker in self.slots:
            if new and worker is not None and worker.alive():
                worker.conn.send(("ship", new))

    def completed(self, function: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[tuple[int, bool, Any]]:
        """Yield ``(index, ok, result or exception)`` for each item as it finishes (items read as needed)."""
        stream = enumerate(items)
        retry: deque[tuple[int, Any]] = deque()
        deaths: dict[int, int] = {}
        held: dict[int, deque[tuple[int, Any]]] = {slot: deque() for slot in range(self.workers)}  # running first

        def fill(slot: int) -> None:
            """Hand ``slot`` items until it holds :data:`DEPTH` (or there are none left)."""
            queue = held[slot]
            while len(queue) < DEPTH:
                if queue and not self.slots[slot].alive():
                    return                         # it died holding items: its sentinel hands them on
                entry = retry.popleft() if retry else next(stream, None)
                if entry is None:
                    return
                message = ("run", (function, entry[1]))
                # a fresh worker only when the slot holds nothing: one that died since the check above still holds
                # the queue's items (its sentinel hands them on), and the next one must not get this item behind them
                worker = self.slots[slot] if queue else self.worker(slot)
                try:
                    worker.conn.send(message)
                except OSError:                    # it died since it was last seen alive
                    if queue:                      # as above
                        retry.appendleft(entry)
                        return
                    self.slots[slot].stop(graceful=False)
                    self.slots[slot] = None
                    self.worker(slot).conn.send(message)
                queue.append(entry)

        try:
            for slot in range(self.workers):
                fill(slot)
            while any(held.values()):
                waiting = {}
                for slot, queue in held.items():
                    if queue:
                        worker = self.slots[slot]
                        waiting[worker.conn] = waiting[worker.process.sentinel] = slot
                seen = set()
                for ready in wait(list(waiting)):
                    slot = waiting[ready]
                    if slot in seen:                # both its pipe and its sentinel were ready
                        continue
                    seen.add(slot)
                    index, item = held[slot].popleft()
                    reply = receive(self.slots[slot].conn)
                    if reply is None:                   # the worker died running this item
                        retry.extendleft(reversed(held[slot]))     # the ones queued behind it never started
                        held[slot].clear()
                        deaths[index] = deaths.get(index, 0) + 1
                        if deaths[index] <= ALLOWED_FAILURES:
                            retry.appendleft((index, item))
                            fill(slot)
                            continue
                        reply = (False, KilledWorker(f"item {index}: its worker died {deaths[index]} times"))
                    fill(slot)
                    yield index, *reply
        finally:
            for slot, queue in held.items():         # abandoned items: their workers go, fresh ones come
                if queue:
                    self.slots[slot].stop(graceful=False)
                    self.slots[slot] = None

    def close(self) -> None:
        """Stop every worker (they finish nothing: an item still running is abandoned)."""
        for slot, worker in enumerate(self.slots):
            if worker is not None:
                worker.stop(graceful=True)
                self.slots[slot] = None


def receive(conn: Connection) -> tuple[bool, Any] | None:
    """A worker's reply, or None when its process is gone (its sentinel was ready with nothing on the pipe)."""
    if not conn.poll():
        return None
    try:
        return conn.recv()
    except (EOFError, OSError):
        return None
