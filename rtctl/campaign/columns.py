"""Arrow tables of result rows, built from the columns' buffers, so that writing results never imports pandas.

pyarrow's converters from Python objects (``pyarrow.array``,
``Table.from_pylist``) and ``pyarrow.parquet.read_table`` import pandas on
their first call, to ask whether a value is one of its arrays: 0.4-0.7 s of
CPU in the process that writes a campaign's results, while every core runs a
trial (measured on the 2-core VM, pyarrow 26).  Here each column is put
together from its buffers (``Array.from_buffers``): the values packed by
:mod:`array`, a validity bitmap where a value is None.  The values are those
``Table.from_pylist`` makes of the same rows (``tests/campaign/test_results.py``
compares them); NaN stays a NaN, not a null, as there.
"""

from __future__ import annotations

import operator
from array import array
from typing import Any

#: the :mod:`array` type code of each fixed-width Arrow type's values (8 bytes each)
CODES = {"double": "d", "int64": "q"}


def _text(value: Any) -> str:
    if not isinstance(value, str):
        raise TypeError(f"expected a str in a string column of campaign results, found {value!r}")
    return value


#: what each Arrow type's column makes of a value, and gives back (``to_pylist``): the Python value it holds
HELD = {"double": float, "int64": operator.index, "bool": bool, "string": _text}


def _bitmap(flags: list[bool]) -> bytes:
    """Arrow's bit-packed booleans, least significant bit first."""
    packed = bytearray((len(flags) + 7) // 8)
    for i, flag in enumerate(flags):
        if flag:
            packed[i >> 3] |= 1 << (i & 7)
    return bytes(packed)


def column(pa, kind, values: list[Any]):
    """One Arrow array of type ``kind`` (float64, int64, bool or string) holding ``values`` (None: null)."""
    present = [v is not None for v in values]
    validity = None if all(present) else pa.py_buffer(_bitmap(present))
    name = str(kind)
    if name not in HELD:
        raise TypeError(f"no column of Arrow type {kind} in campaign results")
    cast = HELD[name]                       # an int column takes no float, as pyarrow's
    if name in CODES:
        zero = 0.0 if name == "double" else 0
        data = array(CODES[name], [zero if v is None else cast(v) for v in values])
        return pa.Array.from_buffers(kind, len(values), [validity, pa.py_buffer(data)])
    if name == "bool":
        return pa.Array.from_buffers(kind, len(values), [validity, pa.py_buffer(_bitmap([cast(v) for v in values]))])
    encoded = [b"" if v is None else cast(v).encode() for v in values]
    offsets = array("i", [0])
    for text in encoded:
        offsets.append(offsets[-1] + len(text))
    return pa.Array.from_buffers(kind, len(values), [validity, pa.py_buffer(offsets),
                                                     pa.py_buffer(b"".join(encoded))])


def held(row: dict[str, Any], types: dict[str, str]) -> dict[str, Any]:
    """``row`` as a table of these columns (name -> Arrow type name) holds it and gives it back (``to_pylist``).

    Every column, in order; a column missing from the row, or None, is None.
    """
    return {name: None if row.get(name) is None else HELD[kind](row.get(name)) for name, kind in types.items()}


def table(pa, rows: list[dict[str, Any]], schema):
    """The rows as one Arrow table of ``schema`` (a column missing from a row is null there)."""
    return pa.Table.from_arrays([column(pa, field.type, [row.get(field.name) for row in rows]) for field in schema],
                                schema=schema)
