"""A user's own modules on the worker processes and on a real two-worker Dask cluster.

Both engines' worker processes were started before the user's folder existed, so nothing but the
engine's shipping can put its modules on their ``sys.path``: the folder itself on this machine's
workers, copies on the cluster's (rtctl.campaign.shipping), which may be other machines.
"""

from __future__ import annotations

import functools
import inspect
import math
import os
import sys
import uuid

import pyarrow.parquet as pq

from rtctl import plugins
from rtctl.campaign.execute import run_campaign
from rtctl.campaign.spec import load_campaign
from rtctl.campaign.trials import expand
from rtctl.plugins.files import user_files
from tests.user_code.package import HERE, MODULES, write_folder

TANK_CAMPAIGN = """\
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


def imported_from(module: str) -> str:
    """Where this process imported ``module`` from ("" when it has not)."""
    loaded = sys.modules.get(module)
    return getattr(loaded, "__file__", "") or ""


def plant_file(origin: str, item: int) -> str:
    """The file this process resolves ``./tank_plant.py:Tank`` from, relative to ``origin`` (``item``: unused)."""
    return inspect.getfile(plugins.resolve("plant", "./tank_plant.py:Tank", origin))


def run_tank_campaign(tmp_path, engine) -> list[dict]:
    """The tank campaign of a user's folder written now, on ``engine``; its rows (all ok)."""
    folder = tmp_path / "tank"
    write_folder(folder)
    spec = folder / "campaign.yaml"
    spec.write_text(TANK_CAMPAIGN)
    campaign = load_campaign(str(spec))
    trials = expand(campaign)
    outcome = run_campaign(campaign, trials, str(tmp_path / "tank.parquet"), engine)
    rows = pq.read_table(str(tmp_path / "tank.parquet")).to_pylist()
    assert outcome.ran == len(trials) == 2 and outcome.failed == 0, [r["reason"] for r in rows]
    assert all(r["status"] == "ok" and math.isfinite(r["rms.level"]) for r in rows)
    return rows


def test_a_campaign_on_profile_relative_modules_runs_on_the_worker_processes(tmp_path, pool_engine):
    rows = run_tank_campaign(tmp_path, pool_engine)
    ran = {int(r["worker"].rpartition(":")[2]) for r in rows}
    assert ran <= set(pool_engine.worker_pids().values()) and os.getpid() not in ran


def test_a_campaign_on_profile_relative_modules_runs_on_the_cluster_from_shipped_copies(tmp_path, dask_engine):
    folder = tmp_path / "tank"
    rows = run_tank_campaign(tmp_path, dask_engine)
    # each worker that ran a trial imported the user's plant from its own copy, not from the folder
    where = dask_engine.client.run(imported_from, "tank_plant")
    ran = {r["worker"].rpartition(":")[2] for r in rows}
    pids = {address: str(pid) for address, pid in dask_engine.worker_pids().items()}
    used = [path for address, path in where.items() if pids[address] in ran]
    assert used and all("rtctl-user-modules" in path and str(folder) not in path for path in used), where


def test_a_worker_without_the_profiles_folder_resolves_its_references_from_the_shipped_copies(dask_engine):
    gone = f"/nonexistent/rtctl-user-{uuid.uuid4().hex[:8]}"       # the folder on a machine the worker is not
    files = {gone: {name: (HERE / name).read_bytes() for name in MODULES}}
    dask_engine.ship(files)
    results = list(dask_engine.completed(functools.partial(plant_file, f"{gone}/tank.yaml"), [0, 1]))
    assert all(ok for _, ok, _ in results), results
    assert all("rtctl-user-modules" in path and path.endswith("tank_plant.py") for _, _, path in results)


def test_user_files_are_the_py_files_beside_each_referenced_file_and_nothing_installed(tmp_path):
    folder = tmp_path / "tank"
    profile = write_folder(folder)
    (folder / "notes.txt").write_text("not shipped")
    (folder / "helpers.py").write_text("GAIN = 2.0\n")
    from rtctl.profile.loader import load_profile

    files = user_files(load_profile(str(profile)))
    assert list(files) == [str(folder.resolve())]
    assert sorted(files[str(folder.resolve())]) == sorted([*MODULES, "helpers.py"])
    assert user_files(load_profile("quanser-rip")) == {}              # built-ins only: nothing to ship
