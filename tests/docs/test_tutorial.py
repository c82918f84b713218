"""docs/tutorial.md: every ```sh block runs, in order, in one fresh folder, with the venv's rtctl and pytest.

A block whose first line is ``# not run by the tutorial's test: ...`` (set-up that made this very venv,
root and systemd) is checked another way, named in that line.
"""

from __future__ import annotations

import dataclasses
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from rtctl.campaign.spec import CampaignSpec

from tests.conftest import REPO

TUTORIAL = REPO / "docs" / "tutorial.md"
NOT_RUN = "# not run by the tutorial's test:"
BIN = Path(sys.executable).parent
SETTLE_CAMPAIGNS = "settle" in {f.name for f in dataclasses.fields(CampaignSpec)}


def blocks() -> list[str]:
    return re.findall(r"^```sh\n(.*?)^```$", TUTORIAL.read_text(), flags=re.MULTILINE | re.DOTALL)


BLOCKS = blocks()


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    """The reader's folder: the checkout's scripts/ and deploy/ at hand, as in the checkout."""
    path = tmp_path_factory.mktemp("tutorial")
    for name in ("scripts", "deploy"):
        (path / name).symlink_to(REPO / name)
    return path


def run(block: str, folder: Path, **env: str) -> subprocess.CompletedProcess:
    environment = {**os.environ, "PATH": f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}", **env}
    return subprocess.run(["bash", "-e", "-c", block], cwd=folder, env=environment, capture_output=True,
                          text=True, timeout=300)


def test_the_tutorial_has_its_blocks():
    assert len(BLOCKS) >= 9
    assert sum(b.startswith(NOT_RUN) for b in BLOCKS) == 2


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_block(index, folder):
    block = BLOCKS[index]
    if block.startswith(NOT_RUN):
        check_not_run(block, folder)
        return
    if block.startswith("rtctl campaign") and not SETTLE_CAMPAIGNS:
        pytest.skip("campaigns of a set-point loop (campaign settle:/references:) need the machines branch")
    done = run(block, folder)
    assert done.returncode == 0, f"$ {block}\n{done.stdout}\n{done.stderr}"
    if "--fast --duration 10" in block:
        assert re.search(r"^verdict: settles in .* meets its limits$", done.stdout, re.MULTILINE), done.stdout
    if block.startswith("rtctl hil test"):
        assert done.stdout.splitlines()[-1].startswith("PASS: ")
    if "--web 127.0.0.1:0" in block:
        assert re.search(r"web: dashboard on http://127\.0\.0\.1:\d+/", done.stderr), done.stderr


def check_not_run(block: str, folder: Path) -> None:
    if "scripts/setup-venv.sh test" in block:
        # the venv this test runs in is the one the block makes: its rtctl answers, with the test extra in it
        version = subprocess.run([str(BIN / "rtctl"), "--version"], capture_output=True, text=True, check=True)
        assert version.stdout.startswith("rtctl ")
        import jsonschema  # noqa: F401  (the test extra)
        assert os.access(REPO / "scripts" / "setup-venv.sh", os.X_OK)
        return
    # deployment: the installer's dry run does what the block's install line asks, the unit runs the
    # profile by name, and the copied folder with RTCTL_PROFILES is what the service validates and runs
    install = next(line for line in block.splitlines() if "install-service.sh" in line and not line.startswith("#"))
    args = install.split("install-service.sh", 1)[1].split()
    dry = run(f"sh deploy/install-service.sh {' '.join(args)} --dry-run", folder)
    assert dry.returncode == 0, dry.stderr
    assert "+ systemctl enable --now rtctl@tank.service" in dry.stdout
    assert "rtctl validate tank" in dry.stdout
    unit = (REPO / "deploy" / "rtctl@.service").read_text()
    assert re.search(r"^ExecStart=\S*rtctl run --profile %i", unit, re.MULTILINE)
    etc = folder / "etc" / "rtctl"
    shutil.copytree(folder / "tank", etc / "tank", dirs_exist_ok=True)
    assert "Environment=RTCTL_PROFILES=/etc/rtctl/tank" in block
    started = run("rtctl run --profile tank --fast --duration 1", folder, RTCTL_PROFILES=str(etc / "tank"))
    assert started.returncode == 0, started.stderr
    for line in block.splitlines():
        if line.startswith(("systemctl ", "journalctl ")):
            assert "rtctl@tank" in line
