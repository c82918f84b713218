"""``rtctl run --profile NAME``: the controller in real time on the profile's I/O.

Runs until Ctrl-C, SIGTERM or ``--duration``; shows a live status line; ends
with the statistics table and the outputs it left (the safe outputs).
The last line says whether the drive confirmed the disable at close (links
with a drive to disable); one that did not is the warning ``disable not
confirmed``, and exit 4 when its last reply still said enabled.
The logger, the status line, the HMI server and the dashboard run in a
housekeeping process of their own (:mod:`rtctl.scan.handoff`); the scan
process runs the scan alone.
Exit 0 after a stop, 4 after a fault (with the reason) or a drive left enabled, 5 when the
housekeeping process was lost during the run (``scan.housekeeping_lost``), 2 for bad input
(profile, flags, output paths, everything :func:`rtctl.scan.preflight.preflight`
checks: all before anything starts), 3 when the link could not be opened.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
from typing import TYPE_CHECKING

from rtctl.errors import HOUSEKEEPING_LOST_EXIT, ConfigError, RuntimeFault
from rtctl.log.settle import SettleVerdict
from rtctl.log.verdict import BalanceVerdict
from rtctl.plant import require
from rtctl.profile.loader import load_profile, merge_overrides, read_override
from rtctl.scan.lifecycle import State
from rtctl.commands.arguments import check_writable, seconds
from rtctl.scan.preflight import preflight
from rtctl.scan.runtime import build_executor, check_feasible
from rtctl.scan.stats import format_summary

if TYPE_CHECKING:
    from rtctl.retain.store import RetainStore
    from rtctl.scan.handoff import Handoff


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--profile", required=True, help="profile name (firmware_profiles/NAME.yaml) or path")
    parser.add_argument("--controller", help="one of the profile's controllers (default: the profile's)")
    parser.add_argument("--override", metavar="FILE", help="YAML merged over the profile (e.g. from rtctl tune)")
    parser.add_argument("--duration", type=seconds, help="stop after this many seconds of scan time")
    parser.add_argument("--fast", action="store_true", help="simulated clock: as fast as possible (needs --duration)")
    parser.add_argument("--io", metavar="URL", help="I/O backend instead of the profile's io.backend")
    parser.add_argument("--no-status", action="store_true", help="no live status line")
    parser.add_argument("--no-rt", action="store_true", help="skip SCHED_FIFO, mlockall and CPU pinning")
    parser.add_argument("--priority", type=int, help="SCHED_FIFO priority 1-99 (over scan.realtime.priority)")
    parser.add_argument("--cpu", type=int, help="pin the scan thread to this CPU (over scan.realtime.cpu)")
    parser.add_argument("--no-mlock", action="store_true", help="do not mlockall")
    parser.add_argument("--gc", choices=("freeze", "disable", "normal"), help="garbage-collector mode during the run")
    parser.add_argument("--seed", type=int, help="sensor-noise seed of the simulated plant")
    parser.add_argument("--stats-json", metavar="FILE", help="also write the statistics and final outputs as JSON")
    parser.add_argument("--log", metavar="FILE", help="record every cycle to FILE (.csv or .rlog)")
    parser.add_argument("--no-hmi", action="store_true",
                        help="do not start the profile's Modbus TCP (HMI) server (never started with --fast)")
    parser.add_argument("--no-retain", action="store_true",
                        help="neither read nor write the profile's retain file (start from the profile's values)")
    parser.add_argument("--web", metavar="[HOST:]PORT", type=_web_address,
                        help="serve the web dashboard (default host: the profile's web.bind, else 127.0.0.1)")
    parser.add_argument("--web-linger", metavar="SECONDS", type=float, default=None,
                        help="after the run ends, keep serving the dashboard's final state and history "
                             "read-only this long (default: the profile's web.linger, 5 s)")


def _web_address(text: str) -> tuple[str | None, int]:
    from rtctl.web.address import parse_web_address

    try:
        return parse_web_address(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def main(args: argparse.Namespace) -> int:
    if args.fast and args.duration is None:
        raise ConfigError("--fast needs --duration (the simulated clock would run forever)")
    if args.log:
        from rtctl.log.fileformat import format_of   # the log's modules: only for a run that records one

        format_of(args.log)
        check_writable("--log", args.log)
    if args.stats_json:
        check_writable("--stats-json", args.stats_json)
    overrides = merge_overrides(read_override(args.override) if args.override else None, _realtime_overrides(args),
                                _web_overrides(args))
    profile = load_profile(args.profile, overrides)
    if args.fast:
        require(profile, "rtctl run --fast")
    sim_options = {"seed": args.seed} if args.seed is not None else {}
    checked = preflight(profile, args.controller, args.io, hmi=not args.no_hmi, log=bool(args.log),
                        sim_options=sim_options)
    program, transport = checked.program, checked.transport
    warnings: list[str] = []
    retain = _retain_store(profile, args, program)
    retained = retain.restore(program) if retain is not None else None

    def warn(message: str) -> None:
        warnings.append(message)
        sys.stderr.write(f"rtctl run: warning: {message}\n")

    with transport:
        for message in getattr(transport, "warnings", ()):
            warn(message)
        budget = None if args.fast else check_feasible(profile, transport, args.controller)
        verdict = BalanceVerdict.for_profile(profile) or SettleVerdict.for_profile(profile)
        link = _handoff(profile, args, retain)
        housekeepers = ([link] if link else []) + ([verdict] if verdict else [])
        executor = build_executor(profile, program, transport, simulated=args.fast, duration_s=args.duration,
                                  realtime=not args.no_rt, warn=warn, housekeepers=housekeepers,
                                  retained=retained)
        # kept until the process exits: a SIGTERM during shutdown must not kill the final report
        _install_signals(executor)
        _print_start(profile, program, transport, budget, args)
        state = executor.run()
    if retain is not None:
        retain.save(program, executor.cycle, state.value)
    lost = link.lost if link is not None else None
    if lost is not None:
        warn(f"housekeeping lost: {lost} (scan.housekeeping_lost: {profile.scan.housekeeping_lost})")
    shutdown = getattr(transport, "shutdown", None)   # a user transport may predate it
    if shutdown is not None and not shutdown.confirmed:
        warn(f"disable not confirmed: {shutdown.text}")
    summary = executor.stats.summary()
    print(format_summary(summary, profile.scan.period))
    program_summary = program.run_summary()
    if program_summary:
        print("program: " + "  ".join(f"{key} {value}" for key, value in program_summary.items()))
    outputs = "  ".join(f"{name}={value:g}" for name, value in zip(executor.image.output_names, executor.applied))
    print(f"{state.value}: {executor.fault_reason or executor.stop_reason}; outputs left at the safe state: {outputs}")
    if executor.realtime_applied:
        print(f"real-time set-up: {', '.join(executor.realtime_applied)}")
    reported = link.reported if link is not None else {}
    if "log" in reported:
        log = reported["log"]
        print(f"log: {log['rows']} rows written to {log['path']}, {log['dropped']} samples dropped")
    if "hmi" in reported:
        hmi = reported["hmi"]
        codes = ", ".join(f"exception {code}: {n}" for code, n in hmi["refused_by_code"].items())
        print(f"hmi: {hmi['changes']} changes applied, {hmi['refused']} requests refused"
              f"{f' ({codes})' if codes else ''}, {hmi['connections_refused']} connections refused")
    if "web" in reported:
        print(_web_line(reported["web"]))
    io_status = _io_status(transport)
    print("I/O: " + "  ".join(f"{name}={count}" for name, count in io_status.items()))
    if verdict is not None:
        verdict.fault = executor.fault_reason if state is State.FAULT else None
        print(f"verdict: {verdict.text()}")
    if args.log and lost is None:
        _print_log_figure(args.log, profile)
    if args.stats_json:
        _write_stats(args.stats_json, {
            "state": state.value, "fault": executor.fault_reason, "stop": executor.stop_reason, "stats": summary,
            "latency_bins": executor.stats.latency.bins(),
            "program": program_summary, "safe_outputs": dict(zip(executor.image.output_names, executor.applied)),
            "raw_written": list(executor.image.raw_outputs), "warnings": warnings,
            "realtime": executor.realtime_applied, "budget": budget, "io_status": io_status,
            "verdict": verdict.result() if verdict is not None else None,
            "hmi": reported.get("hmi"), "web": reported.get("web"),
            "retain": _retain_figures(retain, reported.get("retain")), "housekeeping_lost": lost,
            "disable": None if shutdown is None else {"confirmed": shutdown.confirmed, "enabled": shutdown.enabled,
                                                      "text": shutdown.text}})
    if shutdown is not None:
        print(f"disable: {shutdown.text}", flush=True)
    if state is State.FAULT:
        raise RuntimeFault(executor.fault_reason)
    if shutdown is not None and shutdown.enabled:
        raise RuntimeFault(f"the drive is still enabled after the run: {shutdown.text}")
    if lost is not None:
        return HOUSEKEEPING_LOST_EXIT
    return 0


def _web_line(web: dict) -> str:
    """The dashboard's totals at the end of the run: changes, and refusals, busy answers, errors apart."""
    statuses = ", ".join(f"{status}: {n}" for status, n in web["by_status"].items())
    parts = [f"HTTP {statuses}"] if statuses else []
    if web["streams_refused"]:
        parts.append(f"event streams refused a live slot: {web['streams_refused']}")
    detail = f" ({'; '.join(parts)})" if parts else ""
    return (f"web: {web['changes']} changes applied, {web['refused']} requests refused, {web['busy']} busy answers, "
            f"{web['errors']} errors{detail}")


def _say(line: str) -> None:
    """One line on stderr (retain messages; from the bridges' threads too)."""
    sys.stderr.write(line + "\n")
    sys.stderr.flush()


def _write_stats(path: str, figures: dict) -> None:
    """Write --stats-json; a failure now (disk full) is one line on stderr and leaves the run's exit code."""
    try:
        with open(path, "w", encoding="utf-8") as handle:
            json.dump(figures, handle, indent=2)
    except OSError as exc:
        sys.stderr.write(f"rtctl run: warning: --stats-json {path}: not written: {exc.strerror or exc}\n")


def _retain_store(profile, args, program) -> RetainStore | None:
    """The run's retain store (:meth:`RetainStore.for_run`); rtctl.retain is imported only for a ``retain`` section."""
    if profile.retain is None:
        return None
    from rtctl.retain.store import RetainStore

    return RetainStore.for_run(profile, args.controller or profile.controller, program, enabled=not args.no_retain,
                               write=not args.fast, say=_say)


def _handoff(profile, args, retain) -> Handoff | None:
    """The housekeeping process of this run (logger, status line, HMI server, dashboard), or None without them.

    The HMI server runs with real-time runs only: on the simulated clock
    (``--fast``) scan time runs many times faster than an operator's, and the
    run ends before a client could connect.
    """
    options = {"log": args.log, "controller": args.controller or profile.controller,
               "hmi": profile.hmi is not None and not args.no_hmi and not args.fast,
               "status": not (args.no_status or args.fast),
               "retain": retain is not None and retain.write,
               "linger": profile.web.linger if profile.web is not None else 0.0}
    if not (options["log"] or options["hmi"] or options["status"] or profile.web is not None):
        return None
    from rtctl.scan.handoff import Handoff   # multiprocessing, sockets, shared memory: only with a housekeeper

    return Handoff(profile, options, profile.scan.housekeeping_lost)


def _retain_figures(retain, online: dict | None) -> dict | None:
    """The retain file's figures: the scan process's (restore, the stop's write) and the online changes' writes."""
    if retain is None:
        return None
    figures = retain.figures()
    if online:
        figures["writes"] += online["writes"]
        figures["failures"] += online["failures"]
    return figures


def _print_log_figure(log_path: str, profile) -> None:
    """Draw the log's figure beside it and print its path; without matplotlib, say how to get it."""
    from rtctl.log.plots import pyplot, run_figure

    try:
        pyplot()
    except ConfigError:
        print(f"figure: not drawn, matplotlib is not installed: pip install 'rtctl[plot]', "
              f"then rtctl report {log_path}")
        return
    print(f"figure: {run_figure(log_path, profile)}")


def _web_overrides(args: argparse.Namespace) -> dict | None:
    """``--web [HOST:]PORT`` as a profile override of the web section (created when the profile has none)."""
    if args.web is None:
        if args.web_linger is not None:
            raise ConfigError("--web-linger: expected --web [HOST:]PORT beside it (use the profile's web.linger "
                              f"for a profile's own web section), found --web-linger {args.web_linger:g} alone")
        return None
    host, port = args.web
    linger = {"linger": args.web_linger} if args.web_linger is not None else {}
    return {"web": {"port": port, **({"bind": host} if host is not None else {}), **linger}}


def _realtime_overrides(args: argparse.Namespace) -> dict | None:
    """CLI real-time options as a profile override, so the loader range-checks them too."""
    realtime = {key: value for key, value in (("priority", args.priority), ("cpu", args.cpu), ("gc", args.gc))
                if value is not None}
    if args.no_mlock:
        realtime["lock_memory"] = False
    return {"scan": {"realtime": realtime}} if realtime else None


def _io_status(transport) -> dict[str, int]:
    """Reads and writes per transport Status (ok, timeout, crc_error, ...), the ones that occurred."""
    from rtctl.transports.base import Status

    counts = {Status(i).name.lower(): n for i, n in enumerate(transport.counts) if n}
    late = getattr(transport, "late", 0)
    if late:
        counts["late"] = late   # replies discarded because their request had timed out (not reads or writes)
    return counts


def _print_start(profile, program, transport, budget, args) -> None:
    clock = "simulated clock" if args.fast else "real time"
    line = (f"rtctl run: {profile.name} / {args.controller or profile.controller} ({program.summary}) on "
            f"{transport.describe()}, period {profile.scan.period * 1e3:g} ms, {clock}")
    if budget:
        line += (f"; budget: program {budget['program_s'] * 1e6:.1f} µs + I/O {budget['exchange_s'] * 1e6:.1f} µs "
                 f"of {budget['period_s'] * 1e6:.0f} µs")
    print(line, flush=True)


def _install_signals(executor) -> None:
    for signum, name in ((signal.SIGINT, "SIGINT (Ctrl-C)"), (signal.SIGTERM, "SIGTERM")):
        signal.signal(signum, lambda *_, _name=name: executor.request_stop(_name))


