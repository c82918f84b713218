"""benchmarks.bench_stress keeps working: one tiny round per mode (0.5 s, no hog, no browser); facts, not times."""

from __future__ import annotations

from benchmarks import bench_stress


def test_one_round_per_mode_gives_every_figure_of_the_table(tmp_path):
    results = {(mode, 0): [bench_stress.one_round(mode, 0, 0.5, tmp_path, pages=0)] for mode in bench_stress.MODES}
    for (mode, _), (r,) in results.items():
        assert (r["mode"], r["exit"], r["state"], r["watchdog"]) == (mode, 0, "stopped", 0), r
        assert r["cycles"] > 0 and r["max"] >= r["p99.9"] >= r["p99"] >= 0
    assert results["on", 0][0]["modbus"] is not None and results["off", 0][0]["modbus"] is None
    lines = bench_stress.table(results, [0])
    assert [line.split()[:2] for line in lines[1:3]] == [["off", "0"], ["on", "0"]]
    assert lines[3].startswith("0 hogs, on / off: p99.9 ")


def test_hogs_are_gone_after_the_block_even_when_it_raises():
    try:
        with bench_stress.hogs(2) as started:
            assert all(hog.poll() is None for hog in started)
            raise KeyboardInterrupt
    except KeyboardInterrupt:
        pass
    assert all(hog.poll() is not None for hog in started)
