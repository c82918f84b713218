"""The dashboard's trend frames as 3 pages see them: gaps between redraws, long tasks, the hole on load.

One real ``rtctl run --profile quanser-rip --web 127.0.0.1:PORT`` on the
simulated plant, one headless Chromium (loopback only, see
:mod:`tests.web.browser`) with 3 windows on its page.  After a warm-up, each
page measures itself over the window, from its own timeline:

``gap p50 / p95 / max``  the time between two trend redraws that showed new
                         data (``performance.now()`` taken in the page's
                         render callback, ``window.rtctlTrend.frames``), ms,
                         and p95 as a ratio to the update period (``web.refresh``);
``long tasks``           the main thread's long tasks (PerformanceObserver
                         ``longtask``, > 50 ms each) as a share of the window;
``hole``                 the largest step of scan time in the page's trend
                         data (``window.rtctlTrend.t()``), ms (the trend's own
                         spacing is 1/plot_rate, 4 ms; rows the runtime's feed
                         dropped under load are holes on the server too);
``missing``              rows of the server's history (``/api/history``) over the
                         page's range that the page does not hold: a page load
                         that loses the rows between its history and its stream;
``state``                the page's state badge at the end (a run that faulted
                         under the load sends no more updates: its row says so);
``main thread``          Chromium's own accounts of the page's main thread over the
                         window (DevTools ``Performance.getMetrics``: ``TaskDuration``,
                         and of it ``ScriptDuration``, ``RecalcStyleDuration``,
                         ``LayoutDuration``; the rest of a task is paint, canvas
                         raster, compositing, parsing ...), each as a share of the window.

``--hogs N`` runs N busy processes (``python3 -c 'while 1: pass'``) beside it
all, ended after.  ``--compare REF`` measures the tree of the git commit REF
(``git archive``: its ``rtctl`` and page, run from a temporary directory) and
this tree alternated, ``--pairs`` times, each pair with the load average
beside it.  ``--web-fifo 1`` runs the web process at SCHED_FIFO 1 instead of
niced by 10 (on a host loaded by other jobs, load average 20-30, it otherwise
misses the bridge's 2 s send timeout and the dashboard goes off, niceness 0 or not).  The issue's goal: p95 gap < 60 ms, long tasks < 10 %.

    python -m benchmarks.bench_web_frames [--seconds 20] [--warmup 5] [--hogs 0] [--compare REF --pairs 2]
"""

from __future__ import annotations

import argparse
import io
import os
import subprocess
import sys
import tempfile
import tarfile
import time
from pathlib import Path

from tests.web.browser import browser_missing, free_port, remove, start_browser, wait_until_served

PAGES = 3
#: the page's update period (the profile's web.refresh default), s
UPDATE_PERIOD = 0.04
#: installed in every page before its own scripts: the long tasks of its main thread
LONG_TASKS = """
  window.benchLongTasks = [];
  new PerformanceObserver((list) => {
    for (const e of list.getEntries()) window.benchLongTasks.push([e.startTime, e.duration]);
  }).observe({type: "longtask", buffered: true});
"""
#: one page's figures over [start, now]: redraw times, long tasks clipped to the window, the trend's largest step
FIGURES = """
  const start = arguments[0], now = performance.now();
  const frames = window.rtctlTrend.frames.filter((t) => t >= start);
  let busy = 0;
  for (const [at, duration] of window.benchLongTasks) busy += Math.max(0, Math.min(at + duration, now) - Math.max(at, start));
  const t = window.rtctlTrend.t();
  let hole = 0;
  for (let k = 1; k < t.length; k++) hole = Math.max(hole, t[k] - t[k - 1]);
  const held = new Set(t);
  return fetch("/api/history").then((r) => r.json()).then((history) => ({
    frames, busy, span: now - start, hole: hole * 1e3, samples: t.length,
    missing: history.samples.t.filter((x) => x >= t[0] && x <= t[t.length - 1] && !held.has(x)).length,
    state: document.getElementById("state").innerText}));
"""


#: Performance.getMetrics figures kept, s (cumulative per page)
METRICS = ("TaskDuration", "ScriptDuration", "RecalcStyleDuration", "LayoutDuration")


def metrics(driver) -> dict[str, float]:
    """The current window's cumulative main-thread figures (DevTools Performance domain), s."""
    answer = driver.execute_cdp_cmd("Performance.getMetrics", {})
    return {m["name"]: m["value"] for m in answer["metrics"] if m["name"] in METRICS}


def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * (len(ordered) - 1) + 0.5))] if ordered else float("nan")


def web_process_fifo(run: subprocess.Popen, priority: int) -> None:
    """Run the run's web process (``python -m rtctl.web.endpoint``, niced by 10) at SCHED_FIFO ``priority``."""
    for status in Path("/proc").glob("[0-9]*/status"):
        try:
            parent = next(line for line in status.read_text().splitlines() if line.startswith("PPid:"))
            command = (status.parent / "cmdline").read_bytes()
        except (OSError, StopIteration):
            continue
        if int(parent.split()[1]) == run.pid and b"rtctl.web.endpoint" in command:
            os.sched_setscheduler(int(status.parent.name), os.SCHED_FIFO, os.sched_param(priority))


def measure(seconds: float, warmup: float, workdir: Path, tree: Path | None = None,
            web_fifo: int | None = None) -> list[dict]:
    """Each page's figures over the window; ``tree``: run the ``rtctl`` found there instead of this one."""
    port = free_port()
    url = f"http://127.0.0.1:{port}/"
    override = workdir / "watchdog.yaml"         # the browser tests' watchdog: a loaded VM stalls the scan
    override.write_text("scan:\n  watchdog: {sensitivity: 1000, hard_limit: 10 s}\n")
    command = [sys.executable, "-m", "rtctl", "run", "--profile", "quanser-rip", "--override", str(override),
               "--no-hmi", "--duration", f"{warmup + seconds + 300:g}", "--no-status", "--web", f"127.0.0.1:{port}",
               "--web-linger", "0"]
    user_data = workdir / "chromium"
    driver = start_browser(user_data)
    stderr = open(workdir / "run.err", "w+", encoding="utf-8")
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=stderr,
                               cwd=tree, env={**os.environ, "PYTHONPATH": str(tree)} if tree else None)
    try:
        wait_until_served(url + "api/session", process)
        if web_fifo is not None:
            web_process_fifo(process, web_fifo)
        time.sleep(2.0)                     # some history before the first page: a load then has some to show
        handles = []
        for page in range(PAGES):
            if page:
                driver.switch_to.new_window("window")
            driver.execute_cdp_cmd("Page.addScriptToEvaluateOnNewDocument", {"source": LONG_TASKS})
            driver.execute_cdp_cmd("Performance.enable", {})
            driver.get(url)
            handles.append(driver.current_window_handle)
        time.sleep(warmup)
        starts, before = {}, {}
        for handle in handles:
            driver.switch_to.window(handle)
            starts[handle] = driver.execute_script("return performance.now();")
            before[handle] = metrics(driver)
        time.sleep(seconds)
        results = []
        for handle in handles:
            driver.switch_to.window(handle)
            after = metrics(driver)
            figures = driver.execute_script(FIGURES, starts[handle])
            window = figures["span"] / 1e3
            main = {name: (after[name] - before[handle][name]) / window for name in METRICS}
            frames = figures["frames"]
            gaps = [b - a for a, b in zip(frames, frames[1:])]
            results.append({"frames": len(frames), "p50": percentile(gaps, 0.5), "p95": percentile(gaps, 0.95),
                            "max": max(gaps, default=float("nan")), "long": figures["busy"] / figures["span"],
                            "hole": figures["hole"], "samples": figures["samples"], "missing": figures["missing"],
                            "state": figures["state"], "main": main})
        return results
    except Exception:
        stderr.seek(0)
        print(f"the run's stderr (its end):\n{stderr.read()[-600:]}", file=sys.stderr)
        raise
    finally:
        driver.quit()
        remove(user_data)
        process.terminate()
        process.wait(30)
        stderr.close()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="the measured window, s")
    parser.add_argument("--warmup", type=float, default=5.0, help="after the last page loaded, s")
    parser.add_argument("--hogs", type=int, default=0, help="busy processes beside it")
    parser.add_argument("--compare", metavar="REF", help="a git commit to measure alternated with this tree")
    parser.add_argument("--pairs", type=int, default=1, help="with --compare: how many before/after pairs")
    parser.add_argument("--web-fifo", type=int, metavar="PRIORITY", help="run the web process at SCHED_FIFO "
                        "PRIORITY (on a host loaded by other jobs it otherwise misses the bridge's 2 s)")
    args = parser.parse_args(argv)
    missing = browser_missing()
    if missing:
        print(f"bench_web_frames: {missing}")
        return 2
    print(f"quanser-rip --web, {PAGES} pages in one headless Chromium, {args.seconds:g} s after {args.warmup:g} s "
          f"warm-up, {args.hogs} CPU hogs; update period {UPDATE_PERIOD * 1e3:g} ms; main thread: task "
          "(script / style / layout / rest) as a share of the window")
    with tempfile.TemporaryDirectory() as tmp:
        trees = [("this tree", None)]
        if args.compare:
            baseline = Path(tmp) / "baseline"
            unpack(args.compare, baseline)
            trees = [(args.compare, baseline), ("this tree", None)] * args.pairs
        for name, tree in trees:
            hogs = [subprocess.Popen([sys.executable, "-c", "while 1: pass"]) for _ in range(args.hogs)]
            load = os.getloadavg()[0]
            try:
                results = measure(args.seconds, args.warmup, Path(tmp), tree, args.web_fifo)
            except Exception as exc:        # the run ended under the load: said, and the next one measured
                results = f"no figures: {type(exc).__name__}: {str(exc).splitlines()[0]}"
            finally:
                for hog in hogs:
                    hog.kill()
                    hog.wait()
            report(name, f"{load:.1f}-{os.getloadavg()[0]:.1f}", results)
    return 0


def unpack(ref: str, where: Path) -> None:
    """The files of git commit ``ref`` of this repository in ``where`` (no work tree, no git metadata)."""
    where.mkdir()
    archive = subprocess.run(["git", "archive", ref], check=True, capture_output=True,
                             cwd=Path(__file__).resolve().parents[1]).stdout
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(where, filter="data")


def report(name: str, load: str, results: list[dict] | str) -> None:
    print(f"{name}, load average {load}")
    if isinstance(results, str):
        print(f"  {results}")
        return
    print(f"{'page':<6}{'redraws':>8}{'gap p50':>9}{'p95':>7}{'max':>7}{'p95/period':>12}{'long tasks':>12}"
          f"{'hole':>8}{'samples':>9}{'missing':>9}{'main thread':>26}  state")
    for page, r in enumerate(results, 1):
        m = {name: 100 * value for name, value in r["main"].items()}
        rest = m["TaskDuration"] - m["ScriptDuration"] - m["RecalcStyleDuration"] - m["LayoutDuration"]
        main = (f"{m['TaskDuration']:.0f}% ({m['ScriptDuration']:.0f}/{m['RecalcStyleDuration']:.0f}/"
                f"{m['LayoutDuration']:.0f}/{rest:.0f})")
        print(f"{page:<6}{r['frames']:>8}{r['p50']:>7.0f}ms{r['p95']:>5.0f}ms{r['max']:>5.0f}ms"
              f"{r['p95'] / (UPDATE_PERIOD * 1e3):>12.2f}{100 * r['long']:>11.0f}%{r['hole']:>6.0f}ms{r['samples']:>9}"
              f"{r['missing']:>9}{main:>26}  {r['state']}")


if __name__ == "__main__":
    raise SystemExit(main())
