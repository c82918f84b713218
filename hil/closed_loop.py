"""The closed-loop HIL test: emulator and runtime as two processes on loopback, beside a simulated run.

``run_closed_loop`` starts ``rtctl hil serve`` (the plant emulator behind the
link), waits for its ``READY <url>``, runs ``rtctl run --io <url>`` for the
duration, stops the emulator and reads back the true plant trajectory it
recorded.  ``compare`` runs the same controller on the simulated clock
(``rtctl.scan.session.simulate``) and puts the two side by side.

Every process is started with a timeout and killed in ``finally``.
"""

from __future__ import annotations

import json
import math
import os
import selectors
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rtctl_hil.faults import FaultPlan

#: default tolerance on the pendulum-angle RMS (HIL - sim), as a fraction of the simulated RMS ...
RMS_FRACTION = 0.25
#: ... but never tighter than this (rad): a few encoder counts of the coarsest sensor here (12-bit pot)
RMS_FLOOR = 0.005
#: a run that starts outside |θ| < CATCH_ANGLE (hanging: the controller swings it up) is judged from
#: SETTLE s after the catch, and its catch time within CATCH_TOLERANCE of the simulated run's
CATCH_ANGLE = math.pi / 4
SETTLE = 2.0
CATCH_TOLERANCE = 0.5


@dataclass
class ClosedLoop:
    """What one HIL run produced."""

    url: str
    returncode: int
    run_stdout: str
    run_stderr: str
    stats: dict[str, Any]
    emulator: dict[str, Any]
    record: dict[str, np.ndarray]
    wall_s: float
    serve_stderr: str = ""
    extra: dict[str, Any] = field(default_factory=dict)


def _rtctl() -> list[str]:
    return [sys.executable, "-m", "rtctl"]


def _env() -> dict[str, str]:
    env = dict(os.environ)
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def _wait_line(process: subprocess.Popen, prefix: str, timeout: float) -> str:
    selector = selectors.DefaultSelector()
    selector.register(process.stdout, selectors.EVENT_READ)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if not selector.select(max(0.0, deadline - time.monotonic())):
            break
        line = process.stdout.readline()
        if not line:
            break
        if line.startswith(prefix):
            return line[len(prefix):].strip()
    raise RuntimeError(f"the emulator did not print {prefix!r} within {timeout} s "
                       f"(exit {process.poll()}): {process.stderr.read() if process.poll() is not None else ''}")


def run_closed_loop(profile: str, link: str, duration: float, faults: FaultPlan = FaultPlan(),
                    controller: str | None = None, realtime: bool = True, oversample: float = 1.0,
                    url_options: str = "", log: bool = False, cpu: int | None = None) -> ClosedLoop:
    """Start the emulator, run the controller against it for ``duration`` s, collect both sides.

    With ``log`` the runtime also records every cycle (``rtctl run --log``);
    ``extra["log"]`` then holds the log's header (rows, dropped, complete),
    ``extra["log_columns"]`` its columns (name -> array, one row per scan) and
    ``extra["log_rows"]`` the rows it holds.  With ``cpu`` both processes are
    pinned to that CPU: their hand-offs are then local context switches, not
    cross-CPU wake-ups (an inter-processor interrupt, dear on a VM).
    """
    with tempfile.TemporaryDirectory(prefix="rtctl-hil-") as scratch:
        record_path = os.path.join(scratch, "plant.npz")
        stats_path = os.path.join(scratch, "stats.json")
        pin = ["--cpu", str(cpu)] if cpu is not None else []
        serve = [*_rtctl(), "hil", "serve", "--profile", profile, "--link", link, "--record", record_path,
                 "--oversample", str(oversample), *pin, *faults.to_argv()]
        emulator = subprocess.Popen(serve, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env())
        run = None
        started = time.monotonic()
        try:
            url = _wait_line(emulator, "READY ", 30.0)
            if url_options:
                url += ("&" if "?" in url else "?") + url_options
            command = [*_rtctl(), "run", "--profile", profile, "--io", url, "--duration", str(duration),
                       "--no-status", "--no-hmi", "--stats-json", stats_path, *pin]
            if controller:
                command += ["--controller", controller]
            if not realtime:
                command.append("--no-rt")
            log_path = os.path.join(scratch, "run.rlog")
            if log:
                command += ["--log", log_path]
            run = subprocess.run(command, capture_output=True, text=True, timeout=duration + 60.0, env=_env())
        finally:
            wall = time.monotonic() - started
            if emulator.poll() is None:
                emulator.send_signal(signal.SIGTERM)
            try:
                serve_out, serve_err = emulator.communicate(timeout=15.0)
            except subprocess.TimeoutExpired:
                emulator.kill()
                serve_out, serve_err = emulator.communicate()
        summary = next((json.loads(line[8:]) for line in serve_out.splitlines() if line.startswith("SUMMARY ")), {})
        stats = json.load(open(stats_path, encoding="utf-8")) if os.path.exists(stats_path) else {}
        record = dict(np.load(record_path)) if os.path.exists(record_path) else {}
        extra: dict[str, Any] = {}
        if log and os.path.exists(log_path):
            from rtctl.log.recorder import log_info, read_log

            extra["log"] = log_info(log_path)
            extra["log_columns"] = read_log(log_path)
            extra["log_rows"] = len(next(iter(extra["log_columns"].values()), []))
    return ClosedLoop(url=url, returncode=run.returncode, run_stdout=run.stdout, run_stderr=run.stderr,
                      stats=stats, emulator=summary, record=record, wall_s=wall, serve_stderr=serve_err,
                      extra=extra)


@dataclass
class Stall:
    """What a run whose runtime was frozen (SIGSTOP) mid-run produced; times are monotonic s."""

    stopped_at: float
    continued_at: float
    returncode: int
    stats: dict[str, Any]
    emulator: dict[str, Any]
    run_stdout: str
    run_stderr: str

    @property
    def watchdog(self) -> dict[str, Any]:
        return self.emulator.get("watchdog", {})

    @property
    def safe_after_stop(self) -> float:
        """s from the SIGSTOP to the drive's fault reaction (outputs zero, disabled)."""
        return self.watchdog.get("tripped_at", math.nan) - self.stopped_at


def run_stalled(profile: str, link: str, after: float, stop_for: float, duration: float = 30.0) -> Stall:
    """Run the runtime against the emulator; ``after`` s into the cyclic exchange freeze it (SIGSTOP) for ``stop_for`` s.

    The runtime's process is stopped as a hung host or a debugger would stop
    it: its scan, its heartbeat and its own watchdog stop together, and only the
    drive's watchdog can act.  After SIGCONT the run goes on until it faults or
    ``duration`` ends; then the emulator is stopped and both sides are returned.
    """
    with tempfile.TemporaryDirectory(prefix="rtctl-stall-") as scratch:
        stats_path = os.path.join(scratch, "stats.json")
        serve = [*_rtctl(), "hil", "serve", "--profile", profile, "--link", link]
        emulator = subprocess.Popen(serve, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env())
        run = None
        try:
            url = _wait_line(emulator, "READY ", 30.0)
            command = [*_rtctl(), "run", "--profile", profile, "--io", url, "--duration", str(duration),
                       "--no-status", "--no-hmi", "--stats-json", stats_path]
            run = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env())
            _wait_line(emulator, "RELEASED", 60.0)
            time.sleep(after)
            os.kill(run.pid, signal.SIGSTOP)
            stopped_at = time.monotonic()
            time.sleep(stop_for)
            continued_at = time.monotonic()
            os.kill(run.pid, signal.SIGCONT)
            run_out, run_err = run.communicate(timeout=duration + 60.0)
        finally:
            if run is not None and run.poll() is None:
                run.kill()  # SIGKILL ends a stopped process too
                run.communicate()
            if emulator.poll() is None:
                emulator.send_signal(signal.SIGTERM)
            serve_out, _ = emulator.communicate(timeout=15.0)
        summary = next((json.loads(line[8:]) for line in serve_out.splitlines() if line.startswith("SUMMARY ")), {})
        stats = json.load(open(stats_path, encoding="utf-8")) if os.path.exists(stats_path) else {}
    return Stall(stopped_at, continued_at, run.returncode, stats, summary, run_out, run_err)


def trajectory_metrics(t: np.ndarray, angle: np.ndarray, position: np.ndarray, duration: float) -> dict[str, float]:
    """Balance figures of one run: RMS and peak angle, RMS position, settled angle (rad, m).

    Angles are wrapped to (-π, π].  A run that starts outside the inverted region (|θ| >= CATCH_ANGLE:
    a swing-up) is measured from SETTLE s after the catch, its first sample inside; ``catch`` is that
    time (0 for a run that starts inside, nan if it never got there).
    """
    inside = t <= duration
    t, angle, position = t[inside], np.angle(np.exp(1j * angle[inside])), position[inside]
    catch = 0.0
    if angle.size and abs(angle[0]) >= CATCH_ANGLE:
        caught = np.nonzero(np.abs(angle) < CATCH_ANGLE)[0]
        catch = float(t[caught[0]] - t[0]) if caught.size else math.nan
        after = t >= t[0] + catch + SETTLE if caught.size else np.zeros_like(t, dtype=bool)
        if not after.any():
            return {"angle_rms": math.inf, "angle_peak": math.inf, "angle_settled_peak": math.nan,
                    "position_rms": math.nan, "duration": float(t[-1]) if t.size else 0.0, "catch": catch}
        full_duration = float(t[-1])
        t, angle, position = t[after], angle[after], position[after]
        return {"angle_rms": float(np.sqrt(np.mean(angle ** 2))), "angle_peak": float(np.max(np.abs(angle))),
                "angle_settled_peak": float(np.max(np.abs(angle))),
                "position_rms": float(np.sqrt(np.mean(position ** 2))), "duration": full_duration, "catch": catch}
    settled = t >= min(2.0, 0.5 * duration)
    return {"catch": catch, "angle_rms": float(np.sqrt(np.mean(angle ** 2))),
            "angle_peak": float(np.max(np.abs(angle))),
            "angle_settled_peak": float(np.max(np.abs(angle[settled]))) if settled.any() else math.nan,
            "position_rms": float(np.sqrt(np.mean(position ** 2))),
            "duration": float(t[-1]) if t.size else 0.0}


def compare(profile_name: str, loop: ClosedLoop, duration: float, controller: str | None = None,
            tolerance: float | None = None) -> dict[str, Any]:
    """HIL figures beside the simulated-clock run of the same controller, and the verdict."""
    from rtctl.profile.loader import load_profile
    from rtctl.scan.session import simulate

    profile = load_profile(profile_name)
    sim = simulate(profile, controller, duration=duration, record=True)
    if profile.settle is not None and profile.balance is None:
        return _compare_settle(profile_name, profile, sim, loop, duration, tolerance)
    if "pendulum_angle" not in sim.states:
        from rtctl.errors import ConfigError

        raise ConfigError(f"{profile.path}: rtctl hil test compares a pendulum's angle or the signal a settle: "
                          f"section watches; profile {profile.name!r} has neither (add settle: {{signal: input:NAME, "
                          f"setpoint: VALUE}})")
    names = list(sim.states)
    position_name, angle_name = names[0], "pendulum_angle"
    sim_metrics = trajectory_metrics(sim.t, np.asarray(sim.states[angle_name]),
                                     np.asarray(sim.states[position_name]), duration)
    report: dict[str, Any] = {"profile": profile_name, "url": loop.url, "duration": duration,
                              "sim": sim_metrics, "sim_fault": sim.fault}
    if loop.record:
        hil_metrics = trajectory_metrics(loop.record["t"], loop.record[angle_name], loop.record[position_name],
                                         duration)
    else:
        hil_metrics = {}
    allowed = tolerance if tolerance is not None else max(RMS_FRACTION * sim_metrics["angle_rms"], RMS_FLOOR)
    difference = abs(hil_metrics.get("angle_rms", math.inf) - sim_metrics["angle_rms"])
    report.update(
        hil=hil_metrics, fault=loop.stats.get("fault"), returncode=loop.returncode,
        angle_rms_difference=difference, tolerance=allowed, timing=_timing(loop), emulator=loop.emulator,
    )
    catch_difference = abs(hil_metrics.get("catch", math.nan) - sim_metrics["catch"])
    report.update(catch_difference=catch_difference, catch_tolerance=CATCH_TOLERANCE)
    report["misses"] = misses(report)
    report["ok"] = not report["misses"]
    return report


def _compare_settle(profile_name: str, profile, sim, loop: ClosedLoop, duration: float,
                    tolerance: float | None) -> dict[str, Any]:
    """A set-point loop's report (:mod:`rtctl_hil.settle_compare`), with the timing rows every report has."""
    from rtctl_hil.settle_compare import compare_settle, settle_misses

    report: dict[str, Any] = {"profile": profile_name, "url": loop.url, "duration": duration, "sim_fault": sim.fault,
                              "fault": loop.stats.get("fault"), "returncode": loop.returncode,
                              "timing": _timing(loop), "emulator": loop.emulator}
    report.update(compare_settle(profile, sim, loop, duration, tolerance))
    report["misses"] = settle_misses(report)
    report["ok"] = not report["misses"]
    return report


def _timing(loop: ClosedLoop) -> dict[str, Any]:
    stats = loop.stats.get("stats", {})
    return {"cycles": stats.get("cycles"), "cycle_us": stats.get("cycle", {}),
            "latency_us": stats.get("latency", {}), "overruns": stats.get("overruns"),
            "io_bad_cycles": stats.get("io_bad_cycles"), "safe_cycles": stats.get("safe_cycles"),
            "io_status": loop.stats.get("io_status", {}), "emulator_late_ticks": loop.emulator.get("late_ticks"),
            "emulator_tick_s": loop.emulator.get("tick")}


def misses(report: dict[str, Any]) -> list[str]:
    """What keeps a HIL run from passing, one line each; empty when it passes.

    It passes when the runtime ran to the end without a fault (exit 0), the
    emulator recorded at least 95 % of the duration, the simulated run did not
    fault, the pendulum-angle RMS of the HIL run is within the tolerance of
    the simulated run's, and (a swing-up) it caught the pendulum within
    CATCH_TOLERANCE s of the simulated run.
    """
    found = []
    if report["fault"] or report["returncode"] != 0:
        found.append(f"runtime {'fault: ' + report['fault'] if report['fault'] else 'failed'} "
                     f"(exit {report['returncode']})")
    recorded = report["hil"].get("duration", 0.0)
    if recorded < 0.95 * report["duration"]:
        found.append(f"the emulator recorded {recorded:.2f} s of {report['duration']:g} s")
    if report["sim_fault"]:
        found.append(f"the simulated run faulted: {report['sim_fault']}")
    difference, tolerance = report["angle_rms_difference"], report["tolerance"]
    if not difference <= tolerance:
        found.append(f"angle RMS differs from the simulated run by {difference:.5f} rad, "
                     f"more than the tolerance {tolerance:.5f} rad")
    catch_difference = report["catch_difference"]
    if not catch_difference <= report["catch_tolerance"]:
        found.append(f"caught the pendulum {catch_difference:.2f} s apart from the simulated run, "
                     f"more than {report['catch_tolerance']:g} s")
    return found


def run_test(args) -> dict[str, Any]:
    """``rtctl hil test``: closed loop, simulated run, report."""
    loop = run_closed_loop(args.profile, args.link, args.duration, FaultPlan.from_args(args),
                           controller=args.controller, realtime=not args.no_rt, oversample=args.oversample,
                           cpu=args.cpu)
    report = compare(args.profile, loop, args.duration, args.controller, args.tolerance)
    report["link"] = args.link
    report["run_output"] = loop.run_stdout.splitlines()[-12:] + loop.run_stderr.splitlines()[-3:]
    return report


def format_report(report: dict[str, Any]) -> str:
    sim, hil, timing = report["sim"], report["hil"], report["timing"]
    rows = [f"HIL {report['profile']} over {report['link']} ({report['url']}), {report['duration']:g} s"]
    if report.get("kind") == "settle":
        from rtctl_hil.settle_compare import format_settle

        rows += format_settle(report)
    else:
        rows.append(f"{'':24}{'HIL':>12}{'simulated':>12}")
        for key, label in (("angle_rms", "pendulum angle RMS, rad"), ("angle_peak", "angle peak, rad"),
                           ("angle_settled_peak", "angle peak after 2 s"), ("position_rms", "position RMS"),
                           ("catch", "catch (swing-up) time, s")):
            rows.append(f"{label:<24}{hil.get(key, math.nan):>12.5f}{sim[key]:>12.5f}")
        rows.append(f"angle RMS difference {report['angle_rms_difference']:.5f} rad, "
                    f"tolerance {report['tolerance']:.5f}")
    cycle = timing.get("cycle_us") or {}
    rows.append(f"scan: {timing.get('cycles')} cycles, cycle median {cycle.get('median', math.nan):.0f} µs "
                f"p99 {cycle.get('p99', math.nan):.0f} µs max {cycle.get('max', math.nan):.0f} µs, "
                f"overruns {timing.get('overruns')}, bad I/O cycles {timing.get('io_bad_cycles')}, "
                f"safe cycles {timing.get('safe_cycles')}")
    rows.append("I/O: " + "  ".join(f"{k}={v}" for k, v in timing.get("io_status", {}).items()))
    rows.append(f"emulator: tick {timing.get('emulator_tick_s')} s, late ticks {timing.get('emulator_late_ticks')}, "
                f"faults {report['emulator'].get('faults')}")
    if report["ok"] and report.get("kind") == "settle":
        rows.append(f"PASS: {report['signal']} settles in {report['hil']['settling_time_s']:.3g} s over the link, "
                    f"{report['sim']['settling_time_s']:.3g} s simulated, within the tolerances; runtime ran to the "
                    f"end (exit {report['returncode']})")
    elif report["ok"]:
        rows.append(f"PASS: angle RMS within {report['angle_rms_difference']:.5f} rad of the simulated run "
                    f"(tolerance {report['tolerance']:.5f} rad), runtime ran to the end (exit {report['returncode']})")
    else:
        rows.append("FAIL: " + "; ".join(report["misses"]))
    return "\n".join(rows)
