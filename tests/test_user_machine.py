"""A user's own machine on rtctl, as a user brings it: a package installed (not editable) into its own venv,
and the same modules as ``./file.py:attr`` references with no packaging.

The package ``tanklab`` (tests/user_code) registers a plant (a tank), a program (a PI level loop) and a
transport (a line protocol over TCP to a device the test starts on loopback) through entry points; it is
built and installed with pip into a venv made once for this module, whose ``rtctl`` is this checkout's.
Every command runs as a subprocess in a temp directory outside the checkout.
"""

from __future__ import annotations

import csv
import os
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from tests.user_code import package
from tests.user_code.line_device import LineDevice
from tests.user_code.tank_plant import Params, Tank

REPO = Path(__file__).resolve().parents[1]
CAMPAIGN = """\
name: tank-area
profile: ./tank.yaml
controllers: [pi]
duration: 5 s
trials: 2
seed: 3
balance: {state: level, upright: 0.5, fall_angle: 0.45}
parameters:
  plant.area: {uniform: [80 %, 120 %], relative: true}
  initial.level: {uniform: [0.05 m, 0.2 m]}
"""


@pytest.fixture(scope="module")
def user_venv(tmp_path_factory) -> Path:
    """A venv with ``tanklab`` pip-installed (a wheel, not editable); rtctl and its dependencies from this one."""
    root = tmp_path_factory.mktemp("user-venv")
    venv = root / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", "--without-pip", str(venv)], check=True)
    python = venv / "bin" / "python"
    site = subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
                          check=True, capture_output=True, text=True).stdout.strip()
    parents = [p for p in sys.path if p.endswith("site-packages")]
    # this venv's packages (rtctl editable, numpy, dask, pip, setuptools) below the new venv's own
    Path(site, "rtctl-test-parent.pth").write_text("".join(f"import site; site.addsitedir({p!r})\n" for p in parents))
    source = package.write_package(root / "tanklab-src")
    subprocess.run([str(python), "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation", str(source)],
                   check=True, capture_output=True, text=True)
    installed = Path(site) / package.DISTRIBUTION
    assert (installed / "tank_plant.py").is_file() and not list(Path(site).glob("__editable__*tanklab*"))
    return python


@pytest.fixture
def package_profile(tmp_path) -> Path:
    """A folder outside the checkout with a profile naming the package's plugins by their entry-point names."""
    folder = tmp_path / "plant-room"
    folder.mkdir()
    path = folder / "tank.yaml"
    path.write_text(package.profile_text(package.NAMES))
    (folder / "campaign.yaml").write_text(CAMPAIGN)
    return path


@pytest.fixture
def file_profile(tmp_path) -> Path:
    """The same machine as a folder of a profile and three .py files (./file.py:attr, no packaging)."""
    path = package.write_folder(tmp_path / "plant-room")
    (path.parent / "campaign.yaml").write_text(CAMPAIGN)
    return path


def rtctl(python: Path | str, *args: str, cwd: Path, timeout: float = 180) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    return subprocess.run([str(python), "-m", "rtctl", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, env=env)


def final_level(log: Path) -> float:
    with open(log, newline="") as handle:
        rows = [row for row in csv.DictReader(line for line in handle if not line.startswith("#"))]
    return float(rows[-1]["level [m]"])


def check_runs_fast_and_settles(python, profile: Path) -> None:
    log = profile.parent / "run.csv"
    result = rtctl(python, "run", "--profile", str(profile), "--fast", "--duration", "10", "--log", str(log),
                   cwd=profile.parent)
    assert result.returncode == 0, result.stderr
    assert "stopped: duration reached" in result.stdout
    assert "verdict: settles in " in result.stdout, result.stdout
    assert abs(final_level(log) - 0.5) < 0.01


def check_runs_against_its_device(python, profile: Path, transport: str) -> None:
    with LineDevice(Tank(Params(area=0.005)), level=0.1) as device:
        result = rtctl(python, "run", "--profile", str(profile), "--io", f"{transport}://127.0.0.1:{device.port}",
                       "--duration", "2", "--no-rt", "--no-status", "--no-hmi", cwd=profile.parent)
        level = device.level
    assert result.returncode == 0, result.stderr
    assert f"on tank-line 127.0.0.1:{device.port}" in result.stdout
    assert device.writes > 10 and level > 0.15          # the pump ran on the PI loop's commands


# -- the installed package --------------------------------------------------------------------------

def test_plugins_lists_the_packages_plant_program_and_transport(user_venv, tmp_path):
    result = rtctl(user_venv, "plugins", "--json", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    import json

    rows = {(r["kind"], r["name"]): r for r in json.loads(result.stdout)["installed"]}
    origin = f"package {package.DISTRIBUTION} {package.VERSION}"
    for kind, name in package.NAMES.items():
        assert rows[(kind, name)]["origin"] == origin and not rows[(kind, name)]["clash"]
        assert rows[(kind, name)]["error"] is None
    assert rows[("plant", "tank")]["summary"] == "Pump-filled tank draining through an outlet (Torricelli)."
    assert rows[("program", "pi-level")]["summary"] == "PI level controller with conditional-integration anti-windup"
    assert rows[("plant", "rotary-pendulum")]["origin"] == "built-in"
    table = rtctl(user_venv, "plugins", "--kind", "program", cwd=tmp_path).stdout
    assert any(line.split()[:4] == ["pi-level", "package", package.DISTRIBUTION, package.VERSION]
               for line in table.splitlines()), table


def test_a_profile_naming_the_package_validates_and_runs_fast(user_venv, package_profile):
    result = rtctl(user_venv, "validate", str(package_profile), cwd=package_profile.parent)
    assert result.returncode == 0 and result.stdout.endswith("controllers pi; default pi)\n"), result.stderr
    check_runs_fast_and_settles(user_venv, package_profile)


def test_the_packages_transport_carries_the_loop_to_its_device(user_venv, package_profile):
    check_runs_against_its_device(user_venv, package_profile, package.NAMES["transport"])


def test_hil_test_over_modbus_tcp_with_the_packages_plant(user_venv, package_profile):
    result = rtctl(user_venv, "hil", "test", "--profile", str(package_profile), "--link", "modbus-tcp",
                   "--duration", "5", "--no-rt", cwd=package_profile.parent, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr


def test_a_campaign_on_the_package_runs_on_a_local_cluster(user_venv, package_profile):
    out = package_profile.parent / "local.parquet"
    result = rtctl(user_venv, "campaign", str(package_profile.parent / "campaign.yaml"), "--workers", "2",
                   "--no-figures", "--output", str(out), cwd=package_profile.parent, timeout=300)
    assert result.returncode == 0, result.stderr
    assert [r["status"] for r in pq.read_table(out).to_pylist()] == ["ok", "ok"]


def test_a_campaign_on_the_package_runs_on_a_two_worker_cluster_with_the_package_installed(user_venv, package_profile):
    """A scheduler and a two-process worker of the package's venv (the package installed on the workers)."""
    folder = package_profile.parent
    scheduler_file = folder / "scheduler.json"
    bin_dir = user_venv.parent
    scheduler = subprocess.Popen([str(user_venv), "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                                  "--port", "0", "--dashboard-address", "127.0.0.1:0", "--scheduler-file",
                                  str(scheduler_file)], cwd=bin_dir, stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL)
    workers = None
    try:
        for _ in range(600):
            if scheduler_file.is_file() and scheduler_file.stat().st_size:
                break
            time.sleep(0.05)
        workers = subprocess.Popen([str(user_venv), "-m", "distributed.cli.dask_worker", "--scheduler-file",
                                    str(scheduler_file), "--nworkers", "2", "--nthreads", "1", "--host", "127.0.0.1",
                                    "--no-dashboard"], cwd=bin_dir, stdout=subprocess.DEVNULL,
                                   stderr=subprocess.DEVNULL)
        import json

        address = json.loads(scheduler_file.read_text())["address"]
        out = folder / "cluster.parquet"
        result = rtctl(user_venv, "campaign", str(folder / "campaign.yaml"), "--scheduler", address,
                       "--no-figures", "--output", str(out), cwd=folder, timeout=300)
        assert result.returncode == 0, result.stderr
        rows = pq.read_table(out).to_pylist()
        assert [r["status"] for r in rows] == ["ok", "ok"], [r["reason"] for r in rows]
    finally:
        for process in (workers, scheduler):
            if process is not None:
                process.terminate()
                process.wait(timeout=30)


# -- the same modules as ./file.py references -------------------------------------------------------

def test_plugins_lists_a_folders_file_references(file_profile):
    result = rtctl(sys.executable, "plugins", "--profile", str(file_profile), cwd=file_profile.parent)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    referenced = lines[lines.index(f"referenced by {file_profile}:") + 1:]
    for reference, module in zip(package.FILES.values(), package.MODULES):
        assert any(reference in line and f"file {file_profile.parent / module}" in line for line in referenced), \
            result.stdout


def test_a_folder_of_a_profile_and_its_modules_validates_and_runs_fast(file_profile):
    result = rtctl(sys.executable, "validate", str(file_profile), cwd=file_profile.parent)
    assert result.returncode == 0, result.stderr
    check_runs_fast_and_settles(sys.executable, file_profile)


def test_a_folders_transport_carries_the_loop_to_its_device(file_profile):
    check_runs_against_its_device(sys.executable, file_profile, package.FILES["transport"])


def test_hil_test_over_modbus_tcp_with_a_folders_plant(file_profile):
    result = rtctl(sys.executable, "hil", "test", "--profile", str(file_profile), "--link", "modbus-tcp",
                   "--duration", "5", "--no-rt", cwd=file_profile.parent, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr


def test_a_campaign_on_a_folders_modules_runs_on_a_local_cluster(file_profile):
    out = file_profile.parent / "local.parquet"
    result = rtctl(sys.executable, "campaign", str(file_profile.parent / "campaign.yaml"), "--workers", "2",
                   "--no-figures", "--output", str(out), cwd=file_profile.parent, timeout=300)
    assert result.returncode == 0, result.stderr
    assert [r["status"] for r in pq.read_table(out).to_pylist()] == ["ok", "ok"]
