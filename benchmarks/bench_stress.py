"""Everything on against everything off: quanser-rip at 1 kHz in real time beside CPU hogs (issue 23).

Each round is one real ``rtctl run --profile quanser-rip --duration S`` (the
profile's real-time set-up and its own watchdog: 70 ms hard limit, 20
consecutive overruns) on the simulated plant, driven through the CLI only, so
it runs unchanged on any tree:

``off``  ``--no-hmi --no-status``: the scan alone;
``on``   ``--log`` (CSV), the status line (stderr is a pipe: one line per
         second), the HMI with a Modbus TCP client reading its input registers
         at 10 Hz from this process, ``--web`` with 3 pages open in one headless
         Chromium (started before the run: its start-up is the heaviest load).

Each mode runs beside 2 and 4 CPU hogs (``python -c 'while 1: pass'``, normal
priority, started before the run), the cells alternating within each round
(off/on x 2/4 hogs) so drift of the shared machine spreads over all of them.
Reported per round and per cell: wake-up p99, p99.9 and max (µs, from
``--stats-json``), overruns split into the runtime's own and host stalls, missed
slots, watchdog faults, and the host's steal time during the round (ms over all
CPUs, /proc/stat).  A cell's p99 and p99.9 are given two ways: the worst of its
rounds, and pooled, the percentile of all its rounds' cycles together (their
``latency_bins`` merged with :meth:`rtctl.scan.stats.Histogram.pooled`:
5 x 20 000 cycles, so the p99.9 is the 100th latest wake-up of 100 000, not one
run's 20th).  The max is the same either way.  Then per hog count: on / off of
both p99.9 figures and of the max, against the issue's goal (no fault with
everything on, p99.9 and max at most off + 10 %), judged on the pooled p99.9;
and the A/A check that says how far either estimator moves by chance: each mode's
rounds split in two (odd and even rounds), one half's figure over the other's.
Because a p99.9 here sits at the knee of the distribution (most wake-ups are
0.1 µs late, a few in 1 000 are ~100 µs late: the host's), it jumps between
the two as the share of late cycles crosses 0.1 %; so each cell also counts
the cycles that woke more than 50 and 500 µs late, of all its rounds' cycles.
``--json FILE`` keeps every round's figures and bins.

Everything it starts (hogs, the run, Chromium) runs in a process group of its
own and is killed when the round ends, on Ctrl-C and on SIGTERM. Loopback only.

    python -m benchmarks.bench_stress [--seconds 20] [--rounds 5] [--hogs 2 4] [--pages 3] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from contextlib import ExitStack, closing, contextmanager
from pathlib import Path

from rtctl.scan.stats import Histogram, StealMeter
from tests.web.browser import browser_missing, free_port, remove, start_browser, wait_until_served

MODES = ("off", "on")
#: the goal: everything on at most this factor of everything off (p99.9 and max)
GOAL = 1.10
#: wake-up latencies (µs) whose exceedances are counted per cell: the tail as counts, which a p99.9 at the knee
#: of a distribution that is 0.1 µs for 99.9 % of the cycles and ~100 µs for the rest cannot show
LATE_US = (50, 500)
HOG = "while 1: pass"
POLL_S = 0.1


def _group(command: list[str], **options) -> subprocess.Popen:
    """``command`` in a process group of its own (ended with :func:`_end_group`)."""
    return subprocess.Popen(command, start_new_session=True, stdin=subprocess.DEVNULL, **options)


def _end_group(process: subprocess.Popen, grace: float = 10.0) -> None:
    """SIGTERM to the process's group, SIGKILL after ``grace`` s; reaps it."""
    for signum in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(process.pid, signum)
        except ProcessLookupError:
            break
        try:
            process.wait(grace)
            break
        except subprocess.TimeoutExpired:
            continue
    try:                                  # a grandchild may outlive the leader: the group goes too
        os.killpg(process.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass


@contextmanager
def hogs(count: int):
    """``count`` CPU hogs at normal priority for the block."""
    started = [_group([sys.executable, "-c", HOG], stdout=subprocess.DEVNULL) for _ in range(count)]
    try:
        yield started
    finally:
        for hog in started:
            _end_group(hog, grace=2.0)


@contextmanager
def browser(pages: int):
    """A headless Chromium (its own process group) to open ``pages`` windows in; None for 0 pages."""
    if not pages:
        yield None
        return
    user_data = Path(tempfile.mkdtemp(prefix="rtctl-stress-chromium-"))
    driver = start_browser(user_data, new_session=True)
    try:
        yield driver
    finally:
        try:
            driver.quit()
        finally:
            _end_group(driver.service.process, grace=5.0)
            remove(user_data)


class ModbusPoller:
    """A Modbus TCP client on loopback reading ``count`` input registers every ``POLL_S`` s (a thread).

    ``failed`` counts the reads that failed while the server still answered later ones.
    """

    def __init__(self, port: int, count: int) -> None:
        from pyModbusTCP.client import ModbusClient

        self.client = ModbusClient(host="127.0.0.1", port=port, timeout=1.0, auto_open=True)
        self.count = count
        self.reads = self.failed = 0
        self.error = ""
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="bench-modbus", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        trailing = 0        # failures not followed by a read: the server closing as the run ends
        while not self._stop.wait(POLL_S):
            if self.client.read_input_registers(0, self.count) is None:
                trailing += 1
                self.error = self.client.last_error_as_txt
            else:
                self.reads += 1
                self.failed += trailing
                trailing = 0

    def stop(self) -> None:
        """End the polling (idempotent)."""
        self._stop.set()
        self._thread.join(5.0)
        self.client.close()


def _wait_for_line(path: Path, prefix: str, process: subprocess.Popen, timeout: float = 90.0) -> str:
    """The first line of ``path`` starting with ``prefix``; AssertionError when the run ends first."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for line in path.read_text(encoding="utf-8", errors="replace").splitlines():
            if line.startswith(prefix):
                return line
        if process.poll() is not None:
            raise AssertionError(f"rtctl run ended with exit code {process.returncode} before printing {prefix!r}")
        time.sleep(0.1)
    raise AssertionError(f"rtctl run did not print {prefix!r} within {timeout:g} s")


def _open_pages(driver, url: str, pages: int, process: subprocess.Popen, hold: float) -> list[str]:
    """Open ``pages`` windows on the dashboard; ``hold`` s after it served, the updates per second each shows.

    A run that ends early (a watchdog fault) leaves fewer: the figures say so, the round goes on.
    """
    from selenium.common.exceptions import WebDriverException

    wait_until_served(url + "api/session", process)
    deadline = time.monotonic() + hold
    try:
        # all load together, none waited for: a page load takes seconds on a loaded host
        driver.execute_script("window.location.href = arguments[0];", url)
        for _ in range(pages - 1):
            driver.execute_script("window.open(arguments[0], '_blank', 'popup');", url)
        while time.monotonic() < deadline and process.poll() is None:
            time.sleep(0.2)
        rates = []
        for handle in driver.window_handles:
            driver.switch_to.window(handle)
            rates.append(driver.execute_script(
                "const e = document.getElementById('rate'); return e ? e.innerText : 'not loaded';"))
        return rates
    except WebDriverException as exc:
        if process.poll() is None:
            raise
        return [f"run ended: {exc.msg.splitlines()[0]}"]


def one_round(mode: str, hog_count: int, seconds: float, workdir: Path, pages: int = 3, probe: bool = False) -> dict:
    """One ``rtctl run`` of ``mode`` beside ``hog_count`` hogs (``pages`` Chromium windows when on); its figures.

    ``probe``: :mod:`benchmarks.probe_stalls` watches the run; its stall lines are the result's ``stalls``.
    """
    tag = f"{mode}-{hog_count}"
    stats_path, out_path = workdir / f"stats-{tag}.json", workdir / f"run-{tag}.out"
    override = workdir / "override.yaml"
    override.write_text("hmi: {port: 0}\n", encoding="utf-8")   # beside other runs of the profile's port 5021
    command = [sys.executable, "-m", "rtctl", "run", "--profile", "quanser-rip", "--override", str(override),
               "--duration", f"{seconds:g}", "--stats-json", str(stats_path)]
    port = free_port()
    if mode == "on":
        command += ["--log", str(workdir / f"log-{tag}.csv"), "--web", f"127.0.0.1:{port}", "--web-linger", "0"]
    else:
        command += ["--no-hmi", "--no-status"]
    stats_path.unlink(missing_ok=True)
    rates: list[str] = []
    poller = None
    with ExitStack() as stack, open(out_path, "w", encoding="utf-8") as out, \
            open(workdir / f"run-{tag}.err", "w+", encoding="utf-8") as err:
        stack.enter_context(hogs(hog_count))
        driver = stack.enter_context(browser(pages if mode == "on" else 0))
        steal = stack.enter_context(closing(StealMeter()))
        process = _group(command, stdout=out, stderr=err, cwd=Path(__file__).resolve().parents[1])
        stack.callback(_end_group, process)
        if probe:
            probe_out = stack.enter_context(open(workdir / f"probe-{tag}.txt", "w+", encoding="utf-8"))
            watcher = _group([sys.executable, "-m", "benchmarks.probe_stalls", str(process.pid), "--dump", "--names"],
                             stdout=probe_out, stderr=subprocess.STDOUT, cwd=Path(__file__).resolve().parents[1])
            stack.callback(_end_group, watcher)
        if mode == "on":
            hmi = _wait_for_line(out_path, "hmi: Modbus TCP server on", process)
            poller = ModbusPoller(int(hmi.split()[5].rsplit(":", 1)[1]), count=12)
            stack.callback(poller.stop)
        if driver is not None:
            rates = _open_pages(driver, f"http://127.0.0.1:{port}/", pages, process, 0.75 * seconds)
        if poller is not None:     # its reads while the scan ran, not the refusals while the run reports
            try:
                _wait_for_line(out_path, "wake-up ", process, seconds + 120)
            except AssertionError:
                pass
            poller.stop()
        try:
            process.wait(seconds + 120)
        except subprocess.TimeoutExpired:
            pass
        stolen = steal.total_since_start_ms()
        stalls = []
        if probe:
            try:
                watcher.wait(30)
            except subprocess.TimeoutExpired:
                pass
            probe_out.seek(0)
            stalls = [line for line in probe_out.read().splitlines() if line.startswith("stall")]
        err.seek(0)
        last_error = err.read().strip().splitlines()[-1:] if process.returncode not in (0, 4) else []
    if not stats_path.exists():
        raise AssertionError(f"rtctl run ({tag}) wrote no --stats-json; exit {process.returncode}: {last_error}")
    report = json.loads(stats_path.read_text(encoding="utf-8"))
    stats, latency = report["stats"], report["stats"]["latency"]
    fault = report["fault"] or ""
    return {"mode": mode, "hogs": hog_count, "exit": process.returncode, "state": report["state"], "fault": fault,
            "watchdog": int(fault.startswith("watchdog")), "cycles": stats["cycles"],
            "p99": latency["p99"], "p99.9": latency["p99.9"], "max": latency["max"],
            "latency": (report.get("latency_bins"), latency),     # None from a tree before latency_bins
            "cycle_max": stats["cycle"]["max"], "cpu_max": stats["cpu"]["max"], "gc": stats["gc"]["count"],
            "runtime": stats["overruns_runtime"], "host": stats["overruns_host"], "missed": stats["missed_slots"],
            "steal_ms": float("nan") if stolen is None else stolen, "realtime": report["realtime"], "rates": rates,
            "modbus": (poller.reads, poller.failed, poller.error) if poller else None, "stderr": last_error,
            "stalls": stalls}


def pooled(runs: list[dict]) -> dict:
    """p99 and p99.9 (µs) of all the rounds' cycles together, and how many woke later than each of :data:`LATE_US`.

    NaN (and no counts) when a round's run wrote no ``latency_bins`` (a tree before them).
    """
    if not runs or any(r["latency"][0] is None for r in runs):
        return {"p99": float("nan"), "p99.9": float("nan"), "late": {}}
    together = Histogram.pooled([r["latency"] for r in runs])
    summary = together.summary()
    return {"p99": summary["p99"], "p99.9": summary["p99.9"],
            "late": {us: together.count_above(us * 1000) for us in LATE_US}}


def cell(runs: list[dict]) -> dict:
    """The worst of a cell's rounds and the pooled percentiles for the figures, sums for the counts."""
    together = pooled(runs)
    return {"rounds": len(runs), **{k: max(r[k] for r in runs) for k in ("p99", "p99.9", "max", "steal_ms")},
            "pooled p99": together["p99"], "pooled p99.9": together["p99.9"], "late": together["late"],
            "round p99.9": (min(r["p99.9"] for r in runs), max(r["p99.9"] for r in runs)),
            **{k: sum(r[k] for r in runs) for k in ("runtime", "host", "missed", "watchdog")}}


def _ratio(a: float, b: float) -> float:
    return a / b if b else float("inf")


def table(results: dict, hog_counts: list[int]) -> list[str]:
    """The per-cell table (µs), the on / off ratios against the goal, and the A/A check of each estimator."""
    lines = [f"{'':<17}{'worst round':>18}{'pooled':>18}",
             f"{'mode':<5}{'hogs':>5}{'rounds':>7}{'p99':>9}{'p99.9':>9}{'p99':>9}{'p99.9':>9}{'max':>10}"
             f"{'rounds p99.9':>17}{'> 50 us':>9}{'> 500 us':>9}{'overruns rt/host':>18}{'missed':>8}{'watchdog':>9}"
             f"{'steal ms':>10}"]
    cells = {key: cell(runs) for key, runs in results.items()}
    for hog_count in hog_counts:
        for mode in MODES:
            c = cells[mode, hog_count]
            spread = f"{c['round p99.9'][0]:.1f}-{c['round p99.9'][1]:.1f}"
            lines.append(f"{mode:<5}{hog_count:>5}{c['rounds']:>7}{c['p99']:>9.1f}{c['p99.9']:>9.1f}"
                         f"{c['pooled p99']:>9.1f}{c['pooled p99.9']:>9.1f}{c['max']:>10.1f}{spread:>17}"
                         f"{c['late'].get(50, -1):>9d}{c['late'].get(500, -1):>9d}"
                         f"{c['runtime']:>10d}/{c['host']:<7d}{c['missed']:>8d}{c['watchdog']:>9d}"
                         f"{c['steal_ms']:>10.0f}")
    for hog_count in hog_counts:
        on, off = cells["on", hog_count], cells["off", hog_count]
        ratios = {k: _ratio(on[k], off[k]) for k in ("pooled p99.9", "p99.9", "max")}
        met = not on["watchdog"] and ratios["pooled p99.9"] <= GOAL and ratios["max"] <= GOAL
        lines.append(f"{hog_count} hogs, on / off: p99.9 pooled {ratios['pooled p99.9']:.2f}x (worst round "
                     f"{ratios['p99.9']:.2f}x)  max {ratios['max']:.2f}x  watchdog faults on {on['watchdog']}  "
                     f"goal (no fault, pooled p99.9 and max <= {GOAL:.2f}x): {'met' if met else 'not met'}; "
                     + "  ".join(f"woke > {us} us: on {on['late'].get(us, -1)}, off {off['late'].get(us, -1)}"
                                 for us in LATE_US))
    for hog_count in hog_counts:
        for mode in MODES:
            runs = results[mode, hog_count]
            odd, even = runs[0::2], runs[1::2]
            if even:
                a, b = cell(odd), cell(even)
                lines.append(f"A/A {mode} {hog_count} hogs, rounds 1,3,.. / 2,4,..: p99.9 pooled "
                             f"{_ratio(a['pooled p99.9'], b['pooled p99.9']):.2f}x, worst round "
                             f"{_ratio(a['p99.9'], b['p99.9']):.2f}x, max {_ratio(a['max'], b['max']):.2f}x, "
                             f"woke > {LATE_US[0]} us {a['late'].get(LATE_US[0], -1)} / {b['late'].get(LATE_US[0], -1)}")
    return lines


def _round_line(r: dict) -> str:
    end = r["state"] if not r["fault"] else f"fault: {r['fault']}"
    extra = f"  pages {', '.join(r['rates'])}" if r["rates"] else ""   # each the page's own readout, e.g. '26 updates/s'
    if r["modbus"]:
        reads, failed, error = r["modbus"]
        extra += f"  modbus {reads} reads, {failed} failed" + (f" ({error})" if failed else "")
    return (f"{r['mode']:<4}{r['hogs']:>2} hogs  p99 {r['p99']:8.1f}  p99.9 {r['p99.9']:8.1f}  max {r['max']:9.1f}  "
            f"cycle max {r['cycle_max']:9.1f} (cpu {r['cpu_max']:7.1f})  overruns {r['runtime']}/{r['host']}  "
            f"missed {r['missed']}  steal {r['steal_ms']:.0f} ms  gc {r['gc']}  cycles {r['cycles']}  {end}{extra}"
            + (f"  stderr: {r['stderr'][0]}" if r["stderr"] else "") + "".join(f"\n    {s}" for s in r["stalls"]))


def _interrupted(signum, frame):
    raise KeyboardInterrupt(f"signal {signum}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="duration of each run, s")
    parser.add_argument("--rounds", type=int, default=5, help="rounds per mode and hog count")
    parser.add_argument("--hogs", type=int, nargs="+", default=[2, 4], help="CPU hog counts")
    parser.add_argument("--pages", type=int, default=3, help="dashboard pages open with everything on (0: none)")
    parser.add_argument("--json", type=Path, help="also write every round's figures and wake-up bins here")
    parser.add_argument("--probe", action="store_true",
                        help="watch each run with benchmarks.probe_stalls (SCHED_FIFO 90: it perturbs the figures)")
    args = parser.parse_args(argv)
    missing = browser_missing() if args.pages else None
    if missing:
        print(f"bench_stress: {missing}")
        return 2
    signal.signal(signal.SIGTERM, _interrupted)    # the finally blocks end what was started
    results = {(mode, n): [] for n in args.hogs for mode in MODES}
    with tempfile.TemporaryDirectory(prefix="rtctl-stress-") as tmp:
        for number in range(args.rounds):
            for n in args.hogs:
                for mode in (MODES if number % 2 == 0 else MODES[::-1]):
                    r = one_round(mode, n, args.seconds, Path(tmp), args.pages, args.probe)
                    results[mode, n].append(r)
                    print(_round_line(r), flush=True)
    realtime = next(iter(results.values()))[0]["realtime"]
    print(f"quanser-rip at 1 ms, {args.rounds} x {args.seconds:g} s per cell, {args.pages} pages with everything on, "
          f"{os.cpu_count()} CPUs; real-time set-up: {', '.join(realtime) or 'none'}; wake-up latency in µs, "
          "worst of the rounds and pooled; overruns, missed slots, watchdog faults summed; steal: worst round")
    print("\n".join(table(results, args.hogs)))
    if args.json:
        args.json.write_text(json.dumps([r for runs in results.values() for r in runs]), encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
