"""The processes of a running ``rtctl run`` as the tests see them from outside (/proc)."""

from __future__ import annotations

from pathlib import Path


def child_pid(parent: int, module: str) -> int | None:
    """The child of ``parent`` that runs ``python -m MODULE`` (None when there is none yet)."""
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            cmdline = (entry / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if int(stat.rpartition(")")[2].split()[1]) == parent and module.encode() in cmdline:
            return int(entry.name)
    return None


def housekeeping_pid(scan_pid: int) -> int | None:
    """The housekeeping process (logger, status, HMI and web bridges) of the scan process ``scan_pid``."""
    return child_pid(scan_pid, "rtctl.housekeeping.process")
