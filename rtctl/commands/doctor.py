"""``rtctl doctor [--profile NAME]``: can this machine hold the profile's scan period?

Checks the kernel (PREEMPT_RT), the permissions and limits for SCHED_FIFO and
mlockall, the CPU governor, isolated CPUs, timer slack, the serial and CAN
devices the profile names, and virtualisation; then runs a short latency test
at the profile's period on the runtime's own executor and prints a verdict with
the figures behind it.

Exit code: 0 all well, 1 warnings, 2 the machine cannot hold the period (or a
check failed: a device the active link needs is missing).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys

from rtctl.errors import InfeasibleError, RtctlError
from rtctl.profile.schema import Realtime, Watchdog
from rtctl.scan import doctor_checks as checks
from rtctl.scan.doctor_housekeeping import housekeeping
from rtctl.scan.latency_test import LatencyResult, Verdict, measure_latency, verdict
from rtctl.scan.stats import COARSE_NOTE, FINE_HALF_US, format_figure

#: the period judged without --profile: LinuxCNC's servo thread
DEFAULT_PERIOD = 1e-3
EXIT_CODES = {"ok": 0, "skip": 0, "warn": 1, "fail": 2}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--profile", help="profile whose scan period, real-time set-up and devices to check "
                                          f"(default: a {DEFAULT_PERIOD * 1e3:g} ms period, no devices)")
    parser.add_argument("--io", metavar="URL", action="append", default=[],
                        help="also check the device of this I/O URL, as 'rtctl run --io' would use it (repeatable)")
    parser.add_argument("--priority", type=_priority, metavar="1-99",
                        help="SCHED_FIFO priority to check and test with (over scan.realtime.priority)")
    parser.add_argument("--cpu", type=int, help="CPU to pin the latency test to (over scan.realtime.cpu)")
    parser.add_argument("--latency-seconds", type=_seconds, default=5.0, metavar="S",
                        help="length of the latency test, s (default 5; 0 skips it)")
    parser.add_argument("--json", action="store_true", help="print the results as JSON")


def _priority(text: str) -> int:
    if not text.isdigit() or not 1 <= int(text) <= 99:
        raise argparse.ArgumentTypeError(f"a SCHED_FIFO priority 1-99, got {text!r}")
    return int(text)


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"a number of seconds, got {text!r}") from None
    if not 0.0 <= value <= 600.0:
        raise argparse.ArgumentTypeError(f"between 0 and 600 s, got {text!r}")
    return value


def main(args: argparse.Namespace) -> int:
    profile = None
    if args.profile:
        from rtctl.profile.loader import load_profile

        profile = load_profile(args.profile)
    period = profile.scan.period if profile else DEFAULT_PERIOD
    realtime = profile.scan.realtime if profile else Realtime()
    chosen = {key: value for key, value in (("priority", args.priority), ("cpu", args.cpu)) if value is not None}
    if chosen:
        realtime = dataclasses.replace(realtime, **chosen)
    watchdog = profile.scan.watchdog if profile else Watchdog()

    results = system_checks(profile, period, realtime, args.io)
    budget = work_budget(profile, args.io)
    if budget.get("error"):
        results.append(checks.CheckResult("work budget", checks.FAIL, budget["error"],
                                          "lengthen scan.period or lighten the program / link"))
    latency = judged = None
    if args.latency_seconds > 0:
        if not args.json:
            print(f"rtctl doctor: latency test, {args.latency_seconds:g} s at {period * 1e3:g} ms ...",
                  file=sys.stderr, flush=True)
        latency = measure_latency(period, args.latency_seconds, realtime, watchdog)
        judged = verdict(latency, budget.get("program_s", 0.0), budget.get("exchange_s", 0.0))

    statuses = [r.status for r in results] + ([judged.status] if judged else [])
    code = max(EXIT_CODES[s] for s in statuses)
    if args.json:
        print(json.dumps(report(profile, period, realtime, results, budget, latency, judged, code), indent=2))
    else:
        print(format_report(profile, period, realtime, results, budget, latency, judged, code))
    return code


def system_checks(profile, period: float, realtime: Realtime, urls: list[str]) -> list[checks.CheckResult]:
    """Every check but the latency test, on this machine."""
    vm, container = checks.detect_virt()
    results = [
        checks.kernel(),
        checks.sched_fifo(realtime.priority) if realtime.priority is not None
        else checks.CheckResult("SCHED_FIFO", checks.SKIP, "scan.realtime.priority is none"),
        checks.rtprio_limit(priority=realtime.priority or 1),
        checks.memory_lock() if realtime.lock_memory
        else checks.CheckResult("mlockall", checks.SKIP, "scan.realtime.lock_memory is false"),
        checks.memlock_limit(),
        checks.cpu_governor(),
        checks.isolated_cpus(cpu=realtime.cpu),
        checks.timer_slack(period=period, spin=realtime.spin),
        checks.virtualisation(vm=vm, container=container),
    ]
    links = profile.io.links if profile else None
    backend = profile.io.backend if profile else "sim"
    results.extend(checks.devices(links, backend, urls))
    results.append(housekeeping(profile))
    return results


def work_budget(profile, urls: list[str]) -> dict:
    """The program's compute time (median, measured on the simulated plant) and one exchange of the link.

    Returns ``{}`` without a profile; ``{"error": ...}`` when the period
    cannot carry the work.
    """
    if profile is None:
        return {}
    from rtctl.scan.runtime import build_transport, check_feasible

    sim = build_transport(profile, "sim")
    with sim:
        try:
            budget = check_feasible(profile, sim, None)
        except InfeasibleError as exc:
            return {"error": str(exc)}
    url = urls[0] if urls else profile.io.backend
    budget["link"] = url
    if url != "sim":
        try:
            budget["exchange_s"] = build_transport(profile, url).exchange_time()
        except (RtctlError, OSError, ImportError) as exc:
            budget["exchange_s"] = 0.0
            budget["link_error"] = f"{type(exc).__name__}: {exc}"
    return budget


def report(profile, period: float, realtime: Realtime, results, budget: dict, latency: LatencyResult | None,
           judged: Verdict | None, code: int) -> dict:
    """The JSON form of the doctor's findings."""
    return {
        "profile": profile.name if profile else None,
        "period_s": period,
        "realtime": {"priority": realtime.priority, "lock_memory": realtime.lock_memory, "cpu": realtime.cpu},
        "checks": [r.as_dict() for r in results],
        "budget": budget,
        "latency": None if latency is None else {
            "duration_s": latency.duration, "cycles": latency.cycles, "wake_up_us": latency.latency,
            "cycle_us": latency.cycle, "overruns_host": latency.overruns_host,
            "overruns_runtime": latency.overruns_runtime, "missed_slots": latency.missed_slots,
            "host_steal_ms": latency.host_steal_ms, "realtime": latency.realtime, "warnings": latency.warnings,
            "fault": latency.fault},
        "verdict": None if judged is None else {"status": judged.status, "grade": judged.grade,
                                                "text": judged.text, "figures": judged.figures},
        "exit_code": code,
    }


def format_report(profile, period: float, realtime: Realtime, results, budget: dict,
                  latency: LatencyResult | None, judged: Verdict | None, code: int) -> str:
    """The doctor's findings as text: one line per check, the latency table, the verdict."""
    target = f"profile {profile.name}" if profile else "no profile"
    lines = [f"rtctl doctor: {target}, scan period {period * 1e3:g} ms, SCHED_FIFO {realtime.priority}, "
             f"mlockall {'on' if realtime.lock_memory else 'off'}, CPU {realtime.cpu if realtime.cpu is not None else 'any'}"]
    width = max(len(r.name) for r in results)
    for r in results:
        lines.append(f"  {r.status:<5} {r.name:<{width}}  {r.figure}")
        if r.advice and r.status in ("warn", "fail"):
            lines.append(f"  {'':<5} {'':<{width}}  -> {r.advice}")
    if budget.get("program_s") is not None:
        link = budget.get("link", "sim")
        lines.append(f"work per cycle: program {budget['program_s'] * 1e6:.1f} µs (median, simulated plant) "
                     f"+ I/O {budget.get('exchange_s', 0.0) * 1e6:.1f} µs ({link})"
                     + (f"; link not built: {budget['link_error']}" if budget.get("link_error") else ""))
    if latency is not None:
        setup = ", ".join(latency.realtime) or "none"
        lines.append(f"latency test: {latency.duration:.1f} s, {latency.cycles} cycles at {latency.period * 1e3:g} ms, "
                     f"real-time set-up: {setup}" + (f" (refused: {'; '.join(latency.warnings)})" if latency.warnings else ""))
        lines.append(f"  {'µs':<10}{'min':>10}{'median':>10}{'p99':>10}{'p99.9':>10}{'max':>10}")
        coarse = 0.0
        for label, summary in (("wake-up", latency.latency), ("cycle", latency.cycle)):
            if summary.get("count"):
                lines.append(f"  {label:<10}" + "".join(f"{format_figure(summary, k):>10}"
                                                         for k in ("min", "median", "p99", "p99.9", "max")))
                coarse = max(coarse, *summary.get("resolution", {0: 0.0}).values())
        if coarse > FINE_HALF_US:
            lines.append("  " + COARSE_NOTE.format(coarse))
        lines.append(f"  overruns: {latency.overruns_host} host stalls, {latency.overruns_runtime} the loop's own; "
                     f"{latency.missed_slots} releases skipped"
                     + (f"; host steal time {latency.host_steal_ms:.0f} ms over all CPUs"
                        if latency.host_steal_ms is not None else ""))
    if judged is not None:
        lines.append(f"verdict ({judged.status}, {judged.grade}): {judged.text}")
    lines.append(f"exit {code} ({ {0: 'ok', 1: 'warnings', 2: 'cannot hold / failed check'}[code] })")
    return "\n".join(lines)
