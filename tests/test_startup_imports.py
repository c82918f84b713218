"""Start-up imports only what the command uses: a structural check of ``sys.modules`` after a real run.

``rtctl run --profile quanser-rip --fast --duration 0.01`` serves no HMI, no
dashboard and designs nothing with scipy (quanser-rip's LQR and Kalman gains
come from rtctl's own Riccati solver): so neither the HMI endpoint (asyncio,
pymodbus's server), nor Starlette / uvicorn / the dashboard, nor scipy may be
imported.  The command runs in a fresh interpreter (this test process has
imported everything).  What the preflight does need of the HMI (the
configuration and its sources checked) it still does: a bad ``hmi.allow``
entry is still refused with ``--fast``.
"""

from __future__ import annotations

import json
import subprocess
import sys

import yaml

from rtctl.profile.loader import find_profile

UNUSED = ("rtctl.hmi.endpoint", "asyncio", "pymodbus.server", "starlette", "uvicorn", "rtctl.web", "scipy")

RUN = """
import json, sys
from rtctl.cli import main
code = main({args!r})
print(json.dumps({{"code": code, "modules": sorted(sys.modules)}}))
"""


def _run(args: list[str]) -> dict:
    done = subprocess.run([sys.executable, "-c", RUN.format(args=args)], capture_output=True, text=True, timeout=120)
    return json.loads(done.stdout.strip().splitlines()[-1]) | {"stderr": done.stderr}


def test_a_fast_run_imports_no_hmi_server_dashboard_or_scipy():
    result = _run(["run", "--profile", "quanser-rip", "--fast", "--duration", "0.01"])
    assert result["code"] == 0, result["stderr"]
    loaded = set(result["modules"])
    assert "rtctl.hmi.server" in loaded, "the preflight still checks the HMI configuration"
    assert [m for m in UNUSED if m in loaded or any(n.startswith(m + ".") for n in loaded)] == []


def test_a_fast_run_still_refuses_a_bad_hmi_allow_entry(tmp_path):
    profile = yaml.safe_load(find_profile("quanser-rip").read_text())
    profile["hmi"]["allow"] = ["not-an-address"]
    path = tmp_path / "bad-allow.yaml"
    path.write_text(yaml.safe_dump(profile))
    done = subprocess.run([sys.executable, "-m", "rtctl", "run", "--profile", str(path), "--fast", "--duration",
                           "0.01"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "hmi.allow" in done.stderr and "Traceback" not in done.stderr
