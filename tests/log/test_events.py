"""The run's events in the --log file and in ``rtctl report``: with and without the dashboard, damaged logs."""

from __future__ import annotations

import argparse
import json
import math
import re

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rtctl.commands import report
from rtctl.log.recorder import Recorder, log_info
from rtctl.scan.lifecycle import State
from tests.hmi.harness import Run, wait_for
from tests.scan.test_output_safety import DriveLog, Scripted, _run
from tests.scan.test_output_safety import profile as minimal_profile  # noqa: F401 (a fixture)
from tests.web.test_dashboard import Page, _dashboard, _FallingProgram, change_refuse_and_fall
from tests.web.test_dashboard import profile as web_profile  # noqa: F401 (a fixture)


def _report(path, tmp_path, capsys) -> str:
    assert report.main(argparse.Namespace(file=str(path), out=str(tmp_path), no_plots=True)) == 0
    return capsys.readouterr().out


def _faulted_run(profile, path):
    """40 cycles: 6 timed-out reads from cycle 10 (held, then safe), then a non-finite output: a fault."""
    recorder = Recorder.for_profile(path, profile, controller="scripted")
    executor = _run(profile, Scripted([5.0] * 30 + [math.inf]), DriveLog(profile, bad_reads=range(10, 16)),
                    cycles=40, housekeepers=(recorder,))
    assert executor.state is State.FAULT
    return executor


@pytest.mark.parametrize("suffix", [".csv", ".rlog"])
def test_an_io_hold_and_a_fault_are_events_in_the_log_and_the_report(minimal_profile, tmp_path, suffix, capsys):
    path = tmp_path / f"run{suffix}"
    _faulted_run(minimal_profile, path)
    events = log_info(path)["events"]
    by_kind = {e["kind"]: e for e in events}
    assert sorted(by_kind) == ["fault", "link-lost"] and len(events) == 2, events    # seen at the same flush here
    lost, fault = by_kind["link-lost"], by_kind["fault"]
    assert lost["severity"] == "alarm" and lost["text"].startswith("I/O link lost: 6 bad I/O cycle(s), outputs held")
    assert fault["severity"] == "alarm" and fault["text"].startswith("fault: non-finite program output: voltage=inf")
    assert fault["cycle"] == 36 and lost["cycle"] <= fault["cycle"]
    out = _report(path, tmp_path, capsys)
    assert "events: 2 (2 alarms, 0 acknowledged)" in out
    assert re.search(r"t=0\.036000 s  cycle 36  \d{4}-\d\d-\d\d \d\d:\d\d:\d\d\.\d{3} UTC  fault: non-finite program "
                     r"output: voltage=inf.*\[alarm, not acknowledged\]", out)
    assert "I/O link lost: 6 bad I/O cycle(s)" in out and "log damaged" not in out


def test_a_log_cut_in_an_event_line_is_read_and_said_damaged(minimal_profile, tmp_path, capsys):
    path = tmp_path / "cut.csv"
    _faulted_run(minimal_profile, path)
    text = path.read_text()
    first, last = [e["text"] for e in log_info(path)["events"]]
    cut = text.rindex("# event ") + 30
    path.write_text(text[:cut])                              # SIGKILL in the middle of the last event's line
    out = _report(path, tmp_path, capsys)
    assert "events: 1 (1 alarms, 0 acknowledged)" in out and first in out and last not in out
    assert "log damaged: partial last line (30 characters) dropped" in out
    lines = text.split("\n")
    garbled = next(i for i, line in enumerate(lines) if line.startswith("# event "))
    lines[garbled] = lines[garbled][:40]                     # a damaged line among the others
    path.write_text("\n".join(lines))
    out = _report(path, tmp_path, capsys)
    assert f"log damaged: event at line {garbled + 1} is not readable; dropped" in out
    assert "events: 1 (1 alarms, 0 acknowledged)" in out and last in out and first not in out


def test_an_rlog_without_its_events_file_is_read_and_said_damaged(minimal_profile, tmp_path, capsys):
    path = tmp_path / "run.rlog"
    _faulted_run(minimal_profile, path)
    (tmp_path / "run.rlog.events").unlink()
    out = _report(path, tmp_path, capsys)
    assert "events: none logged" in out and "log damaged: events file " in out and "not read" in out


def test_the_dashboards_change_refusal_fault_and_acknowledge_are_in_the_log(web_profile, tmp_path, capsys):
    path = tmp_path / "web.csv"
    recorder = Recorder.for_profile(path, web_profile, controller="test")
    dashboard = _dashboard(web_profile, linger=30.0)
    with Run([recorder, dashboard], profile=web_profile, program=_FallingProgram()) as run:
        page = Page(dashboard)
        change_refuse_and_fall(page, run)
        fault = next(e for e in page.http.get("/api/history").json()["events"] if e["kind"] == "fault")
        assert page.post("/api/ack", {"id": fault["id"]}).status_code == 200   # while the page lingers
        wait_for(lambda: "acknowledged by" in path.read_text(), what="the acknowledge in the log")
        dashboard._child.kill()
        page.close()
    info = log_info(path)
    assert info["complete"] and not info["problems"]
    kinds = [e["kind"] for e in info["events"]]
    assert kinds.index("change") < kinds.index("refusal") < kinds.index("fault") < kinds.index("ack"), kinds
    change = next(e for e in info["events"] if e["kind"] == "change")
    assert re.match(r"web: change from 127\.0\.0\.1:\d+ applied at cycle \d+ .*gain \S+ -> 3$", change["text"])
    refusal = next(e for e in info["events"] if e["kind"] == "refusal")
    assert "refused (422)" in refusal["text"] and "gain" in refusal["text"]
    out = _report(path, tmp_path, capsys)
    assert re.search(r"fault: test: pendulum fell  \[alarm, acknowledged by 127\.0\.0\.1:\d+ at "
                     r"\d{4}-\d\d-\d\d \d\d:\d\d:\d\d\.\d{3} UTC\]", out)
    assert "acknowledged by 127.0.0.1:" in out.split("events:")[1]


def test_an_hmi_change_and_refusal_are_in_the_log_without_the_dashboard(tmp_path, capsys):
    from pymodbus.client import ModbusTcpClient

    from tests.hmi.test_cp1h_cart_safe_limits import _cart_word, _cp1h_cart, build_program

    profile, server = _cp1h_cart()
    path = tmp_path / "hmi.rlog"
    recorder = Recorder.for_profile(path, profile, controller="plc-flow")
    with Run([recorder, server], simulated=True, profile=profile, program=build_program(profile, None)):
        client = ModbusTcpClient("127.0.0.1", port=server.port, timeout=5)
        assert client.connect()
        try:
            assert not client.write_register(110, _cart_word(0.04)).isError()          # +40 mm: applied
            assert client.write_register(110, _cart_word(-0.04)).exception_code == 3   # 80 mm: past max_step
        finally:
            client.close()
    events = log_info(path)["events"]
    change = next(e for e in events if e["kind"] == "change")
    refusal = next(e for e in events if e["kind"] == "refusal")
    assert re.match(r"hmi: applied 127\.0\.0\.1:\d+ at cycle \d+ .*: setpoint\.cart \S+ -> 0\.0399977$",
                    change["text"]), change
    assert "refused by the program" in refusal["text"] and "max_step" in refusal["text"]
    assert change["cycle"] <= refusal["cycle"] and events[-1]["kind"] == "stop"
    out = _report(path, tmp_path, capsys)
    assert change["text"] in out and "max_step" in out and "log damaged" not in out


@settings(max_examples=150, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(payload=st.one_of(st.text(max_size=60), st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(-10**400, 10**400), st.floats(), st.text(max_size=10)),
    lambda inner: st.one_of(st.lists(inner, max_size=3), st.dictionaries(st.sampled_from(
        ["cycle", "t", "wall", "kind", "severity", "text"]), inner, max_size=6)), max_leaves=12).map(json.dumps)))
def test_any_event_line_is_read_or_said_damaged_never_a_traceback(minimal_profile, tmp_path, payload, capsys):
    path = tmp_path / "fuzz.csv"
    lines = ["# rtctl-log " + json.dumps({"columns": ["t", "cycle"], "units": ["s", "1"], "period": 0.001,
                                          "events_logged": True}), "t [s],cycle [1]", "0.0,0.0",
             "# event " + payload, "0.001,1.0", ""]
    path.write_text("\n".join(lines))
    info = log_info(path)
    assert len(info["events"]) + sum("event at line 4" in p for p in info["problems"]) == 1
    out = _report(path, tmp_path, capsys)
    assert ("events: 1 (" in out) != ("log damaged: event at line 4 is not readable; dropped" in out)
