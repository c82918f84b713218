"""The two log file formats: CSV for people and MATLAB, ``.rlog`` for size and speed.

CSV::

    # rtctl-log {"period": 0.001, "profile": "quanser-rip", ...}
    t [s],cycle [1],alpha [rad],...
    0.0,0.0,0.0123,...
    # end {"complete": true, "dropped": 0, "rows": 5000}

``.rlog`` (binary)::

    b"RTCTLLOG"  uint32 version (1)  uint32 n   n bytes of JSON, space padded
    records of len(columns) float64, little-endian, back to back

The JSON holds ``columns``, ``units`` and the metadata.  It is written with
room to spare and rewritten in place on a clean stop with ``complete``,
``rows`` and ``dropped``, so a file whose header says ``complete: false``
was cut short (SIGKILL, power loss) and is valid up to its last whole record.

The run's events are ``# event {json}`` lines among a CSV log's rows, and the
same lines in the sidecar ``FILE.events`` of an ``.rlog`` (:mod:`rtctl.log.events`);
:func:`read` returns them in ``info["events"]``.
"""

from __future__ import annotations

import json
import math
import struct
from collections.abc import Sequence
from typing import Any, BinaryIO

import numpy as np

from rtctl.errors import ConfigError
from rtctl.log.events import parse_events, sidecar

MAGIC = b"RTCTLLOG"
VERSION = 1
_PREFIX = struct.Struct("<8sII")
_SPARE = 1024
#: longest fault/stop reason kept in the end marker, characters
MAX_REASON = 400


def format_of(path: str) -> str:
    """``"csv"`` or ``"rlog"`` from the file name; ConfigError otherwise."""
    lower = path.lower()
    if lower.endswith(".csv"):
        return "csv"
    if lower.endswith(".rlog"):
        return "rlog"
    raise ConfigError(f"{path}: expected a log file name ending in .csv or .rlog")


def write_header(file: BinaryIO, fmt: str, names: Sequence[str], units: Sequence[str],
                 metadata: dict[str, Any]) -> dict[str, Any]:
    """Write the header; returns it (for :func:`write_end`), ``file`` is at the first record."""
    info = dict(metadata, columns=list(names), units=list(units), complete=False, rows=None, dropped=None)
    if fmt == "csv":
        file.write(f"# rtctl-log {json.dumps(info, sort_keys=True)}\n".encode())
        file.write((",".join(f"{n} [{u}]" for n, u in zip(names, units)) + "\n").encode())
        return info
    text = json.dumps(info, sort_keys=True).encode()
    size = (len(text) + _SPARE + 7) // 8 * 8
    file.write(_PREFIX.pack(MAGIC, VERSION, size))
    file.write(text.ljust(size))
    info["_size"] = size
    return info


def write_end(file: BinaryIO, fmt: str, header: dict[str, Any], end: dict[str, Any]) -> None:
    """Mark the log complete: an ``# end`` line (CSV) or the header rewritten in place (rlog)."""
    if fmt == "csv":
        file.write(f"# end {json.dumps(end, sort_keys=True)}\n".encode())
        return
    info = {k: v for k, v in header.items() if k != "_size"}
    info.update(end)
    text = json.dumps(info, sort_keys=True).encode()
    size = header["_size"]
    if len(text) > size:
        raise RuntimeError("rlog header has no room for the end marker")
    position = file.tell()
    file.seek(_PREFIX.size)
    file.write(text.ljust(size))
    file.seek(position)


def read(path: str) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Columns by name and the header of a log file.

    What is valid is read; what is not is dropped and said in ``info["problems"]``
    (one short sentence each): a partial last record at any byte offset, CSV rows
    that are not ``len(columns)`` numbers (counted), an end marker that disagrees
    with the rows read, an event line that is not readable, an ``.rlog``'s events
    file missing.  The events read are ``info["events"]`` (dicts: ``cycle``, ``t``
    in s, ``wall`` in Unix s, ``kind``, ``severity``, ``text``).  A file that cannot be a log at all (missing, a
    directory, no rtctl header, a header that is not JSON or names no columns)
    is one ConfigError line.
    """
    fmt = format_of(path)
    try:
        with open(path, "rb") as file:
            data = file.read()
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read log: {exc.strerror or exc}") from None
    if fmt == "rlog":
        return _read_rlog(path, data)
    return _read_csv(path, data)


def _read_rlog(path: str, data: bytes) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    if len(data) < _PREFIX.size:
        raise ConfigError(f"{path}: not an rtctl log (too short: {len(data)} bytes)")
    magic, version, size = _PREFIX.unpack_from(data)
    if magic != MAGIC or version != VERSION:
        raise ConfigError(f"{path}: expected an rtctl .rlog version {VERSION}; found magic {magic!r} version {version}")
    if _PREFIX.size + size > len(data):
        raise ConfigError(f"{path}: header of {size} bytes passes the end of the file ({len(data)} bytes)")
    info = _header(path, data[_PREFIX.size:_PREFIX.size + size])
    problems: list[str] = info["problems"]
    width = len(info["columns"])
    body = data[_PREFIX.size + size:]
    whole = len(body) // (8 * width) * (8 * width)
    if whole != len(body):
        problems.append(f"partial last record ({len(body) - whole} of {8 * width} bytes) dropped")
    values = np.frombuffer(body[:whole], dtype="<f8").reshape(-1, width).astype(np.float64)
    info["events"] = []
    if isinstance(info.get("events_file"), str):
        _read_sidecar(sidecar(path), info)
    return _columns(info, values), info


def _read_sidecar(path: str, info: dict[str, Any]) -> None:
    """The events of an ``.rlog`` from its events file (a missing or cut file is a problem, not an error)."""
    try:
        with open(path, "rb") as file:
            text = file.read().decode("utf-8", errors="replace")
    except OSError as exc:
        info["problems"].append(f"events file {path} not read: {exc.strerror or exc}")
        return
    lines = text.split("\n")
    if lines[-1]:
        info["problems"].append(f"events file: partial last line ({len(lines[-1])} characters) dropped")
    info["events"], problems = parse_events(lines[:-1])
    info["problems"] += [f"events file: {p}" for p in problems]


def _read_csv(path: str, data: bytes) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    text = data.decode("utf-8", errors="replace")
    lines = text.split("\n")
    if not lines[0].startswith("# rtctl-log "):
        raise ConfigError(f"{path}: expected an rtctl CSV log starting with '# rtctl-log'; found {lines[0][:40]!r}")
    info = _header(path, lines[0][len("# rtctl-log "):])
    problems: list[str] = info["problems"]
    width = len(info["columns"])
    body = lines[2:]
    if body and body[-1] != "":
        problems.append(f"partial last line ({len(body[-1])} characters) dropped")
    body = body[:-1]  # the text after the last newline: empty, or a line cut by SIGKILL
    rows: list[list[float]] = []
    garbage = 0
    end_line = None
    first_bad = None
    for number, line in enumerate(body, start=3):
        if line.startswith("# end "):
            end_line = (number, line[len("# end "):])
            continue
        if not line or line.startswith("#"):
            continue
        row = _numbers(line, width)
        if row is None or end_line is not None:
            garbage += 1
            first_bad = first_bad or number
            continue
        rows.append(row)
    info["events"], unreadable = parse_events(body, first_line=3)
    problems += unreadable
    if garbage:
        problems.append(f"{garbage} malformed row{'s' if garbage > 1 else ''} dropped (first at line {first_bad})")
    if end_line is not None:
        try:
            end = json.loads(end_line[1])
            if not isinstance(end, dict):
                raise ValueError
        except ValueError:
            problems.append(f"end marker at line {end_line[0]} is not readable; taken as cut short")
        else:
            info.update(end)
    values = np.array(rows, dtype=np.float64).reshape(-1, width)
    return _columns(info, values), info


def _numbers(line: str, width: int) -> list[float] | None:
    parts = line.split(",")
    if len(parts) != width:
        return None
    try:
        return [float(p) for p in parts]
    except ValueError:
        return None


def _header(path: str, text: bytes | str) -> dict[str, Any]:
    """The header JSON, checked: columns a non-empty list of names, units to match, a usable period."""
    try:
        info = json.loads(text)
    except (ValueError, RecursionError):
        raise ConfigError(f"{path}: the log header is not valid JSON") from None
    if not isinstance(info, dict):
        raise ConfigError(f"{path}: the log header is not a JSON object")
    columns = info.get("columns")
    if not isinstance(columns, list) or not columns or not all(isinstance(c, str) for c in columns):
        raise ConfigError(f"{path}: the log header names no columns (expected a list of column names)")
    if len(set(columns)) != len(columns) or "t" not in columns:
        raise ConfigError(f"{path}: the log header's columns must be unique and include 't'")
    problems: list[str] = []
    units = info.get("units")
    if not isinstance(units, list) or len(units) != len(columns) or not all(isinstance(u, str) for u in units):
        problems.append("units in the header do not match the columns; shown as 1")
        info["units"] = ["1"] * len(columns)
    period = info.get("period")
    if period is not None and (isinstance(period, bool) or not isinstance(period, (int, float))
                               or not math.isfinite(period) or period <= 0):
        problems.append(f"period in the header is not a positive number ({str(period)[:20]!r}); ignored")
        info["period"] = None
    for key in ("kinds", "disturbances"):
        if key in info and not isinstance(info[key], (dict if key == "kinds" else list)):
            problems.append(f"{key} in the header unreadable; ignored")
            info.pop(key)
    info["problems"] = problems
    return info


def _columns(info: dict[str, Any], data: np.ndarray) -> dict[str, np.ndarray]:
    info["rows_read"] = int(data.shape[0])
    rows = info.get("rows")
    if info.get("complete") and isinstance(rows, int) and rows != data.shape[0]:
        info["problems"].append(f"the end marker says {rows} rows, {data.shape[0]} read")
    return {name: np.ascontiguousarray(data[:, i]) for i, name in enumerate(info["columns"])}
