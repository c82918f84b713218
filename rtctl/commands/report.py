"""``rtctl report FILE [--out DIR]``: figures and tables from a data log (``.csv`` or ``.rlog``).

Writes ``DIR/STEM-states.png`` (measured signals), ``STEM-input.png`` (the
program's outputs), ``STEM-trace.png`` (region, orders, MV ... when the
program traces any) and ``STEM-scan.png`` (per-cycle wake-up latency and
program time when recorded), with the profile's disturbances shaded, and
prints a metrics table per signal.  When the log's header names an
experiment and the profile's machine has a table for it (``log_report`` of
:mod:`rtctl.machine`), that table is printed too.

Before the tables: how the run ended (stopped and why, or the fault and its
reason, from the end marker), what the drive was sent (cycles ok, held,
safe; bad inputs by kind; overruns; the values written last), the run's
events (fault, stop, overruns, I/O holds, online changes, refusals, alarms and
who acknowledged them, see :mod:`rtctl.log.events`), and what the reader
dropped from a damaged log and why.  A file that is not a log is one
line and exit 2.
"""

from __future__ import annotations

import argparse
import math
import os

import numpy as np

from rtctl.errors import ConfigError
from rtctl.log.events import report_lines
from rtctl.log.fileformat import read as read_log_with_info
from rtctl.log.plots import log_groups, plot_log
from rtctl.log.recorder import WRITTEN
from rtctl.scan.lifecycle import CycleStatus
from rtctl.transports.base import Status

#: settling band, fraction of the step (or absolute when the signal hardly moves)
SETTLING_BAND = 0.02


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", help="a log written by 'rtctl run --log FILE' (.csv or .rlog)")
    parser.add_argument("--out", default=".", help="directory for the PNG figures (default: current)")
    parser.add_argument("--no-plots", action="store_true", help="print the tables only")


def signal_metrics(t: np.ndarray, y: np.ndarray) -> dict[str, float]:
    """Initial, final, peak |y|, overshoot %, 2 % settling time, RMS and IAE about the final value."""
    if len(y) == 0:
        return {}
    with np.errstate(invalid="ignore", over="ignore"):  # a logged NaN/inf output (a fault's cause) stays NaN/inf
        return _metrics(t, y)


def _metrics(t: np.ndarray, y: np.ndarray) -> dict[str, float]:
    initial, final = float(y[0]), float(y[-1])
    span = final - initial
    band = SETTLING_BAND * abs(span) if abs(span) > 1e-9 else SETTLING_BAND * max(float(np.max(np.abs(y))), 1e-12)
    outside = np.nonzero(np.abs(y - final) > band)[0]
    settling = float(t[outside[-1] + 1] - t[0]) if len(outside) and outside[-1] + 1 < len(t) else (
        0.0 if not len(outside) else math.nan)
    if abs(span) > 1e-9:
        peak_beyond = np.max((y - final) * np.sign(span))
        overshoot = max(0.0, float(peak_beyond) / abs(span) * 100.0)
    else:
        overshoot = math.nan
    dt = np.diff(t, prepend=t[0])
    return {"initial": initial, "final": final, "peak_abs": float(np.max(np.abs(y))),
            "overshoot_pct": overshoot, "settling_s": settling,
            "rms": float(np.sqrt(np.mean(y ** 2))), "iae": float(np.sum(np.abs(y - final) * dt))}


def format_metrics(data, info) -> str:
    units = dict(zip(info["columns"], info["units"]))
    header = f"{'signal':<22}{'unit':>6}{'initial':>11}{'final':>11}{'peak |x|':>11}{'OS %':>8}{'settle s':>10}{'RMS':>11}"
    lines = [header]
    t = data["t"]
    kinds = info.get("kinds") or {}
    scan = []
    for name in info["columns"]:
        if name in ("t", "cycle") or kinds.get(name) == "status":
            continue
        if kinds.get(name) == "scan":
            values = data[name]
            if len(values):
                factor = 1e-3 if units.get(name) == "ns" else 1e6
                scan.append(f"{name} [µs]: median {np.median(values) * factor:.1f}  p99 "
                            f"{np.percentile(values, 99) * factor:.1f}  max {np.max(values) * factor:.1f}")
            continue
        m = signal_metrics(t, data[name])
        if not m:
            continue
        factor, unit = (180.0 / math.pi, "deg") if units.get(name) == "rad" else (1.0, units.get(name, "1"))
        lines.append(f"{name:<22}{unit:>6}{m['initial'] * factor:>11.4g}{m['final'] * factor:>11.4g}"
                     f"{m['peak_abs'] * factor:>11.4g}{m['overshoot_pct']:>8.1f}{m['settling_s']:>10.3f}"
                     f"{m['rms'] * factor:>11.4g}")
    return "\n".join(lines + scan)


def experiment_table(data, info) -> str | None:
    """The machine's table for this log, when the header names an experiment it knows."""
    experiment, profile_name = info.get("experiment"), info.get("profile")
    if not isinstance(experiment, str) or not isinstance(profile_name, str) or not experiment or not profile_name:
        return None
    from rtctl.plugins import machine_of
    from rtctl.profile.loader import load_profile

    try:
        profile = load_profile(profile_name)
        machine = machine_of(profile)
    except ConfigError:
        return None
    if machine is None:
        return None
    try:
        return machine.log_report(data, info)
    except (KeyError, ValueError, IndexError) as exc:  # a log without the columns the experiment's table needs
        return f"{experiment}: no table from this log ({type(exc).__name__}: {exc})"


def run_lines(data, info) -> list[str]:
    """How the run ended, what the drive was sent, and what the reader dropped: one line each."""
    lines = []
    state, reason = info.get("state"), info.get("reason")
    if state == "fault":
        lines.append(f"ended: FAULT: {reason}")
    elif state:
        duration = info.get("duration")
        lines.append(f"ended: {state}: {reason or '?'}"
                     + (f" after {info.get('cycles')} cycles, {duration:.3f} s" if isinstance(duration, float) else ""))
    elif not info.get("complete"):
        lines.append("ended: unknown (no end marker: the run was killed or the log cut short)")
    kinds = info.get("kinds") or {}
    if "status" in data and len(data["status"]):
        codes = data["status"]
        counted = [f"{int(np.count_nonzero(codes == c))} {c.name.lower()}" for c in CycleStatus
                   if np.count_nonzero(codes == c)]
        lines.append("cycles sent: " + ", ".join(counted))
    if "io" in data:
        bad = [f"{int(np.count_nonzero(data['io'] == s))} {s.name.lower()}" for s in Status
               if s and np.count_nonzero(data["io"] == s)]
        if bad:
            lines.append("bad I/O cycles: " + ", ".join(bad))
    if "overrun" in data and np.count_nonzero(data["overrun"] > 0):
        skipped = data["overrun"][data["overrun"] > 0]
        lines.append(f"overruns: {len(skipped)} (logged on the cycle after each), {int(np.sum(skipped))} slots skipped")
    written = [name for name in info["columns"] if kinds.get(name) == "written"]
    if written and len(data["t"]):
        units = dict(zip(info["columns"], info["units"]))
        last = "  ".join(f"{name.removesuffix(WRITTEN)}={data[name][-1]:g}"
                         + (f" {units[name]}" if units.get(name, "1") != "1" else "") for name in written)
        safe = state and state != "lost"           # lost: the runtime was killed, no safe outputs were logged
        lines.append(f"written last ({'the safe outputs' if safe else 'last row'}): {last}")
    if info.get("events_logged") or info.get("events"):     # a log from before events says nothing of them
        lines += report_lines(info["events"])
    for problem in info.get("problems", ()):
        lines.append(f"log damaged: {problem}")
    return lines


def main(args: argparse.Namespace) -> int:
    data, info = read_log_with_info(args.file)
    if not args.no_plots:
        try:
            os.makedirs(args.out, exist_ok=True)
        except OSError as exc:
            raise ConfigError(f"--out {args.out}: cannot create the directory: {exc.strerror or exc}") from None
    t = data["t"]
    rows = len(t)
    duration = float(t[-1] - t[0]) if rows > 1 else 0.0
    state = "complete" if info.get("complete") else "cut short (valid up to the last flush)"
    dropped = info.get("dropped")
    period = info.get("period")
    experiment = f" / {info['experiment']}" if info.get("experiment") else ""
    print(f"{args.file}: {info.get('profile', '?')} / {info.get('controller', '?')}{experiment}: {rows} rows, "
          f"{duration:.3f} s, period {f'{period * 1e3:g} ms' if period else '?'}, {state}"
          + (f", {dropped} samples dropped" if isinstance(dropped, int) else ""))
    for line in run_lines(data, info):
        print(line)
    print(format_metrics(data, info))
    table = experiment_table(data, info)
    if table:
        print()
        print(table)
    if args.no_plots or rows == 0:
        return 0
    stem = os.path.splitext(os.path.basename(args.file))[0]
    titles = {"states": "measured signals", "input": "program outputs (input to the plant)",
              "trace": "program trace (region, orders, MV ...)", "scan": "scan: wake-up latency, program time"}
    for group, columns in log_groups(data, info).items():
        if columns:
            path = os.path.join(args.out, f"{stem}-{group}.png")
            plot_log(data, info, path, columns, title=f"{info.get('profile', '')}: {titles[group]}")
            print(f"figure written to {path}")
    return 0
