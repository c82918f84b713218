"""The figures of one trial, from its recorded run: one flat row of numbers (and a few labels).

For every trial:

``fault``            the runtime's fault reason, if any;
``rms.NAME``         RMS of each plant state's error from its reference (``references``,
                     default 0; the balance state: wrapped angle from upright), and of each
                     input channel the spec gives a reference (a setpoint), SI; from the
                     catch on for a pendulum;
``peak.OUTPUT``      max |applied output|, SI, for each analogue output channel;
``saturated.OUTPUT`` s the output was held at its limit: the limits stage changed
                     the command, or the applied value is at the channel's
                     largest ``limits`` magnitude (controllers that clip themselves);
``overruns``, ``missed_slots``, ``io_bad_cycles``
                     of the simulated scan (link latency longer than the period
                     overruns it; lost samples are bad I/O cycles).

A pendulum (the spec's ``balance:``, or a profile with a ``balance:`` watch) adds, from
:class:`rtctl.log.verdict.BalanceVerdict` run on the balance state (``balance.state``, the
true plant angle) with ``balance.fall_angle`` as its region (the verdict's definitions of a
catch, a fall and "balanced for": a catch stays in the band at least its 0.5 s dwell, or
starts the run, or is cut short by its end; a fall leaves the band after a catch; a fault's
scan counts):

``balanced``         no fault, the run reached its duration, caught, and no fall;
``caught_time``      s, the first catch: 0 for a trial that starts inside the band, else (a
                     swing-up) the entry of its first catch (NaN: never caught);
``last_catch_time``  s, the entry of the last catch (NaN: never caught);
``falls``            falls (caught, then left the band);
``balanced_time``    s balanced continuously: from the last catch to the end of the run (or
                     the fault), or, when the last catch fell, to that fall (0: never caught);
``fell_time``        s, the first fall; the fault's scan for a run that faulted before any
                     fall, the end of the run if never caught (NaN if balanced).

Any other loop (a tank level, a motor speed) adds instead:

``completed``        no fault and the run reached its duration;
``settle_time.NAME`` s, for each signal of the spec's ``settle:`` (state or input channel ->
                     tolerance, SI): the time after which its error from its reference stays
                     within the tolerance (NaN: never);
``settled``          completed, and every ``settle:`` signal settled.

Then the profile's machine's own columns (:meth:`rtctl.machine.Machine.trial_metrics`):
seed 000's S / MS / US score, seed 001's Table II figures, seed 002's KBMs.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from rtctl import plugins
from rtctl.log.verdict import BalanceVerdict
from rtctl.plant import build
from rtctl.profile.schema import BalanceWatch


def analogue_outputs(profile) -> list:
    """Output channels with a physical unit (pulse frequency, voltage), not direction bits."""
    return [c for c in profile.io.outputs if c.unit != "1"]


def columns(setup) -> dict[str, str]:
    """Every metric column a trial of a campaign (its :class:`~rtctl.campaign.trials.Setup`) can fill, with its type.

    Types are ``float``, ``bool`` and ``str``.
    """
    profile = setup.profile
    model = build(profile)
    if setup.balance is not None:
        out = {"balanced": "bool", "caught_time": "float", "last_catch_time": "float", "falls": "int",
               "balanced_time": "float", "fell_time": "float", "fault": "str"}
    else:
        out = {"completed": "bool", "settled": "bool", "fault": "str"}
        out.update({f"settle_time.{name}": "float" for name, _ in setup.settle})
    out.update({f"rms.{s}": "float" for s in model.state_names})
    out.update({f"rms.{name}": "float" for name, _ in setup.references if name not in model.state_names})
    for channel in analogue_outputs(profile):
        out[f"peak.{channel.name}"] = "float"
        out[f"saturated.{channel.name}"] = "float"
    out.update({"overruns": "float", "missed_slots": "float", "io_bad_cycles": "float"})
    machine = plugins.machine_of(profile)
    if machine is not None:
        out.update(machine.metric_columns(profile))
    return out


def headline(setup) -> str:
    """The column a summary ranks trials by: the balance state's RMS error, else the first referenced signal's."""
    if setup.balance is not None:
        return f"rms.{setup.balance.state}"
    names = [name for name, _ in setup.references] or [name for name, _ in setup.settle]
    if names:
        return f"rms.{names[0]}"
    model = build(setup.profile)
    return f"rms.{model.state_names[0]}"


def succeeded(row: dict) -> bool:
    """A trial that ran and met its goal: balanced (a pendulum), else settled (with ``settle:``), else completed."""
    if row["status"] != "ok":
        return False
    for goal in ("balanced", "settled", "completed"):
        if row.get(goal) is not None:
            return bool(row[goal])
    return False


def wrap(angle: np.ndarray) -> np.ndarray:
    """Angles to (-π, π]."""
    return np.angle(np.exp(1j * angle))


def trial_metrics(result, setup, controller: str) -> dict[str, Any]:
    """The row of figures of one :class:`~rtctl.scan.session.SimulationResult`."""
    profile = result.profile
    balance = setup.balance
    t = result.t
    complete = bool(result.fault is None and len(t) and t[-1] >= setup.duration - 1.5 * profile.scan.period)
    row: dict[str, Any] = {"fault": result.fault}
    if balance is not None:
        catch = _balance(row, result, balance, complete)
    else:
        catch = 0
        row["completed"] = complete
    references = dict(setup.references)
    for name, values in result.states.items():
        values = values[catch:]
        if not len(values):
            continue
        e = wrap(values - balance.upright) if balance is not None and name == balance.state \
            else values - references.get(name, 0.0)
        row[f"rms.{name}"] = float(np.sqrt(np.mean(e ** 2)))
    for name, reference in references.items():
        if name not in result.states and name in result.inputs and len(result.inputs[name][catch:]):
            e = result.inputs[name][catch:] - reference
            row[f"rms.{name}"] = float(np.sqrt(np.mean(e ** 2)))
    if balance is None:
        _settle(row, result, setup, complete)
    period = profile.scan.period
    for channel in analogue_outputs(profile):
        applied, commanded = result.applied[channel.name], result.outputs[channel.name]
        if not len(applied):
            continue
        clipped = np.abs(commanded - applied) > 1e-9 * np.maximum(1.0, np.abs(commanded))
        if channel.limits is not None:
            bound = max(abs(channel.limits[0]), abs(channel.limits[1]))
            clipped |= np.abs(applied) >= bound * (1.0 - 1e-9)
        row[f"peak.{channel.name}"] = float(np.max(np.abs(applied)))
        row[f"saturated.{channel.name}"] = float(np.count_nonzero(clipped) * period)
    stats = result.stats
    row.update(overruns=float(stats["overruns"]), missed_slots=float(stats["missed_slots"]),
               io_bad_cycles=float(stats["io_bad_cycles"]))
    machine = plugins.machine_of(profile)
    if len(t) > 1 and machine is not None:
        row.update(machine.trial_metrics(result, setup, controller))
    return row


def _balance(row: dict, result, balance, complete: bool) -> int:
    """Fill the verdict's columns (see the module docstring); returns the first catch's sample index."""
    t = result.t
    watch = BalanceWatch(angle=balance.state, upright=balance.upright, region=balance.fall_angle)
    verdict = BalanceVerdict.of_samples(watch, t, result.states[balance.state], fault=result.fault,
                                        period=result.profile.scan.period).result()
    start = float(t[0]) if len(t) else 0.0
    first, last = verdict["first_catch_s"], verdict["last_catch_s"]
    row["caught_time"] = math.nan if first is None else first - start
    row["last_catch_time"] = math.nan if last is None else last - start
    row["falls"] = verdict["falls"]
    row["balanced_time"] = verdict["balanced_s"]
    if verdict["falls"]:
        row["fell_time"] = verdict["first_fall_s"]
    elif not complete or first is None:
        row["fell_time"] = float(t[-1]) if len(t) else 0.0
    else:
        row["fell_time"] = math.nan
    row["balanced"] = bool(complete and first is not None and not verdict["falls"])
    return int(np.searchsorted(t, first)) if first is not None else len(t)


def _settle(row: dict, result, setup, complete: bool) -> None:
    """Fill ``settle_time.NAME`` per ``settle:`` signal and ``settled``."""
    references = dict(setup.references)
    t = result.t
    settled = complete
    for name, tolerance in setup.settle:
        values = result.states[name] if name in result.states else result.inputs[name]
        outside = np.nonzero(np.abs(values - references.get(name, 0.0)) > tolerance)[0]
        if not len(t) or (len(outside) and outside[-1] == len(t) - 1):
            row[f"settle_time.{name}"] = math.nan
            settled = False
        else:
            row[f"settle_time.{name}"] = float(t[outside[-1] + 1] - t[0]) if len(outside) else 0.0
    row["settled"] = bool(settled)
