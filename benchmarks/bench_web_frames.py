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
                         under the load sends no more updates: its row says so).

``--hogs N`` runs N busy processes (``python3 -c 'while 1: pass'``) beside it
all, ended after.  The issue's goal: p95 gap < 60 ms, long tasks < 10 %.

    python -m benchmarks.bench_web_frames [--seconds 20] [--warmup 5] [--hogs 0]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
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


def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * (len(ordered) - 1) + 0.5))] if ordered else float("nan")


def measure(seconds: float, warmup: float, workdir: Path) -> list[dict]:
    port = free_port()
    url = f"http://127.0.0.1:{port}/"
    command = [sys.executable, "-m", "rtctl", "run", "--profile", "quanser-rip", "--duration",
               f"{warmup + seconds + 60:g}", "--no-status", "--web", f"127.0.0.1:{port}", "--web-linger", "0"]
    user_data = workdir / "chromium"
    driver = start_browser(user_data)
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        wait_until_served(url + "api/session", process)
        time.sleep(2.0)                     # some history before the first page: a load then has some to show
        handles = []
        for page in range(PAGES):
            if page:
                driver.switch_to.new_window("window")
            driver.execute_cdp_cmd("Page.addScriptToEvaluateOnNewDocument", {"source": LONG_TASKS})
            driver.get(url)
            handles.append(driver.current_window_handle)
        time.sleep(warmup)
        starts = {}
        for handle in handles:
            driver.switch_to.window(handle)
            starts[handle] = driver.execute_script("return performance.now();")
        time.sleep(seconds)
        results = []
        for handle in handles:
            driver.switch_to.window(handle)
            figures = driver.execute_script(FIGURES, starts[handle])
            frames = figures["frames"]
            gaps = [b - a for a, b in zip(frames, frames[1:])]
            results.append({"frames": len(frames), "p50": percentile(gaps, 0.5), "p95": percentile(gaps, 0.95),
                            "max": max(gaps, default=float("nan")), "long": figures["busy"] / figures["span"],
                            "hole": figures["hole"], "samples": figures["samples"], "missing": figures["missing"],
                            "state": figures["state"]})
        return results
    finally:
        driver.quit()
        remove(user_data)
        process.terminate()
        process.wait(30)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="the measured window, s")
    parser.add_argument("--warmup", type=float, default=5.0, help="after the last page loaded, s")
    parser.add_argument("--hogs", type=int, default=0, help="busy processes beside it")
    args = parser.parse_args(argv)
    missing = browser_missing()
    if missing:
        print(f"bench_web_frames: {missing}")
        return 2
    hogs = [subprocess.Popen([sys.executable, "-c", "while 1: pass"]) for _ in range(args.hogs)]
    try:
        with tempfile.TemporaryDirectory() as tmp:
            results = measure(args.seconds, args.warmup, Path(tmp))
    finally:
        for hog in hogs:
            hog.kill()
            hog.wait()
    print(f"quanser-rip --web, {PAGES} pages in one headless Chromium, {args.seconds:g} s after {args.warmup:g} s "
          f"warm-up, {args.hogs} CPU hogs; update period {UPDATE_PERIOD * 1e3:g} ms")
    print(f"{'page':<6}{'redraws':>8}{'gap p50':>9}{'p95':>7}{'max':>7}{'p95/period':>12}{'long tasks':>12}"
          f"{'hole':>8}{'samples':>9}{'missing':>9}  state")
    for page, r in enumerate(results, 1):
        print(f"{page:<6}{r['frames']:>8}{r['p50']:>7.0f}ms{r['p95']:>5.0f}ms{r['max']:>5.0f}ms"
              f"{r['p95'] / (UPDATE_PERIOD * 1e3):>12.2f}{100 * r['long']:>11.0f}%{r['hole']:>6.0f}ms{r['samples']:>9}"
              f"{r['missing']:>9}  {r['state']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
