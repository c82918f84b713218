"""Scan wake-up latency at 1 kHz (quanser-rip) without the dashboard, with it idle, and with two browsers on it.

Each run is a real ``rtctl run --profile quanser-rip --duration S`` (the
profile's real-time set-up: SCHED_FIFO 80 where permitted) on the simulated
plant; the modes alternate (A B C A B C) so that drift of the shared machine
spreads over all of them:

``none``        no ``--web``;
``web``         ``--web 127.0.0.1:PORT``, no page open;
``2 browsers``  ``--web``, and two headless Chromium instances (each its own
                user-data dir, started before the run) showing the page for
                the whole run: 7 live trends each at the page's update rate.

First the cost of the scan's hand-off alone (``on_cycle``, 7 signals).
Reported per run: wake-up latency median / p99 / p99.9 / max (the run's own
statistics), overruns, missed slots, the updates per second each page
showed, and each mode's worst round as a ratio to the worst ``none`` round.

    python -m benchmarks.bench_web [--seconds 20] [--rounds 2]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from tests.web.browser import browser_missing, free_port, remove, start_browser, wait_until_served

MODES = ("none", "web", "2 browsers")


def one_run(mode: str, seconds: float, workdir: Path) -> dict:
    stats_path = workdir / f"stats-{mode.replace(' ', '-')}.json"
    port = free_port()
    command = [sys.executable, "-m", "rtctl", "run", "--profile", "quanser-rip", "--duration", f"{seconds:g}",
               "--no-status", "--stats-json", str(stats_path)]
    if mode != "none":
        command += ["--web", f"127.0.0.1:{port}", "--web-linger", "0"]
    browsers, profiles, rates = [], [], []
    if mode == "2 browsers":
        for _ in range(2):
            profiles.append(Path(tempfile.mkdtemp(prefix="rtctl-bench-chromium-")))
            browsers.append(start_browser(profiles[-1]))
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        if browsers:
            url = f"http://127.0.0.1:{port}/"
            wait_until_served(url + "api/session", process)
            for browser in browsers:
                browser.get(url)
            time.sleep(seconds / 2)
            for browser in browsers:
                rates.append(browser.execute_script("return document.getElementById('rate').innerText;"))
        _, stderr = process.communicate(timeout=seconds + 120)
    finally:
        if process.poll() is None:
            process.kill()
        for browser in browsers:
            browser.quit()
        for path in profiles:
            remove(path)
    report = json.loads(stats_path.read_text())
    latency = report["stats"]["latency"]
    stats = report["stats"]
    return {"mode": mode, "state": report["state"], "fault": report["fault"], "cycles": stats["cycles"],
            "overruns": stats["overruns"], "host": stats["overruns_host"], "missed": stats["missed_slots"],
            "p50": latency["median"], "p99": latency["p99"], "p99.9": latency["p99.9"], "max": latency["max"],
            "rates": rates, "realtime": report["realtime"], "exit": process.returncode,
            "stderr": stderr.strip().splitlines()[-1:] if process.returncode else []}


def on_cycle_cost(signals: int = 7, calls: int = 200_000) -> float:
    """Wall time of the dashboard's per-cycle hand-off (``WebDashboard.on_cycle``), ns, best of 3."""
    from rtctl.web.dashboard import WebDashboard
    from rtctl.web.feed import ROW_HEAD, FeedRing

    class Executor:
        last_latency_ns = 123
        last_program_ns = 4567

    dashboard = WebDashboard.__new__(WebDashboard)     # the hand-off alone: no process, no bridge
    dashboard.ring = FeedRing(len(ROW_HEAD) + signals, 4096)
    dashboard._executor = Executor()
    values = [0.1] * signals
    dashboard._slots = tuple((values, i) for i in range(signals))
    best = float("inf")
    for _ in range(3):
        start = time.perf_counter_ns()
        for n in range(calls):
            dashboard.on_cycle(n, n * 1e-3, None, None)
        best = min(best, (time.perf_counter_ns() - start) / calls)
    return best


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args(argv)
    missing = browser_missing()
    if missing:
        print(f"bench_web: {missing}")
        return 2
    print(f"WebDashboard.on_cycle with 7 trend signals: {on_cycle_cost():.0f} ns per cycle (best of 3 x 200 000)")
    results: dict[str, list[dict]] = {mode: [] for mode in MODES}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.rounds):
            for mode in MODES:
                results[mode].append(one_run(mode, args.seconds, Path(tmp)))
    first = results["none"][0]
    print(f"quanser-rip at 1 ms, {args.rounds} x {args.seconds:g} s per mode; real-time set-up: "
          f"{', '.join(first['realtime']) or 'none'}; wake-up latency in µs")
    print(f"{'mode':<12}{'median':>8}{'p99':>9}{'p99.9':>10}{'max':>10}{'overruns':>10}{'missed':>8}"
          f"{'cycles':>8}  end / page updates per s")
    for mode, runs in results.items():
        for r in runs:
            end = r["state"] if not r["fault"] else f"fault: {r['fault']}"
            print(f"{mode:<12}{r['p50']:>8.1f}{r['p99']:>9.1f}{r['p99.9']:>10.1f}{r['max']:>10.1f}"
                  f"{r['overruns']:>10d}{r['missed']:>8d}{r['cycles']:>8d}  {end}"
                  + (f" / {', '.join(r['rates'])}" if r["rates"] else ""))
    keys = ("p99", "p99.9", "max", "missed")
    base = {k: max(r[k] for r in results["none"]) for k in keys}
    for mode in MODES[1:]:
        worst = {k: max(r[k] for r in results[mode]) for k in keys}
        print(f"{mode} / none (worst of the rounds): " + "  ".join(
            f"{k} {worst[k] / base[k]:.2f}x" if base[k] else f"{k} {worst[k]} vs 0" for k in keys))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
