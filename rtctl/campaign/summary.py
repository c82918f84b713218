"""The end of a campaign: success rate per controller, the worst cases (with the command that reruns one), figures.

A trial succeeds when it ran (``status`` ok) and balanced (a pendulum),
settled (a spec with ``settle:``) or completed (any other loop:
:func:`rtctl.campaign.metrics.succeeded`).  The worst cases of a controller are
its failed or fallen trials, earliest fall first, then the successful ones
with the largest RMS error of the headline signal (the balance state, else the
first referenced signal: :func:`rtctl.campaign.metrics.headline`).  Figures (PNG,
matplotlib from the ``plot`` extra, imported only here): success rate over
each swept parameter (grid values as they are, drawn values in equal-width
bins), one line per controller; and the distributions of the balance state's
RMS error and of each output's peak, per controller.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Iterable
from typing import Any

import numpy as np

from rtctl.campaign.metrics import analogue_outputs, headline, succeeded
from rtctl.campaign.spec import Campaign
from rtctl.campaign.trials import setup_of

BINS = 6


def rows_of(rows: Iterable[dict[str, Any]], wanted: dict[str, int]) -> list[dict[str, Any]]:
    """The rows of the campaign's current trials (``wanted``: trial id -> index; rows of other specs in the results
    are left out), one per trial (the last of its id, as the results were written), in trial order."""
    unique = {r["id"]: r for r in rows if r["id"] in wanted}
    return sorted(unique.values(), key=lambda r: wanted[r["id"]])


def format_value(name: str, value: float | None) -> str:
    """A parameter or metric for people: angles in deg, link times in ms, 4 significant digits."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if name.startswith(("initial.", "noise.", "rms.")) and "angle" in name:
        return f"{math.degrees(value):.4g} deg"
    if name.startswith("link.") and name != "link.drop":
        return f"{value * 1e3:.4g} ms"
    return f"{value:.4g}"


def table(campaign: Campaign, rows: list[dict], spec_path: str, worst: int = 3) -> str:
    """The summary text: per-controller success, then the worst cases with their rerun command."""
    balance = headline(setup_of(campaign))
    lines = [f"{'controller':<20} {'trials':>7} {'success':>8} {'rate':>7} {'failed':>7} "
             f"{'median ' + balance:>26} {'median fell at':>15}"]
    for controller in campaign.controllers:
        mine = [r for r in rows if r["controller"] == controller]
        if not mine:
            continue
        good = sum(succeeded(r) for r in mine)
        failed = sum(r["status"] == "failed" for r in mine)
        rms = [r[balance] for r in mine if r["status"] == "ok" and r.get(balance) is not None]
        fell = [r["fell_time"] for r in mine if r["status"] == "ok" and not succeeded(r)
                and r.get("fell_time") is not None and not math.isnan(r["fell_time"])]
        lines.append(f"{controller:<20} {len(mine):>7} {good:>8} {100.0 * good / len(mine):>6.1f}% {failed:>7} "
                     f"{format_value(balance, median(rms) if rms else None):>26} "
                     f"{(f'{median(fell):.3f} s' if fell else '-'):>15}")
    if not worst:
        return "\n".join(lines)
    params = [s.target for s in campaign.sweeps]
    lines += ["", "worst cases (rerun one with the command under it):"]
    for controller in campaign.controllers:
        for row in worst_cases([r for r in rows if r["controller"] == controller], balance, worst):
            if row["status"] == "failed":
                verdict = f"FAILED: {row['reason']}"
            elif not succeeded(row):
                verdict = _failure(row)
            else:
                goal = next(g for g in ("balanced", "settled", "completed") if row.get(g) is not None)
                verdict = f"{goal}, {balance} {format_value(balance, row.get(balance))}"
            values = ", ".join(f"{p} = {format_value(p, row.get(p))}" for p in params)
            lines.append(f"  {controller} trial {row['index']} (seed {row['seed']}): {verdict}; {values}")
            lines.append(f"    rtctl sim --campaign {spec_path} --trial {row['index']} --plot trial-{row['index']}.png")
    return "\n".join(lines)


def median(values: list[float]) -> float:
    """The median, as ``numpy.median`` gives it (the mean of the middle two of an even count; NaN when one is NaN),
    without ``numpy.ma``, which ``numpy.median`` imports at its first call: 9-16 ms at the end of every campaign.
    A zero median is +0.0, as numpy's mean makes it (``statistics`` keeps -0.0: the ``+ 0.0``)."""
    return math.nan if any(math.isnan(v) for v in values) else float(statistics.median(values)) + 0.0


def worst_cases(rows: list[dict], balance: str, count: int) -> list[dict]:
    def badness(row):
        if row["status"] == "failed":
            return (0, 0.0)
        if not succeeded(row):
            fell = row.get("fell_time")
            return (1, fell if fell is not None and not math.isnan(fell) else 0.0)
        return (2, -(row.get(balance) or 0.0))
    return sorted(rows, key=badness)[:count]


def _failure(row: dict) -> str:
    """Why a trial that ran did not succeed: it fell, faulted, did not settle or stopped short."""
    fault = f" ({row['fault']})" if row.get("fault") else ""
    if row.get("balanced") is not None:
        return f"fell at {row['fell_time']:.3f} s{fault}"
    if row.get("completed") and row.get("settled") is False:
        late = [k.removeprefix("settle_time.") for k, v in row.items()
                if k.startswith("settle_time.") and v is not None and math.isnan(v)]
        return f"did not settle ({', '.join(late)})"
    return f"did not complete{fault}"


def figures(campaign: Campaign, rows: list[dict], prefix: str) -> list[str]:
    """Write ``PREFIX-success.png`` and ``PREFIX-metrics.png``; returns the paths written."""
    from rtctl.log.plots import pyplot

    plt = pyplot()
    written = []
    swept = [s for s in campaign.sweeps if s.draw.kind != "value"]
    if swept:
        columns = min(3, len(swept))
        grid_rows = -(-len(swept) // columns)
        fig, axes = plt.subplots(grid_rows, columns, figsize=(4.2 * columns, 3.2 * grid_rows + 0.4), squeeze=False)
        for ax in axes.flat[len(swept):]:
            ax.set_visible(False)
        for ax, sweep in zip(axes.flat, swept):
            for controller in campaign.controllers:
                mine = [r for r in rows if r["controller"] == controller and r.get(sweep.target) is not None]
                x, rate = success_curve(mine, sweep.target, grid=sweep.draw.kind == "grid")
                ax.plot(x, rate, marker="o", linewidth=1.2, label=controller)
            linked = sweep.scales != ((sweep.target, 1.0),)
            ax.set_xlabel(f"{sweep.target} [factor on nominal]" if linked else _axis_label(sweep.target))
            ax.set_ylabel("success rate [%]")
            ax.set_ylim(-5, 105)
            ax.grid(True, linewidth=0.3)
        axes[0, 0].legend(fontsize=8)
        fig.suptitle(f"{campaign.spec.name}: success rate over each swept parameter ({len(rows)} trials)",
                     fontsize=10)
        fig.tight_layout()
        path = f"{prefix}-success.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        written.append(path)
    names = [headline(setup_of(campaign))] + [f"peak.{c.name}" for c in analogue_outputs(campaign.profile)]
    fig, axes = plt.subplots(1, len(names), figsize=(4.2 * len(names), 3.4), squeeze=False)
    for ax, name in zip(axes[0], names):
        for controller in campaign.controllers:
            values = [r[name] for r in rows if r["controller"] == controller and r["status"] == "ok"
                      and r.get(name) is not None and not math.isnan(r[name])]
            if values:
                shown = np.degrees(values) if "angle" in name else np.asarray(values)
                ax.hist(shown, bins=20, histtype="step", linewidth=1.2, label=controller)
        ax.set_xlabel(f"{name} [{'deg' if 'angle' in name else 'SI'}]")
        ax.set_ylabel("trials")
        ax.grid(True, linewidth=0.3)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(f"{campaign.spec.name}: metric distributions", fontsize=10)
    fig.tight_layout()
    path = f"{prefix}-metrics.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    written.append(path)
    return written


def success_curve(rows: list[dict], target: str, grid: bool) -> tuple[list[float], list[float]]:
    """(x, success rate %) of ``rows`` over ``target``: per grid value, or in ``BINS`` equal-width bins."""
    if not rows:
        return [], []
    values = np.array([r[target] for r in rows], dtype=float)
    ok = np.array([succeeded(r) for r in rows], dtype=float)
    if grid:
        centres = sorted(set(values.tolist()))
        groups = [values == c for c in centres]
    else:
        edges = np.linspace(values.min(), values.max(), BINS + 1)
        index = np.clip(np.digitize(values, edges[1:-1]), 0, BINS - 1)
        centres = (0.5 * (edges[:-1] + edges[1:])).tolist()
        groups = [index == k for k in range(BINS)]
    x, rate = [], []
    for centre, members in zip(centres, groups):
        if members.any():
            x.append(_axis_value(target, centre))
            rate.append(100.0 * ok[members].mean())
    return x, rate


def _axis_value(target: str, value: float) -> float:
    if "angle" in target and target.startswith(("initial.", "noise.")):
        return math.degrees(value)
    if target.startswith("link.") and target != "link.drop":
        return value * 1e3
    return value


def _axis_label(target: str) -> str:
    if "angle" in target and target.startswith(("initial.", "noise.")):
        return f"{target} [deg]"
    if target.startswith("link.") and target != "link.drop":
        return f"{target} [ms]"
    return f"{target} [SI]"
