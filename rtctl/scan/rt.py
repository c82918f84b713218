"""Real-time set-up of the scan thread: SCHED_FIFO, mlockall, CPU affinity, frozen GC.

Each step is tried; a refusal (no permission, not Linux) is reported once
as a warning and the runtime goes on, as OpenPLC and ros2_control do.
"""

from __future__ import annotations

import ctypes
import gc
import os
from collections.abc import Callable

from rtctl.profile.schema import Realtime

MCL_CURRENT = 1
MCL_FUTURE = 2


def apply_realtime(config: Realtime, warn: Callable[[str], None]) -> list[str]:
    """Apply what ``config`` asks before the loop; returns what took effect."""
    applied: list[str] = []
    if config.cpu is not None:
        try:
            os.sched_setaffinity(0, {config.cpu})
            applied.append(f"cpu {config.cpu}")
        except (OSError, AttributeError) as exc:
            warn(f"CPU affinity {config.cpu} refused ({_reason(exc)}); running unpinned")
    if config.lock_memory:
        error = _mlockall()
        if error:
            warn(f"mlockall refused ({error}); memory may page out")
        else:
            applied.append("mlockall")
    if config.priority is not None:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(config.priority))
            applied.append(f"SCHED_FIFO {config.priority}")
        except (OSError, AttributeError) as exc:
            warn(f"SCHED_FIFO priority {config.priority} refused ({_reason(exc)}); running SCHED_OTHER")
    return applied


def freeze_gc(mode: str) -> str:
    """After start-up: collect, then freeze what survived so later passes skip it."""
    if mode == "normal":
        return "gc normal"
    gc.collect()
    gc.freeze()
    if mode == "disable":
        gc.disable()
        return "gc frozen and disabled"
    return "gc frozen"


def restore(config: Realtime) -> None:
    """Undo what cannot outlive the run in this process (GC state, scheduler)."""
    gc.unfreeze()
    gc.enable()
    if config.priority is not None:
        try:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        except (OSError, AttributeError):
            pass
    if config.lock_memory:
        libc = _libc()
        if libc is not None:
            libc.munlockall()


def _libc():
    import ctypes.util   # subprocess, tempfile, shutil: only a run that locks memory looks for libc

    name = ctypes.util.find_library("c")
    return ctypes.CDLL(name, use_errno=True) if name else None


def _mlockall() -> str:
    libc = _libc()
    if libc is None:
        return "no libc"
    if libc.mlockall(MCL_CURRENT | MCL_FUTURE) != 0:
        return os.strerror(ctypes.get_errno())
    return ""


def _reason(exc: BaseException) -> str:
    return exc.strerror if isinstance(exc, OSError) and exc.strerror else type(exc).__name__
