"""One trial: cached design reused bit-identically, metrics, failures recorded with their reason."""

import dataclasses
import math

import pytest

from rtctl.campaign import runner
from rtctl.campaign.size import check_memory
from rtctl.campaign.spec import load_campaign
from rtctl.campaign.trials import expand
from rtctl.log.verdict import BalanceVerdict
from rtctl.profile.schema import BalanceWatch
from rtctl.scan.runtime import build_program
from tests.machines.cp1h_cart.old_sum_rung import profile_file as old_sum_rung_profile

from .conftest import TIMING


def strip(row):
    return {k: v for k, v in row.items() if k not in TIMING}


def same(a, b):
    return all((x == y) or (isinstance(x, float) and math.isnan(x) and math.isnan(y)) for x, y in
               zip(a.values(), b.values())) and a.keys() == b.keys()


def test_rows_are_bit_identical_with_a_cached_or_a_fresh_design(quanser_spec):
    trials = expand(load_campaign(quanser_spec))
    rows = [runner.run_trial(t) for t in trials[:4]]
    again = [runner.run_trial(t) for t in trials[:4]]          # cache hits: fresh copies of the cached program
    runner._CACHE.clear()
    fresh = [runner.run_trial(t) for t in reversed(trials[:4])][::-1]
    for a, b, c in zip(rows, again, fresh):
        assert a["status"] == "ok", a["reason"]
        assert same(strip(a), strip(b)) and same(strip(a), strip(c))
    row = rows[0]
    assert row["id"] == trials[0].id and row["seed"] == trials[0].seed
    assert {"balanced", "fell_time", "rms.pendulum_angle", "peak.voltage", "saturated.voltage", "overruns",
            "io_bad_cycles", "kbm.e_theta_rms", "kbm.msv"} <= set(row)
    assert row["io_bad_cycles"] > 0                      # link.drop 1 %


def test_the_memory_estimate_designs_the_programs_the_trials_then_copy(quanser_spec, monkeypatch):
    campaign = load_campaign(quanser_spec)
    trials = expand(campaign)
    runner._CACHE.clear()
    check_memory(campaign, len(trials), 2)      # in the command, before the worker processes are forked
    designs = []
    monkeypatch.setattr(runner, "build_program", lambda *args: designs.append(args) or build_program(*args))
    rows = [runner.run_trial(t) for t in trials]
    assert {r["controller"] for r in rows} == {"lqr", "fo-lqr"} and all(r["status"] == "ok" for r in rows)
    assert designs == []                        # every trial ran a copy of the estimate's design


def test_a_bad_draw_and_the_time_limit_are_failed_rows_with_their_reason(quanser_spec):
    trial = expand(load_campaign(quanser_spec))[0]
    bad = dataclasses.replace(trial, applied=(("plant.pendulum_mass", -0.01),))
    row = runner.run_trial(bad)
    assert row["status"] == "failed" and "pendulum_mass" in row["reason"] and "expected > 0" in row["reason"]
    slow = dataclasses.replace(trial, setup=dataclasses.replace(trial.setup, time_limit=1e-9))
    row = runner.run_trial(slow)
    assert row["status"] == "failed" and row["reason"].startswith("time limit 1e-09 s exceeded")


def test_the_program_runs_on_the_perturbed_plant_but_is_designed_on_the_nominal_one(quanser_spec):
    trial = expand(load_campaign(quanser_spec))[0]
    profile, program = runner.prepared(trial)
    assert profile.plant.params == trial.setup.profile.plant.params
    plant = runner.plant_of(profile, trial).plant.params
    assert plant.pendulum_mass == dict(trial.values)["plant.pendulum_mass"] != profile.plant.params.pendulum_mass
    assert type(program) is type(build_program(profile, trial.controller))


def test_a_swing_up_trial_is_judged_from_its_catch(tmp_path):
    """cp1h-cart from hanging: caught_time is the first catch; balanced and RMS count from there."""
    spec = tmp_path / "swing.yaml"
    spec.write_text("name: swing\nprofile: cp1h-cart\ncontrollers: [default]\nduration: 8 s\ntrials: 1\nseed: 0\n"
                    "parameters:\n  initial.pendulum_angle: {value: 180 deg}\n")
    row = runner.run_trial(expand(load_campaign(str(spec)))[0])
    assert row["status"] == "ok", row["reason"]
    assert 1.0 < row["caught_time"] < 6.0 and row["balanced"] and math.isnan(row["fell_time"])
    assert row["falls"] == 0 and row["last_catch_time"] == row["caught_time"]
    assert row["rms.pendulum_angle"] < math.radians(5)           # from the catch on, not the swing-up's ~50 deg
    spec.write_text(spec.read_text().replace("duration: 8 s", "duration: 1 s"))   # ends before the catch
    row = runner.run_trial(expand(load_campaign(str(spec)))[0])
    assert math.isnan(row["caught_time"]) and not row["balanced"] and row["fell_time"] > 0.9


def _pushed(tmp_path, rate: float, duration: float, old_sum_rung: bool = False):
    """A cp1h-cart trial balanced at rest, then started at ``rate`` rad/s: (its row, its recorded run).

    ``old_sum_rung``: plc-flow's sum rung before block_span (each block on the drive's ±2 m/s; 3 rad/s fell).
    """
    spec = tmp_path / "push.yaml"
    profile = old_sum_rung_profile(tmp_path) if old_sum_rung else "cp1h-cart"
    spec.write_text(f"name: push\nprofile: {profile}\ncontrollers: [default]\nduration: {duration:g} s\ntrials: 1\n"
                    f"seed: 0\nparameters:\n  initial.pendulum_angle: {{value: 0 deg}}\n"
                    f"  initial.pendulum_rate: {{value: {rate:g}}}\n")
    trial = expand(load_campaign(str(spec)))[0]
    row = runner.run_trial(trial)
    assert row["status"] == "ok", row["reason"]
    return row, runner.simulate_trial(trial)


def _verdict_of(result):
    watch = BalanceWatch(angle="pendulum_angle", upright=0.0, region=math.radians(30.0))
    return BalanceVerdict.of_samples(watch, result.t, result.states["pendulum_angle"], fault=result.fault,
                                     period=result.profile.scan.period).result()


def test_a_fall_and_a_catch_again_are_the_verdicts_on_the_true_angle(tmp_path):
    """3 rad/s, the old sum rung: the rod goes once round and is caught again; the row counts the fall and both
    catches."""
    row, result = _pushed(tmp_path, 3.0, 4.0, old_sum_rung=True)
    verdict = _verdict_of(result)
    assert verdict["outcome"] == "balanced" and verdict["falls"] == 1
    assert row["falls"] == 1 and not row["balanced"] and row["caught_time"] == 0.0
    assert row["last_catch_time"] == verdict["last_catch_s"] and 1.3 < row["last_catch_time"] < 1.8
    assert row["fell_time"] == verdict["first_fall_s"] and 0.8 < row["fell_time"] < 1.2
    assert row["balanced_time"] == verdict["balanced_s"] == 4.0 - verdict["last_catch_s"]


def test_a_fault_ends_the_balance_in_its_own_scan(tmp_path):
    """4 rad/s: the travel guard stops the run; fell_time is the fault's scan, the last of the recorded run."""
    row, result = _pushed(tmp_path, 4.0, 3.0)
    assert row["fault"] and "travel guard" in row["fault"] and not row["balanced"] and row["falls"] == 0
    assert row["fell_time"] == result.t[-1] == _verdict_of(result)["end_s"]
    assert result.t[-1] - result.t[-2] == pytest.approx(result.profile.scan.period)   # a scan, not the stop
    assert row["balanced_time"] == result.t[-1]         # caught at 0, balanced to the fault's scan
