"""Small campaign specs, two worker processes on this machine and a two-worker Dask cluster for the campaign tests."""

from __future__ import annotations

import math

import pytest

#: quanser-rip, two controllers, a grid and random draws: 2 draws x 2 latencies x 2 controllers = 8 trials of 1 s
QUANSER = """\
name: test-quanser
profile: quanser-rip
controllers: [lqr, fo-lqr]
duration: 1 s
trials: 2
seed: 7
parameters:
  plant.pendulum_mass: {uniform: [80 %, 120 %], relative: true}
  plant.arm_damping: {uniform: [0, 1.0e-4]}
  initial.pendulum_angle: {uniform: [-4 deg, 4 deg]}
  noise.pendulum_angle: {value: 0.05 deg}
  link.latency: {grid: [0 ms, 0.5 ms]}
  link.jitter: {value: 0.2 ms}
  link.drop: {value: 0.01}
"""

#: everything about a row that the trial decides (not where or how fast it ran)
TIMING = ("worker", "setup_s", "sim_s", "wall_s")


def deterministic(rows):
    """Rows without their timings, NaN as None (so that == compares them bit for bit), in trial order."""
    def clean(value):
        return None if isinstance(value, float) and math.isnan(value) else value
    return sorted(({k: clean(v) for k, v in r.items() if k not in TIMING} for r in rows), key=lambda r: r["index"])


@pytest.fixture
def quanser_spec(tmp_path):
    path = tmp_path / "quanser.yaml"
    path.write_text(QUANSER)
    return str(path)


@pytest.fixture(scope="module")
def pool_engine():
    """The engine of ``--workers 2``: two worker processes on this machine."""
    from rtctl.campaign.engine import Engine

    with Engine(workers=2) as engine:
        yield engine


@pytest.fixture(scope="module")
def dask_engine(tmp_path_factory):
    """The engine of ``--scheduler``: ``dask scheduler`` and two ``dask worker`` processes on 127.0.0.1."""
    from rtctl.campaign.engine import Engine
    from rtctl.campaign.loopback import loopback_cluster

    with open(tmp_path_factory.mktemp("dask") / "cluster.log", "w") as log, loopback_cluster(2, log) as address, \
            Engine(scheduler=address) as engine:
        yield engine
