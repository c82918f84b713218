"""Figures like the seeds' (states, input, region/orders, disturbances) from runs or logs.

matplotlib is an optional extra (``pip install 'rtctl[plot]'``); it is imported
only when a figure is drawn, on the Agg backend (no display needed).  Angles
(SI dimension ``rad``) are drawn in degrees, as the seeds draw them.

* :func:`plot_results` -- ``SimulationResult``s of ``rtctl sim --plot``: one
  row per plant state, the applied input(s), the program's trace signals
  (region, orders beta/gamma, MV ...) and the profile's disturbances, each
  run a line;
* :func:`plot_log` -- the same from a data log (``rtctl report``): measured
  inputs, outputs, trace signals, per group or all in one figure.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from rtctl.errors import ConfigError

#: most rows per figure; further signals are left out (and named in the title)
MAX_ROWS = 12


def pyplot():
    """matplotlib.pyplot on the Agg backend, or a one-line ConfigError when matplotlib is missing."""
    try:
        import matplotlib
    except ImportError:
        raise ConfigError("plots need matplotlib: pip install 'rtctl[plot]'") from None
    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _display(values: np.ndarray, unit: str) -> tuple[np.ndarray, str]:
    if unit == "rad":
        return np.degrees(values), "deg"
    if unit == "rad/s":
        return np.degrees(values), "deg/s"
    return values, unit


def _figure(rows: Sequence[tuple[str, str, list[tuple[str, np.ndarray, np.ndarray]]]], title: str,
            path: str, spans: Sequence[tuple[float, float, str]] = ()) -> str:
    """Draw ``rows`` of (label, unit, [(legend, t, y), ...]) stacked on a shared time axis."""
    plt = pyplot()
    shown = list(rows[:MAX_ROWS])
    if len(rows) > MAX_ROWS:
        title += f"  (+{len(rows) - MAX_ROWS} more signals not shown)"
    fig, axes = plt.subplots(len(shown) or 1, 1, sharex=True, figsize=(9.0, 1.9 * max(len(shown), 1) + 0.8),
                             squeeze=False)
    for ax, (label, unit, lines) in zip(axes[:, 0], shown):
        for legend, t, y in lines:
            values, shown_unit = _display(np.asarray(y, dtype=float), unit)
            ax.plot(t, values, linewidth=1.0, label=legend)
        ax.set_ylabel(f"{label}\n[{_display(np.zeros(1), unit)[1]}]" if unit != "1" else label, fontsize=8)
        for start, end, name in spans:
            ax.axvspan(start, end, color="tab:red", alpha=0.12, linewidth=0)
        ax.grid(True, linewidth=0.3)
        ax.tick_params(labelsize=8)
        if len(lines) > 1:
            ax.legend(fontsize=7, loc="upper right")
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 1.0 - 0.35 / fig.get_figheight()))
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def disturbance_spans(disturbances, duration: float) -> list[tuple[float, float, str]]:
    """(start, end, label) intervals of pulse/step/sine disturbances up to ``duration``, for shading."""
    spans = []
    for d in disturbances or ():
        end = duration if d.end is None else min(d.end, duration)
        if d.kind == "pulse":
            start = d.start
            while start < end:
                spans.append((start, min(start + d.width, end), f"{d.kind} {d.target}"))
                if d.interval <= 0:
                    break
                start += d.interval
        elif d.kind in ("step", "sine"):
            spans.append((d.start, end, f"{d.kind} {d.target}"))
        else:
            spans.append((d.start, d.start + duration * 2e-3, f"{d.kind} {d.target}"))
    return spans


def plot_results(series: Mapping[str, object], path: str, title: str | None = None) -> str:
    """One PNG of simulation runs: states, applied inputs, trace signals; disturbances shaded.

    Parameters
    ----------
    series
        Label -> :class:`rtctl.scan.session.SimulationResult`.
    path
        PNG file to write.
    """
    if not series:
        raise ConfigError("plot_results: no runs to plot")
    first = next(iter(series.values()))
    profile = first.profile
    state_units = _state_units(profile)
    output_units = {c.name: c.unit for c in profile.io.outputs}
    rows: list = []
    for name in first.states:
        rows.append((name, state_units.get(name, "1"), [(k, r.t, r.states[name]) for k, r in series.items()]))
    for name in first.applied:
        rows.append((name, output_units.get(name, "1"),
                     [(k, r.t, r.applied[name]) for k, r in series.items() if name in r.applied]))
    trace_names = []
    for run in series.values():
        trace_names += [n for n in run.trace if n not in trace_names]
    for name in trace_names:
        units = dict(getattr(first.program, "trace_units", {}) or {})
        rows.append((name, units.get(name, "1"),
                     [(k, r.t, r.trace[name]) for k, r in series.items() if name in r.trace]))
    duration = max(float(r.t[-1]) if len(r.t) else 0.0 for r in series.values())
    disturbances = getattr(first, "disturbances", None) or (profile.plant.disturbances if profile.plant else ())
    faults = [f"{k}: {r.fault}" for k, r in series.items() if r.fault]
    heading = title or f"{profile.name}: {', '.join(series)}"
    if faults:
        heading += "\nfault " + "; ".join(faults)
    return _figure(rows, heading, path, disturbance_spans(disturbances, duration))


def _state_units(profile) -> dict[str, str]:
    """SI dimension of each plant state: from the matching channel, else from the state's name."""
    units = {c.source: c.unit for c in profile.io.inputs}
    units.update({c.name: c.unit for c in profile.io.inputs})
    if profile.plant is None:
        return units
    from rtctl.plant import build

    for name in build(profile).state_names:
        if name not in units:
            if name.endswith("_rate"):
                units[name] = "rad/s"
            elif name.endswith("angle"):
                units[name] = "rad"
            elif name.endswith("_velocity"):
                units[name] = "m/s"
            elif name.endswith("position"):
                units[name] = "m"
    return units


def log_groups(data: Mapping[str, np.ndarray], info: Mapping) -> dict[str, list[str]]:
    """The log's columns by figure: ``states`` (measured inputs), ``input`` (outputs), ``trace``, ``scan``."""
    groups = {"states": [], "input": [], "trace": [], "scan": []}
    kinds = info.get("kinds") or {}
    for name in info["columns"]:
        if name in ("t", "cycle"):
            continue
        kind = kinds.get(name)
        if kind == "input":
            groups["states"].append(name)
        elif kind in ("output", "written"):
            groups["input"].append(name)
        elif kind in ("scan", "status"):
            groups["scan"].append(name)
        else:
            groups["trace"].append(name)
    return groups


def plot_log(data: Mapping[str, np.ndarray], info: Mapping, path: str,
             columns: Sequence[str] | None = None, title: str | None = None) -> str:
    """One PNG of a log's ``columns`` (default all but ``t`` and ``cycle``) against time."""
    units = dict(zip(info["columns"], info["units"]))
    names = [c for c in (columns or info["columns"]) if c not in ("t", "cycle")]
    t = data["t"]
    rows = [(n, units.get(n, "1"), [(n, t, data[n])]) for n in names]
    heading = title or f"{info.get('profile', '')} {info.get('experiment') or ''}".strip() or "rtctl log"
    if not info.get("complete", True):
        heading += "  (log cut short: valid up to the last flush)"
    duration = float(t[-1]) if len(t) else 0.0
    return _figure(rows, heading, path, disturbance_spans(logged_disturbances(info), duration))


def run_figure(log_path: str, profile) -> str:
    """The figure of a ``rtctl run --log`` log, as ``STEM.png`` beside it.

    What a person watches: the profile's ``status:`` figures as the live
    status shows them (angle in degrees from upright, position in mm, the
    signed pulse frequency, the region ...); for a profile without them, its
    ``balance:`` channels, a ``region`` trace and the outputs.
    """
    import os

    from rtctl.log.recorder import log_info, read_log
    from rtctl.log.status import shown_series

    data, info = read_log(log_path), log_info(log_path)
    path = os.path.splitext(log_path)[0] + ".png"
    title = f"{info.get('profile', profile.name)} / {info.get('controller', '')}: {os.path.basename(log_path)}"
    rows = [row for row in (shown_series(field, profile, data) for field in profile.status) if row is not None]
    if not rows:
        names = [n for n in (profile.balance.angle, profile.balance.position) if n] if profile.balance else []
        names += ["region"] + [c.name for c in profile.io.outputs]
        return plot_log(data, info, path, [n for n in names if n in data] or None, title=title)
    t = data["t"]
    duration = float(t[-1]) if len(t) else 0.0
    return _figure([(label, unit, [(label, t, y)]) for label, unit, y in rows], title, path,
                   disturbance_spans(logged_disturbances(info), duration))


def logged_disturbances(info: Mapping) -> list:
    """The profile's disturbances as the recorder wrote them into the log header."""
    from rtctl.profile.schema import Disturbance

    return [Disturbance(**d) for d in info.get("disturbances", ())]


def png_size(path: str) -> tuple[int, int]:
    """(width, height) in pixels from a PNG file's IHDR chunk."""
    with open(path, "rb") as handle:
        head = handle.read(24)
    if head[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError(f"{path}: not a PNG file")
    return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")


__all__ = ["plot_results", "plot_log", "run_figure", "log_groups", "disturbance_spans", "png_size", "pyplot"]
