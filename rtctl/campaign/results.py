"""Campaign results in Parquet: one row per trial, streamed to disk as trials finish.

The results path (``results/NAME.parquet``) is a directory of Parquet part
files with one schema, the layout pandas, pyarrow and DuckDB read as one
table::

    pandas.read_parquet("results/NAME.parquet")
    duckdb.sql("SELECT * FROM 'results/NAME.parquet/*.parquet'")

Rows are buffered and written as a new part every ``flush_rows`` rows or
``flush_seconds`` s, and at the end; a part is written to a temporary name and
renamed, so whatever happens to the process (Ctrl-C, SIGKILL, power loss),
every part on disk is complete.  A rerun reads the trial ids already there
and runs only the others.
"""

from __future__ import annotations

import importlib.util
import os
import tempfile
import time
import uuid
from pathlib import Path
from typing import Any

from rtctl.campaign import columns
from rtctl.campaign.columns import held
from rtctl.errors import ConfigError

#: identity and bookkeeping columns, then parameters, then metrics, then timings
IDENTITY = {"id": "str", "index": "int", "draw": "int", "controller": "str", "seed": "int",
            "status": "str", "reason": "str"}
TIMINGS = {"setup_s": "float", "sim_s": "float", "wall_s": "float", "worker": "str"}
#: the Arrow type (its alias) of each kind of column
ARROW = {"str": "string", "int": "int64", "float": "double", "bool": "bool"}


def _arrow():
    check_arrow()
    import pyarrow
    import pyarrow.parquet
    return pyarrow


def check_arrow() -> None:
    """ConfigError (one line, exit 2) unless pyarrow is installed; found, not imported (its import, 0.2 s of CPU,
    waits for the first part written, and is not paid before the first trial)."""
    if importlib.util.find_spec("pyarrow") is None:
        raise ConfigError("campaign results need pyarrow: pip install 'rtctl[campaign]'")


def row_columns(parameters: list[str], metrics: dict[str, str]) -> dict[str, str]:
    """Column name -> kind (``str``, ``int``, ``float``, ``bool``) of a campaign's rows, in their order."""
    return {**IDENTITY, **{p: "float" for p in parameters}, **metrics, **TIMINGS}


def schema(columns: dict[str, str]):
    """The Arrow schema of rows with these columns (name -> kind, :func:`row_columns`)."""
    pa = _arrow()
    return pa.schema([(name, pa.type_for_alias(ARROW[kind])) for name, kind in columns.items()])


def stored(row: dict[str, Any], columns: dict[str, str]) -> dict[str, Any]:
    """``row`` as :func:`read_results` gives it back once written with these columns (name -> kind): every column,
    None where the row has no value, each value as its column holds it (without pyarrow)."""
    return held(row, {name: ARROW[kind] for name, kind in columns.items()})


def check_results_path(path: str) -> None:
    """ConfigError (one line, exit 2) unless ``path`` is, or can be created as, a results directory.

    A probe directory is created and removed again in ``path`` or, when it does
    not exist yet, in its nearest existing parent, so ``/proc/x.parquet`` or a
    read-only mount is found before the first trial runs, not after the run.
    """
    target = Path(os.path.abspath(path))
    if target.exists() and not target.is_dir():
        raise ConfigError(f"{path}: expected a results directory (NAME.parquet/ of part files), found a file")
    existing = target
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise ConfigError(f"{path}: cannot create the results directory: {existing} is not a directory")
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".rtctl-probe-", dir=existing))
    except OSError as exc:
        raise ConfigError(f"{path}: cannot write the results there ({exc.strerror or exc})") from None


class ResultsWriter:
    """Buffers rows and writes them as complete Parquet parts under ``path``."""

    def __init__(self, path: str, columns: dict[str, str], flush_rows: int = 64, flush_seconds: float = 2.0) -> None:
        check_arrow()
        self.pa = None                  # pyarrow, imported at the first part
        self.path = Path(path)
        check_results_path(path)
        self.path.mkdir(parents=True, exist_ok=True)
        self.columns = columns
        self.flush_rows = flush_rows
        self.flush_seconds = flush_seconds
        self.rows: list[dict[str, Any]] = []
        self.written = 0
        self._last = time.monotonic()
        self._tag = f"{time.strftime('%Y%m%dT%H%M%S')}-{uuid.uuid4().hex[:6]}"
        self._part = 0

    def add(self, row: dict[str, Any]) -> None:
        self.rows.append(row)
        if len(self.rows) >= self.flush_rows or time.monotonic() - self._last >= self.flush_seconds:
            self.flush()

    def flush(self) -> None:
        """Write the buffered rows as one new part (atomically: temporary name, then rename)."""
        self._last = time.monotonic()
        if not self.rows:
            return
        if self.pa is None:
            self.pa = _arrow()
            self.schema = schema(self.columns)
        table = columns.table(self.pa, self.rows, self.schema)
        final = self.path / f"part-{self._tag}-{self._part:05d}.parquet"
        temporary = final.with_suffix(".tmp")
        self.pa.parquet.write_table(table, temporary)
        os.replace(temporary, final)
        self._part += 1
        self.written += len(self.rows)
        self.rows.clear()

    def close(self) -> None:
        self.flush()


def read_results(path: str):
    """Every row under ``path`` as one pyarrow Table (None when there are none yet; then pyarrow is not imported).

    Each part is read as one file (``ParquetFile``: ``parquet.read_table``
    would import pandas, see :mod:`rtctl.campaign.columns`).
    """
    parts = sorted(Path(path).glob("part-*.parquet")) if Path(path).is_dir() else []
    if not parts:
        return None
    pa = _arrow()
    return pa.concat_tables([pa.parquet.ParquetFile(p).read() for p in parts], promote_options="default")


def finished_ids(path: str) -> set[str]:
    """Ids of the trials already recorded under ``path`` (ok or failed)."""
    table = read_results(path)
    return set() if table is None else set(table.column("id").to_pylist())
