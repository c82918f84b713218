"""Results written from the columns' buffers are pyarrow's own table of the rows, bit for bit; writing and
reading results never imports pandas (0.4-0.7 s of CPU while every core runs a trial)."""

import struct
import subprocess
import sys

import pyarrow
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rtctl.campaign import columns

SCHEMA = pyarrow.schema([("id", pyarrow.string()), ("index", pyarrow.int64()), ("falls", pyarrow.int64()),
                         ("rms", pyarrow.float64()), ("balanced", pyarrow.bool_()), ("reason", pyarrow.string())])
VALUES = {"id": st.text(), "index": st.integers(-2 ** 63, 2 ** 63 - 1), "falls": st.integers(0, 10),
          "rms": st.floats(allow_nan=True, allow_infinity=True) | st.integers(-2 ** 53, 2 ** 53),
          "balanced": st.booleans(), "reason": st.text()}
#: a row: each column a value, None, or missing
ROWS = st.lists(st.fixed_dictionaries({}, optional={name: values | st.none() for name, values in VALUES.items()}),
                max_size=20)


def bits(table):
    """The table's values with every float as its 8 bytes (NaN and -0.0 compared exactly)."""
    return [{k: struct.pack("<d", v) if isinstance(v, float) else v for k, v in row.items()}
            for row in table.to_pylist()]


@settings(deadline=None, max_examples=150, suppress_health_check=[HealthCheck.too_slow])
@given(rows=ROWS)
def test_a_table_from_the_buffers_is_pyarrows_table_of_the_rows(rows):
    ours = columns.table(pyarrow, rows, SCHEMA)
    theirs = pyarrow.Table.from_pylist(rows, schema=SCHEMA)
    assert ours.schema == theirs.schema
    assert bits(ours) == bits(theirs)
    assert [ours.column(n).null_count for n in SCHEMA.names] == [theirs.column(n).null_count for n in SCHEMA.names]


@settings(deadline=None, max_examples=150, suppress_health_check=[HealthCheck.too_slow])
@given(rows=ROWS)
def test_a_row_as_held_is_the_row_the_table_gives_back(rows):
    types = {field.name: str(field.type) for field in SCHEMA}
    back = columns.table(pyarrow, rows, SCHEMA).to_pylist()
    held = [columns.held(row, types) for row in rows]
    assert [{k: struct.pack("<d", v) if isinstance(v, float) else v for k, v in row.items()} for row in held] == \
        [{k: struct.pack("<d", v) if isinstance(v, float) else v for k, v in row.items()} for row in back]
    assert all(list(row) == SCHEMA.names for row in held)


def test_writing_and_reading_results_leaves_pandas_unimported(tmp_path):
    code = f"""
import sys
from rtctl.campaign.results import ResultsWriter, read_results, row_columns
writer = ResultsWriter({str(tmp_path / 'r.parquet')!r}, row_columns(["plant.pendulum_mass"], {{"balanced": "bool"}}))
writer.add({{"id": "a", "index": 0, "status": "ok", "plant.pendulum_mass": 0.1, "balanced": True, "sim_s": 1.0}})
writer.close()
rows = read_results({str(tmp_path / 'r.parquet')!r}).to_pylist()
print(len(rows), rows[0]["plant.pendulum_mass"], rows[0]["balanced"], "pandas" in sys.modules)
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["1", "0.1", "True", "False"]
