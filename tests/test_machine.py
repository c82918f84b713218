"""The machine contract: the seed machines on the rtctl.machines door, and a user's machine by a ./file.py reference."""

import json
import shutil
from pathlib import Path

import pytest

from rtctl import plugins
from rtctl.api import Machine
from rtctl.campaign import metrics
from rtctl.campaign.spec import load_campaign
from rtctl.campaign.trials import setup_of
from rtctl.cli import main
from rtctl.plugins import machine_of
from rtctl.profile.loader import load_profile

MINIMAL = Path(__file__).parent / "data" / "minimal.yaml"

RIG = '''\
from rtctl.api import ExperimentResult, Machine


class Rig(Machine):
    """A user's rig: one experiment that reads the profile, and a design report."""

    name = "rig"

    @property
    def experiments(self):
        return {"hello": "says which plant it runs on"}

    def run(self, profile, name, controllers, options):
        return ExperimentResult(f"{name} on {profile.plant.model}", f"seed {options.seed}", {"seed": options.seed})

    def report(self, profile):
        return {"controllers": sorted(profile.controllers)}

    def format_report(self, report):
        return "controllers: " + ", ".join(report["controllers"])


NOT_A_MACHINE = {"experiments": {}}
'''


@pytest.fixture
def rig(tmp_path):
    (tmp_path / "rig.py").write_text(RIG)
    text = MINIMAL.read_text()
    (tmp_path / "rig.yaml").write_text(text.replace("scan:", "machine: ./rig.py:Rig\nscan:", 1))
    return tmp_path


def test_the_seed_machines_are_built_in_entry_points_of_the_contract():
    found = {p.name: p for p in plugins.available("machine")}
    assert {"cp1h-cart", "quanser-rip", "gobilda-cart"} <= set(found)
    for name in ("cp1h-cart", "quanser-rip", "gobilda-cart"):
        assert found[name].origin == "built-in"
        profile = load_profile(name)
        machine = machine_of(profile)
        assert isinstance(machine, Machine) and machine.name == name == profile.machine
        assert machine.experiments and found[name].summary()


@pytest.mark.parametrize("spec, columns", [
    ("cp1h-cart-swing-up", {"score", "amplitude_deg", "balanced"}),
    ("gobilda-cart-motor-error", {"t2.t_settle_x", "t2.mean_power", "t1_objectives_met", "balanced"}),
    ("quanser-rip-friction-latency", {"kbm.e_theta_rms", "kbm.v_peak", "balanced"}),
])
def test_a_seed_campaign_has_its_machine_columns(spec, columns):
    campaign = load_campaign(str(Path(__file__).parent.parent / "campaigns" / f"{spec}.yaml"))
    assert columns <= set(metrics.columns(setup_of(campaign)))


def test_a_users_machine_by_file_reference_runs_sim_and_design(rig, capsys):
    profile = str(rig / "rig.yaml")
    assert main(["sim", "--profile", profile, "--list"]) == 0
    assert capsys.readouterr().out.split() == ["hello", "says", "which", "plant", "it", "runs", "on"]
    assert main(["sim", "--profile", profile, "--all", "--seed", "4"]) == 0
    out = capsys.readouterr().out
    assert "hello on rotary-pendulum" in out and "seed 4" in out
    assert main(["design", "--profile", profile]) == 0
    assert capsys.readouterr().out.strip() == "controllers: stand-in"
    assert main(["design", "--profile", profile, "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == {"controllers": ["stand-in"]}


def test_a_machine_hook_it_does_not_have_is_one_line_and_exit_2(rig, capsys):
    assert main(["tune", "--profile", str(rig / "rig.yaml"), "--controller", "stand-in", "--inline"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "machine 'rig' has no tuning procedure" in err


def test_a_reference_to_something_not_a_machine_is_one_line_naming_the_profile_line(rig, capsys):
    path = rig / "rig.yaml"
    path.write_text(path.read_text().replace("./rig.py:Rig", "./rig.py:NOT_A_MACHINE"))
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert f"{path}:3: machine: machine './rig.py:NOT_A_MACHINE': expected a Machine" in err


def test_a_profile_naming_no_machine_says_what_needs_one(tmp_path, capsys):
    shutil.copy(MINIMAL, tmp_path / "plain.yaml")
    assert main(["sim", "--profile", str(tmp_path / "plain.yaml"), "--list"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "names no machine (the 'machine:' key), which rtctl sim" in err
    assert main(["design", "--profile", str(tmp_path / "plain.yaml")]) == 2
    assert "which rtctl design" in capsys.readouterr().err
