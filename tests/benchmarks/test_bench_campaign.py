"""bench_campaign's round order: every variant right after every other one equally often (a Williams design)."""

import collections

import pytest

from benchmarks.bench_campaign import balanced_orders


@pytest.mark.parametrize("count", [2, 3, 5, 6])
def test_every_variant_follows_every_other_one_equally_often_over_a_cycle(count):
    names = [f"v{i}" for i in range(count)]
    cycle = count if count % 2 == 0 else 2 * count
    rows = balanced_orders(names, cycle)
    assert all(sorted(row) == names for row in rows)               # each round runs every variant once
    after = collections.Counter((row[i], row[i + 1]) for row in rows for i in range(count - 1))
    assert set(after) == {(a, b) for a in names for b in names if a != b}
    assert len(set(after.values())) == 1
    assert collections.Counter(row[0] for row in rows) == {name: cycle // count for name in names}


def test_rounds_beyond_a_cycle_start_it_again():
    names = ["inline", "pool", "pool-parquet", "workers", "dask", "tree"]
    rows = balanced_orders(names, 9)
    assert rows[6:] == rows[:3] and len({tuple(row) for row in rows}) == 6
