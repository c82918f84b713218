"""A campaign on a loop that is not a pendulum: a tank level PI on a user's own plant and program, no machine.

The profile and its two modules are in ``tests/campaign/tank/`` (``./file.py:attribute`` references);
each test copies them to a fresh folder.
"""

import math
import shutil
from pathlib import Path

import pytest

from rtctl.campaign import metrics
from rtctl.campaign.runner import run_trial
from rtctl.campaign.spec import load_campaign
from rtctl.campaign.trials import expand, setup_of
from rtctl.errors import ConfigError

TANK = Path(__file__).parent / "tank"


@pytest.fixture
def tank(tmp_path):
    for name in ("tank.yaml", "tank_plant.py", "level_pi.py", "campaign.yaml"):
        shutil.copy(TANK / name, tmp_path / name)
    return tmp_path


def test_a_tank_campaign_records_setpoint_errors_settling_and_saturation(tank):
    campaign = load_campaign(str(tank / "campaign.yaml"))
    assert campaign.balance is None and campaign.machine is None
    trials = expand(campaign)
    assert len(trials) == 4
    rows = [run_trial(t) for t in trials]
    columns = metrics.columns(setup_of(campaign))
    assert not {"balanced", "caught_time", "fell_time"} & set(columns)
    for row in rows:
        assert row["status"] == "ok", row["reason"]
        assert set(columns) >= {k for k in row if k.startswith(("rms.", "peak.", "saturated.", "settle_time."))}
        assert row["completed"] and row["fault"] is None
        assert 0.0 < row["peak.pump_voltage"] <= 10.0
        assert row["overruns"] == 0.0 and row["io_bad_cycles"] == 0.0
        # the level starts 0.3 m below its setpoint: the RMS error is from the reference, not from 0
        assert 0.0 < row["rms.level"] < 0.3
    by_gain = {g: [r for r in rows if r["controller.proportional_gain"] == g] for g in (5.0, 20.0)}
    for row in by_gain[20.0]:
        assert row["settled"] and 0.0 < row["settle_time.level"] < 120.0
        # 20 V/m on a 0.3 m error asks for 6 V at first: inside the limits
    assert max(r["rms.level"] for r in by_gain[20.0]) < min(r["rms.level"] for r in by_gain[5.0])
    assert all(metrics.succeeded(r) == r["settled"] for r in rows)


def test_a_tolerance_never_met_is_not_settled_and_not_a_success(tank):
    spec = tank / "campaign.yaml"
    spec.write_text(spec.read_text().replace("duration: 120 s", "duration: 5 s")
                    .replace("settle: {level: 10 mm}", "settle: {level: 1 mm}"))
    campaign = load_campaign(str(spec))
    row = run_trial(expand(campaign, trials=1)[0])
    assert row["status"] == "ok" and row["completed"]
    assert not row["settled"] and math.isnan(row["settle_time.level"])
    assert not metrics.succeeded(row)
    assert metrics.headline(setup_of(campaign)) == "rms.level"


@pytest.mark.parametrize("edit, message", [
    ("settle: {level: 10 mm}", "settle: {depth: 10 mm}"),
    ("references: {level: 0.5}", "references: {flow: 0.5}"),
])
def test_a_settle_or_reference_signal_the_plant_does_not_have_is_one_line(tank, edit, message):
    spec = tank / "campaign.yaml"
    spec.write_text(spec.read_text().replace(edit, message))
    with pytest.raises(ConfigError) as error:
        load_campaign(str(spec))
    text = str(error.value)
    assert "\n" not in text and "a state of tank (level) or an input channel (level)" in text
    assert f"{spec}:" in text


def test_a_balance_test_on_a_plant_without_the_state_is_refused(tank):
    spec = tank / "campaign.yaml"
    spec.write_text(spec.read_text().replace("settle: {level: 10 mm}\n", "balance: {state: pendulum_angle}\n"))
    with pytest.raises(ConfigError, match=r"balance\.state: expected a state of tank \(level\)"):
        load_campaign(str(spec))
