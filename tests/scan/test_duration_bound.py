"""A recorded run is bounded in cycles; a longer duration is one line and exit 2 before the run (issue 24, item 2)."""

from __future__ import annotations

import pytest

from rtctl.errors import ConfigError
from rtctl.profile.loader import load_profile
from rtctl.scan import session
from tests import fuzzing

#: a bound of 100 cycles: 0.1 s at quanser-rip's 1 ms scan (the real one, 1 000 000 cycles, is 1000 s)
SMALL = 100


@pytest.fixture
def small_bound(monkeypatch):
    monkeypatch.setattr(session, "MAX_RECORDED_CYCLES", SMALL)


def test_simulate_refuses_a_run_the_recorder_cannot_hold(small_bound):
    profile = load_profile("quanser-rip")
    with pytest.raises(ConfigError, match=r"duration: expected at most 0\.1 s \(a recorded run holds 100 cycles "
                                          r"of the 1 ms scan\), found 0\.2 s"):
        session.simulate(profile, duration=0.2)
    assert len(session.simulate(profile, duration=0.05).t) == 50   # within the bound: runs


def test_sim_duration_past_the_bound_is_one_line_before_the_experiment(small_bound):
    outcome = fuzzing.call(["sim", "--profile", "quanser-rip", "--experiment", "2", "--duration", "0.2"])
    assert outcome.code == 2 and outcome.out == "" and outcome.crash is None
    assert outcome.err == ("rtctl sim: error: --duration: expected at most 0.1 s (a recorded run holds 100 cycles "
                           "of the 1 ms scan), found 0.2 s\n")


def test_campaign_duration_past_the_bound_is_one_line_at_its_key(small_bound, tmp_path):
    spec = tmp_path / "long.yaml"
    spec.write_text('name: long\nprofile: quanser-rip\ncontrollers: [lqr]\nduration: 1e9 s\nexperiment: "2"\n')
    outcome = fuzzing.call(["campaign", str(spec), "--inline", "--output", str(tmp_path / "r.parquet")])
    assert outcome.code == 2 and outcome.crash is None and outcome.err.count("\n") == 1
    assert f"{spec}:4: duration: expected at most 0.1 s (a recorded run holds 100 cycles" in outcome.err
    assert "found <1000000000 s>" in outcome.err and not (tmp_path / "r.parquet").exists()


def test_tune_duration_past_the_bound_is_one_line_before_any_trial(small_bound):
    outcome = fuzzing.call(["tune", "--profile", "quanser-rip", "--controller", "lqr", "--duration", "0.2", "--inline"])
    assert outcome.code == 2 and outcome.out == "" and outcome.crash is None
    assert outcome.err == ("rtctl tune: error: --duration: expected at most 0.1 s (a recorded run holds 100 cycles "
                           "of the 1 ms scan), found 0.2 s\n")
