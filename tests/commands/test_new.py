"""rtctl new: each template, straight after it is written in a fresh folder, runs, passes HIL, tests and campaigns."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from rtctl.campaign.spec import CampaignSpec
from rtctl.templates import TEMPLATES

RTCTL = [sys.executable, "-m", "rtctl"]
#: campaigns on a loop that is not a pendulum (settle: / references:) come with the machines branch's spec
SETTLE_CAMPAIGNS = "settle" in {f.name for f in dataclasses.fields(CampaignSpec)}


def rtctl(*args: str, cwd: Path, timeout: float = 120.0) -> subprocess.CompletedProcess:
    return subprocess.run([*RTCTL, *args], cwd=cwd, capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("template", TEMPLATES)
def test_a_new_machine_runs_passes_hil_and_its_own_tests_and_campaigns(template, tmp_path):
    name = f"my-{template}"
    done = rtctl("new", name, "--template", template, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    folder = tmp_path / name
    module = name.replace("-", "_")
    assert sorted(p.name for p in folder.iterdir()) == sorted(
        ["README.md", "campaign.yaml", f"{name}.yaml", "program.py", "schema.json", f"test_{module}.py"]
        + (["plant.py"] if template == "motor-speed" else []))
    profile = (folder / f"{name}.yaml").read_text()
    assert profile.startswith("# yaml-language-server: $schema=schema.json\n")
    assert "kind: ./program.py:make" in profile and "__NAME__" not in profile
    schema = json.loads((folder / "schema.json").read_text())
    assert any(b["if"]["properties"]["kind"]["const"] == "./program.py:make"
               for b in schema["$defs"]["ControllerConfig"]["allOf"])

    run = rtctl("run", "--profile", f"{name}/{name}.yaml", "--fast", "--duration", "10", cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    verdict = next(line for line in run.stdout.splitlines() if line.startswith("verdict: "))
    assert verdict.startswith("verdict: settles in ") and verdict.endswith("meets its limits"), verdict

    hil = rtctl("hil", "test", "--profile", f"{name}/{name}.yaml", "--link", "modbus-tcp", "--duration", "5",
                cwd=tmp_path)
    assert hil.returncode == 0, hil.stdout + hil.stderr
    assert hil.stdout.splitlines()[-1].startswith("PASS: ")

    tests = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", name], cwd=tmp_path,
                           capture_output=True, text=True, timeout=120)
    assert tests.returncode == 0, tests.stdout + tests.stderr
    assert " passed" in tests.stdout.splitlines()[-1] and "failed" not in tests.stdout.splitlines()[-1]

    if not SETTLE_CAMPAIGNS:
        pytest.skip("campaigns of a set-point loop (campaign settle:/references:) need the machines branch")
    campaign = rtctl("campaign", f"{name}/campaign.yaml", cwd=tmp_path, timeout=180)
    assert campaign.returncode == 0, campaign.stdout + campaign.stderr


def test_an_existing_file_is_never_overwritten(tmp_path):
    assert rtctl("new", "tank", cwd=tmp_path).returncode == 0
    program = tmp_path / "tank" / "program.py"
    program.write_text("# my edits\n")
    (tmp_path / "tank" / "schema.json").unlink()
    again = rtctl("new", "tank", "--template", "blank", cwd=tmp_path)
    assert again.returncode == 2
    assert again.stderr.count("\n") == 1 and "exists; rtctl new never overwrites a file" in again.stderr
    assert program.read_text() == "# my edits\n"
    assert not (tmp_path / "tank" / "schema.json").exists()      # nothing at all was written


def test_a_bad_name_or_template_is_one_line_and_exit_2(tmp_path):
    bad = rtctl("new", "9lives", cwd=tmp_path)
    assert bad.returncode == 2 and "expected a name of letters" in bad.stderr and bad.stderr.count("\n") == 1
    wrong = rtctl("new", "tank", "--template", "boiler", cwd=tmp_path)
    assert wrong.returncode == 2 and "invalid choice: 'boiler'" in wrong.stderr
    assert os.listdir(tmp_path) == []


def test_dir_places_the_folder(tmp_path):
    assert rtctl("new", "cell", "--template", "blank", "--dir", "machines", cwd=tmp_path).returncode == 0
    assert (tmp_path / "machines" / "cell" / "cell.yaml").is_file()
