"""The retain file: one JSON record with a SHA-256 checksum, written atomically, read strictly.

The file holds one JSON object on one line (keys sorted, UTF-8; ``python -m
json.tool FILE`` shows it indented)::

    {"checksum": "sha256:<hex>",
     "record": {"format": "rtctl-retain", "version": 1,
                "profile": "quanser-rip", "controller": "lqr",
                "written": "2026-12-19T01:02:03Z", "cycle": 5210, "reason": "online change",
                "fingerprint": "sha256:<hex>", "meaning": {NAME: {...}, ...},
                "values": {NAME: value, ...}}}

``checksum`` is the SHA-256 of the record's canonical JSON (keys sorted, no
spaces, no NaN), so a changed value, a cut file or a bit flip is found
whatever the file's whitespace.  Values are SI floats; JSON's shortest
round-trip form gives back the very same float.

Writing (:func:`write_atomic`): the bytes go to ``.FILE.tmp`` in the same
directory, are flushed and fsynced, the temp file is renamed over ``FILE``
(atomic on POSIX file systems) and the directory is fsynced, so the rename
itself survives a power cut.  At every instant ``FILE`` is a complete old
or a complete new set; a run killed mid-write leaves at most the temp file,
which the next start removes.

Test hook (documented, honest, off by default): when the environment variable
``RTCTL_RETAIN_TEST_PAUSE`` holds a number of seconds, the writer sleeps that
long between the temp file's fsync and the rename, so that a test can kill the
runtime inside the write window (tests/retain/test_run.py).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import time
from pathlib import Path
from typing import Any

FORMAT = "rtctl-retain"
VERSION = 1
#: seconds to sleep between the temp file's fsync and the rename (tests only)
PAUSE_VARIABLE = "RTCTL_RETAIN_TEST_PAUSE"
#: the largest retain file read, bytes (a file far larger is not ours)
MAX_BYTES = 1 << 20


class RetainFileError(Exception):
    """A retain file that cannot be used; ``str()`` is the one-line reason."""


def canonical(value: Any) -> bytes:
    """The canonical JSON of ``value``: keys sorted, no spaces, UTF-8; NaN and infinities refused."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=False,
                      ensure_ascii=False).encode("utf-8")


def digest(value: Any) -> str:
    """``sha256:<hex>`` of :func:`canonical` ``(value)``."""
    return "sha256:" + hashlib.sha256(canonical(value)).hexdigest()


def encode(record: dict[str, Any]) -> bytes:
    """The file's bytes for ``record``: the record and its checksum."""
    # one line: ``indent`` would switch json to its pure-Python encoder, ~10x the time the writer holds the GIL
    text = json.dumps({"checksum": digest(record), "record": record}, sort_keys=True, allow_nan=False,
                      ensure_ascii=False)
    return (text + "\n").encode("utf-8")


def temp_path(path: Path) -> Path:
    """Where :func:`write_atomic` writes before the rename: ``.NAME.tmp`` beside ``path``."""
    return path.with_name(f".{path.name}.tmp")


def write_atomic(path: Path, data: bytes) -> None:
    """Replace ``path`` by ``data`` atomically and durably (temp file, fsync, rename, fsync of the directory).

    Raises OSError (disk full, permissions); ``path`` is then untouched and the
    temp file removed.
    """
    temp = temp_path(path)
    try:
        fd = os.open(temp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view):]
            os.fsync(fd)
        finally:
            os.close(fd)
        pause = os.environ.get(PAUSE_VARIABLE)
        if pause:
            time.sleep(float(pause))
        os.replace(temp, path)
    except OSError:
        try:
            os.unlink(temp)
        except OSError:
            pass
        raise
    directory = os.open(path.parent, os.O_RDONLY | os.O_DIRECTORY)
    try:
        os.fsync(directory)
    finally:
        os.close(directory)


def read_record(path: Path) -> dict[str, Any]:
    """The checked record of the retain file ``path``.

    Raises
    ------
    RetainFileError
        Unreadable, empty, truncated, not JSON, not a retain file, a bad
        checksum or a malformed record; the message says which.
    """
    try:
        with open(path, "rb") as handle:
            data = handle.read(MAX_BYTES + 1)
    except OSError as exc:
        raise RetainFileError(f"cannot be read: {exc.strerror or exc}") from None
    if not data:
        raise RetainFileError("is empty (0 bytes)")
    if len(data) > MAX_BYTES:
        raise RetainFileError(f"is larger than {MAX_BYTES} bytes, not a retain file")
    try:
        outer = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as exc:
        if not data.rstrip().endswith(b"}"):
            raise RetainFileError(f"is truncated: {len(data)} bytes that end inside the JSON") from None
        raise RetainFileError(f"is not JSON: {exc}") from None
    if not isinstance(outer, dict) or set(outer) != {"checksum", "record"} or not isinstance(outer["record"], dict):
        raise RetainFileError("is not a retain file: expected an object with 'checksum' and 'record'")
    record = outer["record"]
    if record.get("format") != FORMAT or record.get("version") != VERSION:
        raise RetainFileError(f"is not a {FORMAT} version {VERSION} file: format {record.get('format')!r}, "
                              f"version {record.get('version')!r}")
    try:
        expected = digest(record)
    except ValueError:
        expected = "(a record with NaN)"
    if outer["checksum"] != expected:
        raise RetainFileError(f"has a bad checksum: the file says {str(outer['checksum'])[:20]}..., its record "
                              f"hashes to {expected[:20]}... (changed or damaged after it was written)")
    _check_fields(record)
    return record


def _check_fields(record: dict[str, Any]) -> None:
    """Refuse a record whose fields have the wrong types (a checksum over a malformed record)."""
    for key, kind in (("profile", str), ("controller", str), ("written", str), ("reason", str),
                      ("fingerprint", str), ("cycle", int), ("meaning", dict), ("values", dict)):
        if not isinstance(record.get(key), kind) or isinstance(record.get(key), bool):
            raise RetainFileError(f"has a malformed record: {key!r} is not a {kind.__name__}")
    for name, value in record["values"].items():
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise RetainFileError(f"has a malformed record: the value of {name!r} is {value!r}, not a finite number")
