"""``rtctl campaign`` end to end: bad specs, the summary and figures, ``rtctl sim --campaign --trial``, Ctrl-C."""

import json
import math
import os
import signal
import subprocess
import time
from pathlib import Path

import pandas
import pytest

from rtctl.log.plots import png_size

CART = """\
name: test-cart
profile: cp1h-cart
controllers: [default]
duration: 2 s
trials: 3
seed: 5
parameters:
  plant.pendulum_mass: {uniform: [80 %, 120 %], relative: true}
  initial.pendulum_angle: {uniform: [-20 deg, 20 deg]}
"""


def rtctl(rtctl_cmd, *args, cwd, **kwargs):
    return subprocess.run(rtctl_cmd + list(args), cwd=cwd, capture_output=True, text=True, timeout=240, **kwargs)


def test_bad_spec_is_one_line_and_exit_2(rtctl_cmd, tmp_path):
    spec = tmp_path / "bad.yaml"
    spec.write_text(CART.replace("duration: 2 s", "duration: 2 kg"))
    done = rtctl(rtctl_cmd, "campaign", str(spec), cwd=tmp_path)
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.count("\n") == 1 and f"{spec}:4: duration: expected a unit of s" in done.stderr


def test_campaign_summary_figures_and_rerun_of_a_worst_case(rtctl_cmd, tmp_path):
    spec = tmp_path / "cart.yaml"
    spec.write_text(CART)
    done = rtctl(rtctl_cmd, "campaign", "cart.yaml", "--inline", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    frame = pandas.read_parquet(tmp_path / "results" / "test-cart.parquet")
    assert len(frame) == 3 and frame["status"].eq("ok").all()
    assert "success" in done.stdout and "worst cases" in done.stdout
    for name in ("success", "metrics"):
        assert png_size(str(tmp_path / "results" / f"test-cart-{name}.png"))[0] > 300
    command = next(line.split()[1:] for line in done.stdout.splitlines() if line.strip().startswith("rtctl sim"))
    index = int(command[command.index("--trial") + 1])
    rerun = rtctl(rtctl_cmd, *command[:5], "--json", "-", cwd=tmp_path)
    assert rerun.returncode in (0, 1), rerun.stderr
    payload = json.loads(rerun.stdout[rerun.stdout.index("{"):])
    row = frame[frame["index"] == index].iloc[0]
    assert payload["id"] == row["id"] and payload["seed"] == row["seed"]
    for name, value in payload["metrics"].items():
        if isinstance(value, float):
            assert value == row[name] or (math.isnan(row[name]) and value is None), name
        elif value is None:
            assert row[name] is None or (isinstance(row[name], float) and math.isnan(row[name])), name
        else:
            assert value == row[name], name
    again = rtctl(rtctl_cmd, "campaign", "cart.yaml", "--inline", "--worst", "0", cwd=tmp_path)
    assert again.returncode == 0, again.stderr
    assert "success" in again.stdout and "worst cases" not in again.stdout and "rtctl sim" not in again.stdout


def _as_typed_at_a_terminal() -> None:
    """In the child, before exec: SIGINT at its default, as for a command typed at a shell prompt.

    A suite started as a script's background job (``... &`` without job control) inherits SIGINT
    ignored, the campaign process would too, and Ctrl-C would rightly not reach it.
    """
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_ctrl_c_stops_cleanly_with_the_finished_rows_kept(rtctl_cmd, tmp_path):
    spec = tmp_path / "long.yaml"
    spec.write_text(CART.replace("trials: 3", "trials: 400").replace("duration: 2 s", "duration: 5 s"))
    out = tmp_path / "long.parquet"
    process = subprocess.Popen(rtctl_cmd + ["campaign", str(spec), "--workers", "1", "--output", str(out)],
                               cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               start_new_session=True, preexec_fn=_as_typed_at_a_terminal)
    deadline = time.monotonic() + 120
    while not list(Path(out).glob("part-*.parquet")) and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.2)
    os.killpg(process.pid, signal.SIGINT)          # as a terminal's Ctrl-C: the whole process group
    stdout, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, stderr
    assert "interrupted:" in stderr and "Traceback" not in stderr
    kept = pandas.read_parquet(out)
    assert 0 < len(kept) < 400 and kept["status"].eq("ok").all()


@pytest.mark.parametrize("flags, message", [
    (["--output", "/proc/x.parquet"], "/proc/x.parquet: cannot write the results there"),
    (["--output", "{tmp}/spec.yaml"], "spec.yaml: expected a results directory"),
    (["--output", "{tmp}/spec.yaml/x.parquet"], "is not a directory"),
    (["--figures", "/proc/nope/x"], "--figures /proc/nope/x-success.png: no such directory /proc/nope"),
    (["--worst", "-1"], "argument --worst: expected a whole number >= 0, found '-1'"),
])
def test_bad_outputs_and_flags_are_one_line_before_the_first_trial(tmp_path, flags, message):
    """An unwritable --output or --figures is found before the trials run, not after (the run is not lost)."""
    from tests import fuzzing

    spec = tmp_path / "spec.yaml"
    spec.write_text(CART.replace("duration: 2 s", "duration: 0.1 s"))
    flags = [f.replace("{tmp}", str(tmp_path)) for f in flags]
    output = [] if "--output" in flags else ["--output", str(tmp_path / "out.parquet")]
    outcome = fuzzing.call(["campaign", str(spec), "--inline", "--trials", "1", *output, *flags])
    assert outcome.crash is None, f"{type(outcome.crash).__name__}: {outcome.crash}"
    assert outcome.code == 2 and outcome.err.count("\n") == 1 and message in outcome.err, outcome.err
    assert outcome.out == "" and not (tmp_path / "out.parquet").exists()   # no trial ran


def test_the_objects_are_frozen_only_as_the_process_exits(tmp_path):
    """``rtctl campaign`` skips Python's collections at exit (gc.freeze in an atexit handler) and pauses them while it
    starts: the process that called it runs on (a test, a notebook) with nothing frozen and its collections on, and
    it freezes once at exit however often it was called."""
    spec = tmp_path / "cart.yaml"
    spec.write_text(CART.replace("trials: 3", "trials: 1").replace("duration: 2 s", "duration: 0.2 s"))
    code = f"""
import atexit, gc, types
freezes = []
atexit.register(lambda: print("at exit", len(freezes), gc.get_freeze_count() > 0))   # runs after those registered later
from rtctl.cli import main
from rtctl.commands import campaign
for run, engine in enumerate((["--inline"], ["--workers", "2"])):
    code = main(["campaign", {str(spec)!r}, *engine, "--no-figures", "--output", {str(tmp_path / "r.parquet")!r},
                 "--trials", str(run + 1)])
    print("returned", code, gc.get_freeze_count(), gc.isenabled())
campaign.gc = types.SimpleNamespace(freeze=lambda: freezes.append(gc.freeze()))
"""
    out = subprocess.run([os.sys.executable, "-c", code], capture_output=True, text=True, timeout=240, cwd=tmp_path)
    lines = [line for line in out.stdout.splitlines() if line.startswith(("returned", "at exit"))]
    assert lines == ["returned 0 0 True", "returned 0 0 True", "at exit 1 True"], out.stdout + out.stderr
