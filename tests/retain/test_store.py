"""RetainStore against a real program: round trip, every bad file one line and a clean start, all or nothing."""

from __future__ import annotations

import json
import math

import pytest
import yaml

from rtctl.errors import ConfigError
from rtctl.profile.loader import load_profile
from rtctl.retain.file import encode, read_record, temp_path
from rtctl.retain.store import RetainStore
from rtctl.scan.runtime import build_executor
from rtctl.transports.sim import SimTransport
from tests.hmi.harness import PROFILE, Run, wait_for
from tests.retain.programs import CountingProgram

#: setpoint before gain: a refused gain shows that the setpoint set before it is set back
NAMES = ["setpoint", "gain", "counter.cv", "integral.value"]
DEFAULTS = CountingProgram().values


@pytest.fixture(autouse=True)
def state_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("RTCTL_STATE_DIR", str(tmp_path / "state"))
    return tmp_path / "state"


def _profile(names=NAMES, gain_maximum=None):
    overrides = {"retain": {"names": list(names)}}
    if gain_maximum is not None:
        registers = yaml.safe_load(PROFILE.read_text())["hmi"]["registers"]
        for register in registers:
            if register["name"] == "gain":
                register["maximum"] = gain_maximum
        overrides["hmi"] = {"registers": registers}
    return load_profile(str(PROFILE), overrides)


def _store(profile, program, lines):
    return RetainStore(profile, "hold", program, say=lines.append)


def _tuned() -> CountingProgram:
    program = CountingProgram()
    program.values.update(gain=7.5, setpoint=0.25)
    program.states.update({"counter.cv": 41.0, "integral.value": 0.125})
    return program


def _written(profile=None, program=None) -> RetainStore:
    store = _store(profile or _profile(), program or _tuned(), [])
    store.save(program or _tuned(), 41, "stopped")
    return store


def test_round_trip_restores_parameters_now_and_block_states_after_start():
    path = _written().path
    assert path.name == "hmi-test.hold.retain.json"
    lines: list[str] = []
    profile, program = _profile(), CountingProgram()
    states = _store(profile, program, lines).restore(program)
    assert lines == [f"retain: restored 4 values from {path} (written {lines[0].split('written ')[1][:23]}, cycle 41, "
                     "stopped): setpoint=0.25, gain=7.5, counter.cv=41.0, integral.value=0.125"]
    assert program.values["gain"] == 7.5 and program.values["setpoint"] == 0.25
    assert states == {"counter.cv": 41.0, "integral.value": 0.125}
    transport = SimTransport(profile)
    executor = build_executor(profile, program, transport, simulated=True, duration_s=0.02, realtime=False,
                              retained=states)
    with transport:
        executor.run()
    # start() reset the counter to 0; the executor set the restored value after it, then each scan counted
    assert executor.cycle > 0 and program.states["counter.cv"] == 41.0 + executor.cycle


def _rewrite(path, **record_changes):
    record = read_record(path)
    record.update(record_changes)
    path.write_bytes(encode(record))


def _truncate(path):
    path.write_bytes(path.read_bytes()[:200])


def _not_json(path):
    path.write_bytes(path.read_bytes().replace(b'"cycle": 41', b'"cycle": 41,,'))


def _bad_checksum(path):
    path.write_bytes(path.read_bytes().replace(b'"gain": 7.5', b'"gain": 7.6'))


def _values(path, **values):
    record = read_record(path)
    record["values"].update(values)
    path.write_bytes(encode(record))


BAD_FILES = {
    "truncated": (_truncate, None, "it is truncated: 200 bytes that end inside the JSON"),
    "not JSON": (_not_json, None, "it is not JSON: "),
    "bad checksum": (_bad_checksum, None, "it has a bad checksum"),
    "another profile": (lambda p: _rewrite(p, profile="cp1h-cart"), None,
                        "it was written for profile 'cp1h-cart', not 'hmi-test'"),
    "another controller": (lambda p: _rewrite(p, controller="lqr"), None,
                           "it was written for controller 'lqr', not 'hold'"),
    "a name gone": (lambda p: None, NAMES[:3], "it holds integral.value, no longer in retain.names"),
    "a name added": (lambda p: None, NAMES + ["enable"], "it holds no value for enable (retained since it was written)"),
    "out of the map's range": (lambda p: _values(p, gain=60.0), None,
                               "it no longer fits: gain=60.0 is refused by hmi register gain: 60 above the maximum 50"),
    "refused by the program": (lambda p: _values(p, setpoint=0.5, gain=30.0), None,
                               "it no longer fits: the program refuses it: test-counting: gain 30 outside 0..20"),
    "a state refused": (lambda p: _values(p, **{"counter.cv": -1.0}), None,
                        "it no longer fits: the program refuses it: test-counting: counter.cv must be >= 0"),
}


@pytest.mark.parametrize("case", BAD_FILES)
def test_a_bad_file_is_one_line_a_clean_start_and_kept_aside(case, state_dir):
    damage, names, reason = BAD_FILES[case]
    path = _written().path
    damage(path)
    before = path.read_bytes()
    lines: list[str] = []
    program = CountingProgram()
    states = _store(_profile(names or NAMES), program, lines).restore(program)
    assert len(lines) == 1 and lines[0].startswith(f"retain: {path} not restored: {reason}"), lines
    assert lines[0].endswith(" starting from the profile's values, the file kept as "
                             f"{path}.bad-{lines[0].rsplit('.bad-', 1)[1]}"), lines
    assert states == {} and program.values == DEFAULTS and program.states["counter.cv"] == 0.0
    assert not path.exists()
    (bad,) = state_dir.glob("*.bad-*")
    assert bad.read_bytes() == before


def test_nothing_is_half_restored_when_the_program_refuses_one_value():
    path = _written().path
    _values(path, setpoint=0.5, gain=30.0)
    program = CountingProgram()
    _store(_profile(), program, []).restore(program)
    assert program.set_calls == [("setpoint", 0.5), ("setpoint", 0.0)]   # set, then set back when gain was refused
    assert program.values == DEFAULTS


def test_a_changed_range_that_still_holds_the_value_restores_and_says_so():
    _written()
    lines: list[str] = []
    program = CountingProgram()
    _store(_profile(gain_maximum=10.0), program, lines).restore(program)
    assert program.values["gain"] == 7.5
    assert lines[0].endswith("; ranges changed since, every value within them"), lines
    lines.clear()
    _store(_profile(gain_maximum=5.0), CountingProgram(), lines).restore(CountingProgram())
    assert "gain=7.5 is refused by hmi register gain: 7.5 above the maximum 5" in lines[0], lines


def test_no_file_yet_and_an_interrupted_write_left_behind(state_dir):
    lines: list[str] = []
    store = _store(_profile(), CountingProgram(), lines)
    assert store.restore(CountingProgram()) == {}
    assert lines == [f"retain: no {store.path} yet: starting from the profile's values"]
    _written()
    temp_path(store.path).write_bytes(b'{"checksum": "sha256:1", "rec')   # a write killed half way
    lines.clear()
    assert store.restore(CountingProgram())["counter.cv"] == 41.0
    assert lines[0].endswith(f"; removed {temp_path(store.path).name}, an incomplete write of an interrupted run")
    assert not temp_path(store.path).exists()


def test_a_non_finite_value_is_not_written_and_the_previous_set_stays():
    store = _written()
    program = _tuned()
    program.states["integral.value"] = math.nan
    lines: list[str] = []
    store.say = lines.append
    store.save(program, 50, "fault")
    assert lines == [f"retain: not written (fault, cycle 50): integral.value=nan is not a finite number; "
                     f"{store.path} keeps the previous set"]
    assert read_record(store.path)["cycle"] == 41 and store.failures == 1


def test_names_the_program_lacks_are_one_line_with_the_profile_line(tmp_path):
    path = tmp_path / "hmi-test.yaml"
    path.write_text(PROFILE.read_text() + "retain:\n  names: [gain, nonesuch]\n")
    line = len(PROFILE.read_text().splitlines()) + 2
    with pytest.raises(ConfigError) as caught:
        RetainStore(load_profile(str(path)), "hold", CountingProgram())
    message = str(caught.value)
    assert message.startswith(f"{path}:{line}: retain.names[1]: expected an online parameter (derivative_constant, "
                              "enable, gain, "), message
    assert message.endswith("or a block state (counter.cv, integral.value) of test-counting, found 'nonesuch'")


def test_no_retain_and_other_controllers_keep_nothing():
    lines: list[str] = []
    profile = _profile()
    assert RetainStore.for_run(profile, "hold", CountingProgram(), enabled=False, say=lines.append) is None
    assert lines == [f"retain: --no-retain: {_store(profile, CountingProgram(), []).path} is neither read nor written"]
    other = load_profile(str(PROFILE), {"retain": {"names": NAMES, "controllers": ["hold"]},
                                        "controllers": {"other": {"kind": "state-feedback", "params": {
                                            "positions": ["arm_angle", "pendulum_angle"], "references": [0, 3.14],
                                            "Q": [1, 1, 1, 1], "R": 1, "outputs": ["voltage"]}}}})
    lines.clear()
    assert RetainStore.for_run(other, "other", CountingProgram(), say=lines.append) is None
    assert lines == ["retain: nothing kept for controller other (retain.controllers: hold)"]


def test_an_applied_online_change_is_written_by_the_poster_once():
    profile = _profile()
    program = CountingProgram()
    lines: list[str] = []
    store = _store(profile, program, lines)
    with Run(program=program, profile=profile) as run:
        store.attach(run.executor)
        request = run.executor.mailbox.post((("gain", 4.0),))
        assert request.wait(10.0)
        run.executor.mailbox.report(request)
        run.executor.mailbox.report(request)            # a second report of the same set writes nothing
        refused = run.executor.mailbox.post((("gain", 40.0),))
        wait_for(refused.done.is_set, 10.0, "the refusal")
        run.executor.mailbox.report(refused)            # a refused group is not reported
    record = read_record(store.path)
    assert record["values"]["gain"] == 4.0 and record["cycle"] == request.cycle and record["reason"] == "online change"
    assert store.writes == 1 and lines == [f"retain: wrote 4 values to {store.path} (online change, "
                                           f"cycle {request.cycle})"]
    assert json.loads(store.path.read_text())["record"]["fingerprint"] == store.fingerprint


def test_rtctl_validate_checks_the_names_against_each_controller_that_retains():
    from rtctl.scan.preflight import preflight

    profile = load_profile(str(PROFILE), {"retain": {"names": ["gain"]}})
    with pytest.raises(ConfigError) as caught:
        preflight(profile, every_controller=True, hmi=False)
    assert str(caught.value) == (f"{PROFILE}: retain.names[0]: expected an online parameter (none) or a block "
                                 "state (none) of state-feedback, found 'gain'")


def test_a_program_whose_set_cannot_be_read_is_one_line_not_a_dead_bridge():
    store = _written()
    program = _tuned()
    del program.states["counter.cv"]
    lines: list[str] = []
    store.say = lines.append
    store.save(program, 60, "online change", generation=1)
    assert lines == [f"retain: not written (online change, cycle 60): the program's set cannot be read: "
                     f"KeyError: 'counter.cv'; {store.path} keeps the previous set"]
    assert read_record(store.path)["cycle"] == 41


def test_cp1h_cart_pid190_words_are_checked_as_the_instruction_checks_them():
    from rtctl.scan.runtime import build_program

    profile = load_profile("cp1h-cart", {"retain": {"names": ["angle.proportional_band", "angle.integral_constant",
                                                              "swing.gain"]}})
    program = build_program(profile)
    store = RetainStore(profile, "plc-flow", program)
    program.set_parameter("angle.proportional_band", 250.0)        # 25.0 %, as an operator writes word P
    store.save(program, 10, "online change")
    fresh = build_program(profile)
    lines: list[str] = []
    RetainStore(profile, "plc-flow", fresh, say=lines.append).restore(fresh)
    assert fresh.parameters()["angle.proportional_band"] == 250.0, lines
    _values(store.path, **{"angle.integral_constant": 0.0})         # Tik 0 is no PID(190) word
    lines.clear()
    fresh = build_program(profile)
    RetainStore(profile, "plc-flow", fresh, say=lines.append).restore(fresh)
    assert "is refused by hmi register angle_Tik: PID(190) integral constant Tik, 1..8191 or 9999" in lines[0], lines
    assert fresh.parameters()["angle.proportional_band"] == 258.0     # the profile's word, nothing half-restored
