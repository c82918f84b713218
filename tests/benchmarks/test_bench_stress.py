"""benchmarks.bench_stress keeps working: one tiny round per mode (0.5 s, no hog, no browser); facts, not times."""

from __future__ import annotations

from benchmarks import bench_stress


def test_two_rounds_per_mode_give_every_figure_of_the_table(tmp_path):
    results = {(mode, 0): [bench_stress.one_round(mode, 0, 0.5, tmp_path, pages=0) for _ in range(2)]
               for mode in bench_stress.MODES}
    for (mode, _), runs in results.items():
        for r in runs:
            assert (r["mode"], r["exit"], r["state"], r["watchdog"]) == (mode, 0, "stopped", 0), r
            assert r["cycles"] > 0 and r["max"] >= r["p99.9"] >= r["p99"] >= 0
        # one round pooled alone is that round's own figure; two pooled lie within their rounds' figures
        alone = bench_stress.pooled(runs[:1])
        assert (alone["p99"], alone["p99.9"]) == (runs[0]["p99"], runs[0]["p99.9"])
        both = bench_stress.pooled(runs)["p99.9"]
        assert min(r["p99.9"] for r in runs) - 0.1 <= both <= max(r["p99.9"] for r in runs) + 0.1   # to a bin
    assert results["on", 0][0]["modbus"] is not None and results["off", 0][0]["modbus"] is None
    lines = bench_stress.table(results, [0])
    assert [line.split()[:3] for line in lines[2:4]] == [["off", "0", "2"], ["on", "0", "2"]]
    assert lines[4].startswith("0 hogs, on / off: p99.9 pooled ")
    assert [line.split()[:3] for line in lines[5:7]] == [["A/A", "off", "0"], ["A/A", "on", "0"]]
    late = bench_stress.pooled(results["off", 0])["late"]      # the tail as counts of the pooled cycles
    assert sorted(late) == list(bench_stress.LATE_US) and late[50] >= late[500] >= 0
    assert late[500] >= sum(1 for r in results["off", 0] if r["max"] > 500.1)     # a round's max is one of them


def test_hogs_are_gone_after_the_block_even_when_it_raises():
    try:
        with bench_stress.hogs(2) as started:
            assert all(hog.poll() is None for hog in started)
            raise KeyboardInterrupt
    except KeyboardInterrupt:
        pass
    assert all(hog.poll() is not None for hog in started)
