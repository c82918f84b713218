"""Campaign wall time as a user sees it, side by side in one run: rtctl's engines against ``multiprocessing.Pool``.

The same trials (quanser-rip LQR, ``--duration`` s each, pendulum mass ±20 %,
initial tilt ±3°, noise, link jitter) run, each variant a fresh interpreter
timed from its start to its exit (imports, the spec, the engine's start, every
trial, the engine's close; the commands also write the Parquet results and
print the summary, with ``--no-figures``):

1. ``rtctl campaign SPEC --inline``: the single-process loop (the speed-ups' baseline);
2. ``pool``: ``multiprocessing.Pool(workers).map(run_trial, trials)`` over the
   same expanded trials, default start method (fork here), rows kept in memory
   only (pickled to a file for the check): the goal's baseline;
   ``pool-parquet``: the same, then the rows written as the campaign's results
   (one Parquet part, with ``rtctl.campaign.results.ResultsWriter``): the
   results the command writes, without its progress bar and summary;
3. ``rtctl campaign SPEC --workers W``: the engine's worker processes;
4. ``rtctl campaign SPEC --scheduler ADDR``: a ``dask scheduler`` + two
   ``dask worker`` processes on 127.0.0.1, started once before the rounds
   (their start-up reported apart);
5. with ``--baseline-tree DIR``: ``rtctl campaign SPEC --workers W`` run from
   another source tree (``git archive main | tar -x -C DIR`` and its
   ``rtctl.egg-info``: before the worker processes, a Dask LocalCluster).

Every variant runs once on a one-trial campaign before the rounds (byte code
written, each search path's entry-point cache filled, as after an install;
``PYTHONDONTWRITEBYTECODE`` is dropped, as in ``bench_startup``).  Rounds run
every variant once, in an order that puts each variant right after each
other one equally often (:func:`balanced_orders`), so that load from other
jobs, and what one variant leaves behind on the host for the next, falls on
all alike; the median of the rounds is compared.  Every variant's
rows must be those of the inline run (timings aside), in every round.  Also
reported: the simulated work per trial in each (``sim_s``: how fast a trial
runs in that engine's workers), the CPU time of each variant's process tree
(the command and the worker processes it forked: what the machine's cores
gave it, less moved by other jobs than its wall time), the machine's own
ceiling (the speed-up of bare processes over one on a pure-Python loop,
before and after the rounds) and the cold set-up a worker pays once.

    .venv/bin/python -m benchmarks.bench_campaign [--trials 16] [--duration 10] [--rounds 3] [--workers 2]
        [--baseline-tree DIR]
    .venv/bin/python -m benchmarks.bench_campaign --worker-threads [--trials 6] [--rounds 2]

``--worker-threads`` measures instead why a trial runs slower in a Dask worker
(:func:`beside_the_trial`).
"""

from __future__ import annotations

import argparse
import math
import os
import pickle
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

from benchmarks.bench_startup import seconds_to_exit

SPEC = """\
name: bench
profile: quanser-rip
controllers: [lqr]
duration: {duration} s
trials: {trials}
seed: 0
parameters:
  plant.pendulum_mass: {{uniform: [80 %, 120 %], relative: true}}
  initial.pendulum_angle: {{uniform: [-3 deg, 3 deg]}}
  noise.pendulum_angle: {{value: 0.05 deg}}
  link.jitter: {{value: 0.1 ms}}
"""
TIMING = ("worker", "setup_s", "sim_s", "wall_s")


def clean(rows):
    """Rows without their timings, NaN as None, in trial order (== compares them bit for bit)."""
    def value(v):
        return None if isinstance(v, float) and math.isnan(v) else v
    return sorted(({k: value(v) for k, v in r.items() if k not in TIMING} for r in rows), key=lambda r: r["index"])


def matches(reference: list[dict], rows: list[dict]) -> bool:
    """``rows`` (cleaned) are the reference's, on their own columns (the Pool's rows lack the empty Parquet ones)."""
    return len(rows) == len(reference) and all({k: ref.get(k) for k in row} == row for ref, row in zip(reference, rows))


def pool_run(spec: str, workers: int, rows_file: str) -> None:
    """The baseline, in its own interpreter: ``multiprocessing.Pool(workers).map(run_trial, trials)``.

    ``rows_file`` ``*.pickle``: the rows pickled; ``*.parquet``: written as the campaign's results (one part).
    """
    import multiprocessing

    from rtctl.campaign.runner import run_trial
    from rtctl.campaign.spec import load_campaign
    from rtctl.campaign.trials import expand

    campaign = load_campaign(spec)
    trials = list(expand(campaign))
    with multiprocessing.Pool(workers) as pool:
        rows = pool.map(run_trial, trials)
    if rows_file.endswith(".parquet"):
        from rtctl.campaign.execute import columns_of
        from rtctl.campaign.results import ResultsWriter

        writer = ResultsWriter(rows_file, columns_of(campaign), flush_rows=len(rows), flush_seconds=math.inf)
        for row in rows:
            writer.add(row)
        writer.close()
        return
    with open(rows_file, "wb") as handle:
        pickle.dump(rows, handle)


def read_rows(path: str) -> list[dict]:
    if path.endswith(".pickle"):
        with open(path, "rb") as handle:
            return pickle.load(handle)
    from rtctl.campaign.results import read_results

    return read_results(path).to_pylist()


def tree_cpu() -> float:
    """CPU s (user + system) of this process's children that have ended, theirs included (a command and the worker
    processes it reaped; not a Dask cluster's workers, which are not its children)."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def cpu_of(trial) -> tuple[float, float]:
    """(CPU s of the thread that ran ``run_trial(trial)``, CPU s of its whole process meanwhile)."""
    from rtctl.campaign.runner import run_trial

    process, thread = time.process_time(), time.thread_time()
    run_trial(trial)
    return time.thread_time() - thread, time.process_time() - process


def beside_the_trial(spec: str, trials: int, rounds: int) -> dict[str, list[tuple[float, float]]]:
    """Why a trial is slower in a Dask worker: the CPU its process spends on other threads while it runs.

    One worker at a time (no two engines compete), ``trials`` per round after a
    warm-up trial, rounds in rotating order: this engine's worker process, a Dask
    LocalCluster worker (what ``--workers`` was before), and the same with Dask's
    statistical profiler off (``distributed.worker.profile.enabled``).  CPU
    time, unlike wall time, is barely moved by other jobs on the machine.
    """
    import logging

    import dask
    from distributed import Client, LocalCluster

    from rtctl.campaign.pool import ProcessPool
    from rtctl.campaign.spec import load_campaign
    from rtctl.campaign.trials import expand

    items = list(expand(load_campaign(spec), trials + 1))

    def pool() -> list:
        engine = ProcessPool(1)
        engine.start()
        try:
            return [v for _, _, v in engine.completed(cpu_of, items)][1:]
        finally:
            engine.close()

    def dask_worker(profile: bool) -> list:
        with dask.config.set({"distributed.worker.profile.enabled": profile}), \
                LocalCluster(n_workers=1, threads_per_worker=1, host="127.0.0.1", dashboard_address=None,
                             silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
            return [client.submit(cpu_of, t, pure=False).result() for t in items][1:]

    runs = {"worker process (--workers)": pool, "Dask worker (before)": lambda: dask_worker(True),
            "Dask worker, profiler off": lambda: dask_worker(False)}
    out: dict[str, list[tuple[float, float]]] = {name: [] for name in runs}
    for r in range(rounds):
        for name in list(runs)[r % 3:] + list(runs)[:r % 3]:
            out[name] += runs[name]()
    return out


def _spin(n: int) -> float:
    t0 = time.perf_counter()
    x = 0
    for i in range(n):
        x += i * i
    return time.perf_counter() - t0


def ceiling(cores: int, n: int = 10_000_000) -> float:
    """What this machine gives right now: speed-up of ``cores`` bare processes over one on a pure-Python loop."""
    import multiprocessing

    one = _spin(n)
    with multiprocessing.get_context("spawn").Pool(cores) as pool:
        t0 = time.perf_counter()
        pool.map(_spin, [n] * cores)
        parallel = time.perf_counter() - t0
    return cores * one / parallel


def cold_setup() -> float:
    """Seconds a fresh process needs for imports, the profile and the LQR design (what a worker pays once)."""
    code = ("import time; t = time.perf_counter(); from rtctl.profile.loader import load_profile; "
            "from rtctl.scan.runtime import build_program; p = load_profile('quanser-rip'); build_program(p, 'lqr'); "
            "print(time.perf_counter() - t)")
    return float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout)


def balanced_orders(names: list[str], rounds: int) -> list[list[str]]:
    """The order of the variants in each round: a Williams design, each variant after each other one equally often.

    Rotating one list (round r starts with variant r) keeps every variant behind the same one in every round, so
    whatever a run leaves behind on the host (a busy or an idle second core for the next seconds) always lands on
    the same successor: measured so, two variants running the same workers (``pool`` and ``pool-parquet``, the
    second only writing the rows at the end) differed by 12 % per trial.  Williams' Latin square (n rows for an
    even count n, 2n for an odd one: each row and its reverse) puts every variant right after every other one
    once per cycle of rows; the rounds go through the rows in turn.
    """
    n = len(names)
    first = [0]
    for k in range(1, n):
        first.append((k + 1) // 2 if k % 2 else n - k // 2)
    rows = [[(x + i) % n for x in first] for i in range(n)]
    if n % 2:
        rows += [row[::-1] for row in rows]
    return [[names[x] for x in rows[r % len(rows)]] for r in range(rounds)]


def variants(spec: str, work: str, workers: int, scheduler: str, tree: str | None):
    """name -> (label, argv for round r, environment, results path for round r)."""
    env = dict(os.environ)
    env.pop("PYTHONDONTWRITEBYTECODE", None)    # byte code as an install has it (the warm-up run writes it)
    command = [sys.executable, "-m", "rtctl", "campaign", spec, "--no-figures", "--output"]
    out = {name: (lambda r, name=name: os.path.join(work, f"{name}-{r}.parquet"))
           for name in ("inline", "pool-parquet", "workers", "dask", "tree")}
    pool = [sys.executable, "-m", "benchmarks.bench_campaign", "--pool-run", spec, "--workers", str(workers), "--rows"]
    table = {
        "inline": ("rtctl campaign --inline (1 process)", lambda r: [*command, out["inline"](r), "--inline"], env,
                   out["inline"]),
        "pool": (f"multiprocessing.Pool({workers}).map", lambda r: [*pool, os.path.join(work, f"pool-{r}.pickle")],
                 env, lambda r: os.path.join(work, f"pool-{r}.pickle")),
        "pool-parquet": (f"Pool({workers}).map + Parquet results", lambda r: [*pool, out["pool-parquet"](r)], env,
                         out["pool-parquet"]),
        "workers": (f"rtctl campaign --workers {workers}", lambda r: [*command, out["workers"](r), "--workers",
                                                                     str(workers)], env, out["workers"]),
        "dask": ("rtctl campaign --scheduler (2 dask workers)", lambda r: [*command, out["dask"](r), "--scheduler",
                                                                           scheduler], env, out["dask"]),
    }
    if tree:
        tree_env = dict(env, PYTHONPATH=tree, RTCTL_PROFILES=os.path.join(tree, "firmware_profiles"))
        table["tree"] = (f"baseline tree, --workers {workers}", lambda r: [*command, out["tree"](r), "--workers",
                                                                          str(workers)], tree_env, out["tree"])
    return table


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=16)
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--rounds", type=int, default=3, help="each variant runs every trial this many times")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--baseline-tree", metavar="DIR", help="another source tree whose --workers run is timed too")
    parser.add_argument("--worker-threads", action="store_true", help="only measure the CPU a worker process "
                        "spends beside its trial, here and in a Dask worker (why trials run slower there)")
    parser.add_argument("--pool-run", metavar="SPEC", help=argparse.SUPPRESS)
    parser.add_argument("--rows", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.pool_run:
        pool_run(args.pool_run, args.workers, args.rows)
        return 0

    from rtctl.campaign.loopback import loopback_cluster

    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    work = tempfile.mkdtemp(prefix="bench-campaign-")
    try:
        spec = os.path.join(work, "bench.yaml")
        with open(spec, "w") as handle:
            handle.write(SPEC.format(duration=args.duration, trials=args.trials))
        warm = os.path.join(work, "warm.yaml")
        with open(warm, "w") as handle:
            handle.write(SPEC.format(duration=0.5, trials=1))
        if args.worker_threads:
            for name, cpu in beside_the_trial(spec, args.trials, args.rounds).items():
                thread = statistics.median(a for a, _ in cpu)
                beside = statistics.median(b - a for a, b in cpu)
                print(f"{name:<28} trial thread {thread:.3f} s CPU; the process's other threads meanwhile "
                      f"{1e3 * beside:.1f} ms ({100 * beside / thread:.1f} %), median of {len(cpu)} trials")
            return 0
        cores = os.cpu_count() or 1
        load = os.getloadavg()
        setup = cold_setup()
        ceilings = [ceiling(cores)]
        log = open(os.path.join(work, "cluster.log"), "w")
        t0 = time.perf_counter()
        with loopback_cluster(2, log) as scheduler:
            start_dask = time.perf_counter() - t0
            for _, argv, env, _ in variants(warm, work, args.workers, scheduler, args.baseline_tree).values():
                seconds_to_exit(argv("warm"), here, env, "bench_campaign")       # byte code, entry-point caches
            table = variants(spec, work, args.workers, scheduler, args.baseline_tree)
            names = list(table)
            walls = {name: [] for name in names}
            cpus = {name: [] for name in names}
            sims = {name: [] for name in names}
            same = {name: True for name in names}
            for r, order in enumerate(balanced_orders(names, args.rounds)):
                for name in order:
                    _, argv, env, path = table[name]
                    before = tree_cpu()
                    walls[name].append(seconds_to_exit(argv(r), here, env, "bench_campaign"))
                    cpus[name].append(tree_cpu() - before)
                    rows = read_rows(path(r))
                    sims[name].append(sum(row["sim_s"] for row in rows))
                reference = clean(read_rows(table["inline"][3](r)))
                for name in names:
                    rows = clean(read_rows(table[name][3](r)))
                    same[name] &= matches(reference, rows)
        log.close()
        ceilings.append(ceiling(cores))
        end_load = os.getloadavg()
    finally:
        shutil.rmtree(work, ignore_errors=True)

    n = args.trials
    wall = {name: statistics.median(walls[name]) for name in names}
    print(f"campaign benchmark: {n} trials of {args.duration:g} s (quanser-rip LQR, 1 kHz), {args.workers} workers, "
          f"{cores} cores, {args.rounds} rounds, each variant after each other equally often, each variant a fresh "
          f"interpreter timed to its exit; load average {load[0]:.1f} at start, {end_load[0]:.1f} at end (other "
          f"jobs share the machine)")
    print(f"cold set-up of one process (imports, profile, LQR design): {setup:.2f} s, paid once per worker")
    print(f"what the machine gives now: {cores} bare processes on a pure-Python loop run "
          f"{ceilings[0]:.2f}x / {ceilings[1]:.2f}x faster than one (before / after); that is the ceiling "
          f"of any engine here")
    print(f"{'variant (median of rounds)':<46}{'wall s':>8}{'vs inline':>11}{'pool/this':>11}{'pool+pq/this':>14}"
          f"{'sim s/trial':>13}{'CPU s':>8}   all rounds, wall s")
    for name in names:
        label = table[name][0]
        print(f"{label:<46}{wall[name]:>8.2f}{wall['inline'] / wall[name]:>10.2f}x{wall['pool'] / wall[name]:>10.2f}x"
              f"{wall['pool-parquet'] / wall[name]:>13.2f}x{statistics.median(sims[name]) / n:>13.3f}"
              f"{statistics.median(cpus[name]):>8.2f}   " + " ".join(f"{w:.2f}" for w in walls[name]))
    for name in ("workers", "tree"):
        if name in walls:
            paired = sorted(p / w for p, w in zip(walls["pool"], walls[name]))
            print(f"Pool({args.workers}).map / {table[name][0]}, round by round (the two in the same round): "
                  f"{statistics.median(paired):.2f}x median, {paired[0]:.2f}-{paired[-1]:.2f}x")
    print("CPU s: the process tree's (the command and its worker processes), median of rounds; the Dask variant's "
          "counts its command only, the cluster's workers are not its children")
    print(f"the two-worker Dask cluster's own start-up (before the rounds, not in its wall times): {start_dask:.1f} s")
    print("rows identical to the inline run in every round: " + ", ".join(f"{name} {same[name]}" for name in names))
    return 0 if all(same.values()) else 1


if __name__ == "__main__":
    raise SystemExit(main())
