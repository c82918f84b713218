"""The engines: worker processes on this machine and a real two-worker Dask cluster give the inline results
bit for bit; a killed worker's trials are rerun elsewhere; results resume and read back with pandas."""

import os
import signal
import struct

import pandas
import pytest

from rtctl.campaign.engine import Engine
from rtctl.campaign.execute import run_campaign
from rtctl.campaign.loopback import loopback_cluster
from rtctl.campaign.results import read_results
from rtctl.campaign.spec import load_campaign
from rtctl.campaign.trials import expand

from .conftest import deterministic


@pytest.fixture(scope="module")
def inline_rows(tmp_path_factory):
    """The reference: every trial of the spec run one after the other in this process."""
    from .conftest import QUANSER

    path = tmp_path_factory.mktemp("inline") / "quanser.yaml"
    path.write_text(QUANSER)
    campaign = load_campaign(str(path))
    out = str(path.parent / "inline.parquet")
    run_campaign(campaign, expand(campaign), out, Engine(inline=True))
    return deterministic(read_results(out).to_pylist())


def exact(row):
    """The row with every float as its 8 bytes (NaN compared exactly)."""
    return {k: struct.pack("<d", v) if isinstance(v, float) else v for k, v in row.items()}


def run(spec, out, engine, trials=None):
    campaign = load_campaign(spec)
    outcome = run_campaign(campaign, expand(campaign, trials), out, engine)
    return outcome, deterministic(read_results(out).to_pylist())


def test_worker_processes_match_inline_and_resume(quanser_spec, tmp_path, pool_engine, inline_rows):
    out = str(tmp_path / "r.parquet")
    first, _ = run(quanser_spec, out, pool_engine, trials=1)
    assert (first.total, first.ran, first.skipped, first.failed) == (4, 4, 0, 0)
    second, rows = run(quanser_spec, out, pool_engine)          # a rerun skips the finished trials
    assert (second.total, second.ran, second.skipped) == (8, 4, 4)
    assert rows == inline_rows
    # the outcome's rows (the summary's) are the results' rows, the ones found and the ones run, value for value
    assert deterministic(first.rows) == rows[:4] and deterministic(second.rows) == rows
    assert [r["index"] for r in second.rows] == list(range(8))
    found = {r["id"]: r for r in read_results(out).to_pylist()}
    assert [exact(r) for r in second.rows] == [exact(found[r["id"]]) for r in second.rows]     # timings too
    frame = pandas.read_parquet(out)
    assert len(frame) == 8 and set(frame["controller"]) == {"lqr", "fo-lqr"}
    assert frame["status"].eq("ok").all() and "plant.pendulum_mass" in frame and "kbm.msv" in frame
    workers = set(frame["worker"])
    assert len(workers) == 2, workers                      # both worker processes ran trials


@pytest.fixture
def dask_cluster(tmp_path):
    """``dask scheduler`` and two ``dask worker`` processes on 127.0.0.1, stopped after the test."""
    with open(tmp_path / "cluster.log", "w") as log, loopback_cluster(2, log) as address:
        yield address


@pytest.fixture(params=["processes", "dask"])
def killable_engine(request, pool_engine):
    """Each engine whose worker a test may kill: the worker processes here, a cluster of its own."""
    if request.param == "processes":
        yield pool_engine
        return
    with Engine(scheduler=request.getfixturevalue("dask_cluster")) as engine:
        yield engine


def test_a_killed_worker_has_its_trials_rerun_elsewhere(quanser_spec, tmp_path, killable_engine, inline_rows):
    campaign = load_campaign(quanser_spec)
    trials = expand(campaign)
    out = str(tmp_path / "killed.parquet")
    pids = killable_engine.worker_pids()
    victim = next(iter(pids.values()))
    killed = []

    def progress(done, total, failed):
        if not killed:
            os.kill(victim, signal.SIGKILL)
            killed.append(victim)

    outcome = run_campaign(campaign, trials, out, killable_engine, progress)
    assert killed and outcome.ran == 8 and outcome.failed == 0
    rows = deterministic(read_results(out).to_pylist())
    assert rows == inline_rows
    assert victim not in killable_engine.worker_pids().values()     # it did die (a fresh worker, or none, is there)


def test_two_worker_cluster_matches_inline(quanser_spec, tmp_path, dask_engine, inline_rows):
    assert dask_engine.parallelism == 2
    _, rows = run(quanser_spec, str(tmp_path / "cluster.parquet"), dask_engine)
    assert rows == inline_rows


def test_tuning_rounds_on_the_worker_processes_match_inline(pool_engine):
    from rtctl.machines.quanser_rip import tuning

    start = dict(tuning.SEED_START)
    args = dict(max_trials=3, seed=2, workers=2, duration=0.5)
    inline = tuning.tune("quanser-rip", "lqr", "lqr", start, **args)
    remote = tuning.tune("quanser-rip", "lqr", "lqr", start, engine=pool_engine, **args)
    assert remote.history == inline.history and remote.best == inline.best


def test_worker_processes_need_no_dask_and_a_scheduler_says_what_to_install(monkeypatch):
    """The Pi's lean install has no Dask: `rtctl sim`, `rtctl tune` and `--workers` run on worker processes all
    the same; only `--scheduler` names the extra."""
    import sys

    from rtctl.errors import ConfigError

    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    with Engine(workers=2, lazy=True) as engine:
        assert sorted(value for _, ok, value in engine.completed(abs, [-1, -2, -3]) if ok) == [1, 2, 3]
        ran = {value for _, ok, value in engine.completed(pid_of, range(4)) if ok}
        assert not engine.inline and engine.client is None and os.getpid() not in ran
        assert ran <= set(engine.worker_pids().values())
    with pytest.raises(ConfigError, match=r"--scheduler needs Dask: pip install 'rtctl\[campaign\]'"):
        Engine(scheduler="tcp://127.0.0.1:1").start()


def pid_of(item: int) -> int:
    """The process id of the worker that ran this item (``item``: unused)."""
    return os.getpid()


def kill_own_process(item: int) -> int:
    """Kill the worker process that runs item 0; return the others."""
    if item == 0:
        os.kill(os.getpid(), signal.SIGKILL)
    return item


def test_an_item_that_kills_every_worker_comes_back_failed_and_the_others_run(pool_engine):
    from rtctl.campaign.engine import reason
    from rtctl.campaign.pool import ALLOWED_FAILURES

    before = set(pool_engine.worker_pids().values())
    results = {index: (ok, value) for index, ok, value in pool_engine.completed(kill_own_process, range(6))}
    ok, value = results.pop(0)
    assert not ok and reason(value).startswith("KilledWorker: the trial's worker process died every time")
    assert f"died {ALLOWED_FAILURES + 1} times" in str(value)
    assert results == {i: (True, i) for i in range(1, 6)}
    after = set(pool_engine.worker_pids().values())
    assert len(after) == 2 and after != before                  # the killed worker was replaced


def entry_point_reads(item: int) -> int:
    """How many times the worker that runs this item reads the installed entry points to find a plant."""
    from rtctl import plugins
    from rtctl.plugins import entry_points

    reads = []
    original = entry_points.read
    entry_points.read = lambda groups: reads.append(groups) or original(groups)
    try:
        plugins.available("plant")
    finally:
        entry_points.read = original
    return len(reads)


def test_fresh_workers_start_with_the_plugin_registry_read():
    """The owner of the workers reads the registry once before it forks them, as a forked Pool's parent has (before
    the fork server did; before that, every worker read the installed distributions' metadata again at its first
    trial: 0.18 s of CPU, the on-disk cache never matched)."""
    with Engine(workers=2) as engine:
        reads = [value for _, ok, value in engine.completed(entry_point_reads, range(4)) if ok]
        assert len(set(engine.worker_pids().values())) == 2
    assert reads == [0, 0, 0, 0]     # before: one read in each worker, at its first item


def mark_started(item: tuple[str, int]) -> int:
    """Leave a file named after the item in the folder ``item[0]``, then return the item's number."""
    folder, number = item
    open(os.path.join(folder, str(number)), "w").close()
    return number


def test_workers_run_on_while_the_caller_is_busy_with_a_result(pool_engine, tmp_path):
    """Each worker holds its next item: while the caller still handles the first result (writing results, say),
    both workers go on to further items, without waiting for the caller to ask for more."""
    import time

    stream = pool_engine.completed(mark_started, [(str(tmp_path), i) for i in range(8)])
    next(stream)                                     # and hold on to it: the caller is busy
    deadline = time.monotonic() + 30.0
    while len(os.listdir(tmp_path)) < 5 and time.monotonic() < deadline:
        time.sleep(0.05)
    started = len(os.listdir(tmp_path))
    stream.close()
    assert started >= 5      # before: 3 (the first two and the one handed back with the first result)


def test_items_left_behind_by_an_abandoned_stream_do_not_reach_the_next_one(pool_engine):
    import time

    first = pool_engine.completed(time.sleep, [0.0, 0.5, 0.5, 0.5])
    next(first)
    first.close()                                    # as run_trials does when an item fails
    assert sorted(value for _, ok, value in pool_engine.completed(abs, [-7, -8, -9]) if ok) == [7, 8, 9]


def test_results_arrive_on_the_engines_own_client_while_a_newer_clients_loop_is_busy(dask_engine):
    """Another client opened after the engine's (the process's default one, as in a notebook) has its event
    loop held busy: the engine's results must still come, through its own client's loop.  (Waiting on the
    default client's loop, they came only when that loop was free again: seconds late in the benchmark.)"""
    import threading

    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=0, processes=False, dashboard_address=None) as other_cluster, \
            Client(other_cluster) as other:
        held, freed = threading.Event(), threading.Event()

        def hold() -> None:       # runs on the other client's loop and keeps it until the results are in
            held.set()
            done.wait(30.0)
            freed.set()

        done = threading.Event()
        other.loop.add_callback(hold)
        assert held.wait(10.0)
        results = sorted(value for _, ok, value in dask_engine.completed(abs, [-1, -2, -3]) if ok)
        came_while_held = not freed.is_set()
        done.set()
    assert results == [1, 2, 3]
    assert came_while_held


OWNER = """
import sys, time
from rtctl.campaign.pool import ProcessPool
pool = ProcessPool(2)
pool.start()
print(*pool.pids().values(), flush=True)
time.sleep(600)
"""


def gone(pid: int) -> bool:
    """The process has exited (no such process, or a zombie nobody reaped yet)."""
    try:
        with open(f"/proc/{pid}/stat") as handle:
            return handle.read().rsplit(")", 1)[1].split()[0] == "Z"
    except FileNotFoundError:
        return True


def test_workers_exit_when_the_process_that_forked_them_is_killed():
    """Forked from their owner, each worker closes its inherited copies of the owner's pipe ends, so its pipe
    closes when the owner dies, SIGKILL included: without that it waited on the pipe for ever."""
    import subprocess
    import sys
    import time

    owner = subprocess.Popen([sys.executable, "-c", OWNER], stdout=subprocess.PIPE, text=True)
    try:
        workers = [int(pid) for pid in owner.stdout.readline().split()]
        assert len(workers) == 2 and all(owner.pid != pid for pid in workers)
    finally:
        owner.kill()
        owner.wait()
    deadline = time.monotonic() + 30.0
    while not all(gone(pid) for pid in workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert all(gone(pid) for pid in workers)
