"""Start-up imports only what the command uses: a structural check of ``sys.modules`` after a real run.

``rtctl run --profile quanser-rip --fast --duration 0.01`` serves no HMI, no
dashboard and designs nothing with scipy (quanser-rip's LQR and Kalman gains
come from rtctl's own Riccati solver): so neither the HMI endpoint (asyncio,
pymodbus's server), nor Starlette / uvicorn / the dashboard, nor scipy may be
imported.  Nor what only a real-time run or a housekeeper needs: the HMI
server itself, the housekeeping hand-off (multiprocessing, sockets, shared
memory), the retain store (quanser-rip has no ``retain``), the feasibility
check's ``statistics``, the libc lookup of ``mlockall`` (``ctypes.util``,
``subprocess``), the block library beyond the blocks the controller uses,
the log file's modules (no ``--log``), the fractional operators
(quanser-rip's ``lqr`` uses none), the public API module ``rtctl.api``
(the machine's package needs only :mod:`rtctl.machine`), and the modules of the error paths
only (``traceback``, ``difflib``).  The command runs in a fresh interpreter
(this test process has imported everything).  What the preflight does need of the HMI (the configuration and
its sources checked) it still does: a bad ``hmi.allow`` entry or register
source is still refused with ``--fast``.
"""

from __future__ import annotations

import json
import subprocess
import sys

import yaml

from rtctl.profile.loader import find_profile

UNUSED = ("rtctl.hmi.endpoint", "asyncio", "pymodbus.server", "starlette", "uvicorn", "rtctl.web", "scipy")
#: what a --fast run without --log, --web or a retain section does not use either (the start-up's cost); not
#: ``socket``: reading the entry points afresh (importlib.metadata, email) imports it when their cache is stale
NOT_FOR_FAST = ("rtctl.hmi.server", "rtctl.scan.handoff", "rtctl.scan.child_process", "rtctl.scan.rings",
                "rtctl.housekeeping", "multiprocessing", "mmap", "logging", "rtctl.retain", "hashlib",
                "statistics", "ctypes.util", "subprocess", "traceback", "difflib", "rtctl.blocks.pid190",
                "rtctl.blocks.timers", "rtctl.blocks.counters", "rtctl.transports.modbus", "rtctl.log.fileformat",
                "rtctl.log.events", "rtctl.control.fractional", "rtctl.api")

RUN = """
import json, sys
from rtctl.cli import main
code = main({args!r})
print(json.dumps({{"code": code, "modules": sorted(sys.modules)}}))
"""


def _run(args: list[str]) -> dict:
    done = subprocess.run([sys.executable, "-c", RUN.format(args=args)], capture_output=True, text=True, timeout=120)
    return json.loads(done.stdout.strip().splitlines()[-1]) | {"stderr": done.stderr}


def _among(names: tuple[str, ...], loaded: set[str]) -> list[str]:
    """The ``names`` imported (a package counts when any of its modules is)."""
    return [m for m in names if m in loaded or any(n.startswith(m + ".") for n in loaded)]


def test_a_fast_run_imports_no_hmi_server_dashboard_or_scipy():
    result = _run(["run", "--profile", "quanser-rip", "--fast", "--duration", "0.01"])
    assert result["code"] == 0, result["stderr"]
    loaded = set(result["modules"])
    assert "rtctl.hmi.sources" in loaded, "the preflight still checks the HMI configuration"
    assert _among(UNUSED, loaded) == []
    assert _among(NOT_FOR_FAST, loaded) == []
    assert {"rtctl.blocks.limits", "rtctl.transports.can"} <= loaded   # what it does use: FO-LQR's Limit, io.links


def test_one_block_loads_its_own_module_and_the_library_still_exports_every_block():
    code = "import sys, rtctl.blocks.limits; print(sorted(m for m in sys.modules if m.startswith('rtctl.blocks')))"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.stdout.strip() == "['rtctl.blocks', 'rtctl.blocks.block', 'rtctl.blocks.limits']", done.stderr
    import rtctl.blocks as blocks

    assert "Pid190" in dir(blocks) and blocks.SEL is blocks.select and blocks.TON.__module__ == "rtctl.blocks.timers"
    assert all(getattr(blocks, name) is not None for name in blocks.__all__)


def _fast_run_of(tmp_path, change) -> subprocess.CompletedProcess:
    profile = yaml.safe_load(find_profile("quanser-rip").read_text())
    change(profile)
    path = tmp_path / "changed.yaml"
    path.write_text(yaml.safe_dump(profile))
    return subprocess.run([sys.executable, "-m", "rtctl", "run", "--profile", str(path), "--fast", "--duration",
                           "0.01"], capture_output=True, text=True, timeout=120)


def test_a_fast_run_still_refuses_a_bad_hmi_allow_entry(tmp_path):
    done = _fast_run_of(tmp_path, lambda profile: profile["hmi"].update(allow=["not-an-address"]))
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "hmi.allow" in done.stderr and "Traceback" not in done.stderr


def test_a_fast_run_still_refuses_an_hmi_register_whose_source_the_program_lacks(tmp_path):
    def bad_source(profile):
        profile["hmi"]["registers"][0]["source"] = "input:no_such_channel"

    done = _fast_run_of(tmp_path, bad_source)
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr
    assert "hmi.registers" in done.stderr and "'input:no_such_channel': expected one of arm_angle" in done.stderr
