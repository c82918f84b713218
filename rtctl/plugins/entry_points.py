"""The installed entry points of rtctl's plugin groups, read once per installation change.

Reading them with :mod:`importlib.metadata` means importing it (email,
zipfile, csv ...) and opening every installed distribution's metadata: on a
Raspberry Pi that is a noticeable part of ``rtctl run``'s start-up.  So the
result is kept in a small JSON file (``$RTCTL_CACHE_DIR``, else
``$XDG_CACHE_HOME/rtctl``, else ``~/.cache/rtctl``; one per interpreter and
search path, so that processes with different paths do not overwrite each
other's: a command and a campaign worker whose path has the profile's
folder), valid while the search path and the modification time of each of its folders
are unchanged (installing, upgrading or removing a package changes its
folder) and each contributing distribution's ``entry_points.txt`` is
unchanged.  Otherwise the distributions are read again and the file
rewritten.  A cache that cannot be read or written is simply not used.
"""

from __future__ import annotations

import json
import os
import sys
import zlib
from pathlib import Path

#: bump when the file's layout changes
FORMAT = 1


def read(groups: tuple[str, ...]) -> list[tuple[str, str, str, str, str]]:
    """``(group, name, value, distribution, version)`` of every entry point in ``groups``.

    A distribution found twice on the search path counts once (the first,
    the one Python imports), as :func:`importlib.metadata.entry_points` does.
    """
    path = _cache_file()
    state = _search_path_state()
    cached = _load(path, state, groups)
    if cached is not None:
        return cached
    points, files = _scan(groups)
    if files is not None:
        _store(path, {"format": FORMAT, "groups": list(groups), "search_path": state, "files": files,
                      "points": points})
    return points


def _cache_file() -> Path | None:
    base = os.environ.get("RTCTL_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"), "rtctl")
    if base.startswith("~"):     # no home directory to expand: no cache
        return None
    key = chr(0).join([sys.prefix, sys.executable, *(entry or os.getcwd() for entry in sys.path)])
    tag = f"{zlib.crc32(key.encode()):08x}"   # zlib: imported anyway
    return Path(base) / f"entry-points-{tag}.json"


def _stat(path: str) -> list[int] | None:
    try:
        info = os.stat(path)
    except (OSError, ValueError):
        return None
    return [info.st_mtime_ns, info.st_size]


def _search_path_state() -> list:
    """Each sys.path entry with its modification time (None when it does not exist); "" is the working directory."""
    entries = [entry or os.getcwd() for entry in sys.path]
    return [[entry, _stat(entry)] for entry in entries]


def _load(path: Path | None, state: list, groups: tuple[str, ...]) -> list | None:
    if path is None:
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        if (data["format"] != FORMAT or data["groups"] != list(groups) or data["search_path"] != state
                or any(_stat(file) != stamp for file, stamp in data["files"])):
            return None
        return [tuple(point) for point in data["points"]]
    except (OSError, ValueError, KeyError, TypeError):
        return None


def _store(path: Path | None, data: dict) -> None:
    if path is None:
        return
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        temporary = path.with_name(f"{path.name}.{os.getpid()}.tmp")
        temporary.write_text(json.dumps(data), encoding="utf-8")
        os.replace(temporary, path)
    except OSError:
        pass


def _scan(groups: tuple[str, ...]) -> tuple[list, list | None]:
    """The entry points, and the files to watch (None: a distribution whose files cannot be watched)."""
    import importlib.metadata

    points: list[tuple[str, str, str, str, str]] = []
    files: list | None = []
    seen: set[str] = set()
    for dist in importlib.metadata.distributions():
        # the folder's normalised name (cheap), as importlib.metadata dedups; the metadata only if need be
        key = getattr(dist, "_normalized_name", None) or (dist.metadata["Name"] or "").lower().replace("-", "_")
        if key in seen:
            continue
        seen.add(key)
        found = [p for p in dist.entry_points if p.group in groups]
        if not found:
            continue
        folder = getattr(dist, "_path", None)
        if folder is None or files is None:
            files = None
        else:
            watched = str(Path(folder) / "entry_points.txt")
            files.append([watched, _stat(watched)])
        for point in found:
            points.append((point.group, point.name, point.value, dist.metadata["Name"] or "?", dist.version))
    return points, files
