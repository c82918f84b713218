"""A campaign's size is bounded before it starts, and its trials stream (issue 24, item 2)."""

from __future__ import annotations

import gc

import pytest

from rtctl.campaign import size, trials as trials_module
from rtctl.campaign.engine import Engine
from rtctl.campaign.execute import run_campaign
from rtctl.campaign.results import read_results
from rtctl.campaign.spec import load_campaign
from rtctl.campaign.trials import expand
from rtctl.errors import ConfigError
from tests import fuzzing

#: 3 draws x 2 grid points x 1 controller = 6 trials of 0.2 s
SMALL = """\
name: small
profile: quanser-rip
controllers: [lqr]
duration: 0.2 s
trials: 3
parameters:
  link.latency: {grid: [0 ms, 0.5 ms]}
  initial.pendulum_angle: {uniform: [-2 deg, 2 deg]}
"""


@pytest.fixture
def small_spec(tmp_path):
    path = tmp_path / "small.yaml"
    path.write_text(SMALL)
    return path


def campaign(small_spec, *args):
    out = small_spec.parent / "r.parquet"
    outcome = fuzzing.call(["campaign", str(small_spec), "--inline", "--no-figures", "--output", str(out), *args])
    assert outcome.crash is None and outcome.err.count("\n") == 1, outcome.err
    assert not out.exists()                           # refused before anything was built
    return outcome


def test_more_trials_than_the_bound_are_one_line_before_any_is_built(small_spec):
    outcome = campaign(small_spec, "--trials", "10", "--max-trials", "5")
    assert outcome.code == 2 and outcome.err == (
        f"rtctl campaign: error: {small_spec}: expected at most 5 trials (max_trials, --max-trials), found 20 "
        "(10 draws x 2 grid points x 1 controllers)\n")
    small_spec.write_text(SMALL + "max_trials: 4\n")
    assert "expected at most 4 trials" in campaign(small_spec).err


def test_the_default_bound_is_100000_trials(small_spec):
    with pytest.raises(ConfigError, match=r"expected at most 100000 trials \(max_trials, --max-trials\), "
                                          r"found 100002 \(50001 draws x 2 grid points x 1 controllers\)"):
        expand(load_campaign(str(small_spec)), 50_001)


def test_a_memory_estimate_past_the_bound_is_one_line_before_the_start(small_spec, monkeypatch):
    outcome = campaign(small_spec, "--max-memory", "1 KiB")
    assert outcome.code == 2 and "expected a campaign of at most 0 MiB (max_memory, --max-memory), found an " \
                                 "estimate of" in outcome.err and "6 rows of" in outcome.err
    monkeypatch.setattr(size, "machine_memory", lambda: 2.0 ** 20)      # a machine of 1 MiB: the default bound
    outcome = campaign(small_spec, "--trials", "2000")
    assert outcome.code == 2 and "at most 0 MiB (50% of this machine's memory; set max_memory or --max-memory)" \
        in outcome.err and "4000 rows of" in outcome.err


def test_a_spec_with_too_many_disturbances_is_refused_at_its_key(small_spec):
    items = "".join(f"  - {{kind: step, target: voltage, start: {i} ms, amplitude: 0 V}}\n" for i in range(1001))
    small_spec.write_text(SMALL + "disturbances:\n" + items)
    outcome = campaign(small_spec)
    assert outcome.code == 2 and f"{small_spec}:9: disturbances: expected at most 1000 items, found <1001 items>" \
        in outcome.err


def test_trials_are_built_as_they_run_and_rows_stream(small_spec, monkeypatch, tmp_path):
    events = []
    built = trials_module.Trial

    def trial(*args):
        events.append(("built", args[0]))
        return built(*args)

    monkeypatch.setattr(trials_module, "Trial", trial)
    loaded = load_campaign(str(small_spec))
    stream = expand(loaded)
    out = str(tmp_path / "r.parquet")
    outcome = run_campaign(loaded, stream, out, Engine(inline=True),
                           lambda done, total, failed: events.append(("row", done)))
    assert outcome.ran == 6 and len(read_results(out)) == 6
    assert events.index(("row", 1)) < events.index(("built", 5))     # the first row before the last trial exists
    assert [stream[i].id for i in range(6)] == [t.id for t in stream] == [r["id"] for r in read_results(out)
                                                                           .sort_by("index").to_pylist()]


def test_the_worker_processes_take_a_stream_a_few_items_ahead(pool_engine):
    taken = []

    def items():
        for i in range(200):
            taken.append(i)
            yield -i

    results = pool_engine.completed(abs, items())
    index, ok, value = next(results)
    ahead = len(taken)
    assert ok and value == index and ahead < 200            # the first result came back before the stream ended
    rest = sorted(v for _, ok, v in results if ok)
    assert len(rest) == 199 and sorted(rest + [value]) == list(range(200))


def test_a_worker_holds_no_finished_trials_run(small_spec):
    from rtctl.campaign.runner import run_trial
    from rtctl.scan.executor import Executor

    # executors other tests of this session left alive are not this worker's: count only the trials' own
    before = {id(o) for o in gc.get_objects() if isinstance(o, Executor)}
    gc.disable()        # the collector's own schedule aside: what is left is what a long campaign accumulates
    try:
        rows = [run_trial(t) for t in expand(load_campaign(str(small_spec)))[:3]]
        alive = sum(isinstance(o, Executor) and id(o) not in before for o in gc.get_objects())
    finally:
        gc.enable()
    assert [r["status"] for r in rows] == ["ok"] * 3 and alive == 0
