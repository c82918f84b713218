"""rtctl.testing: a profile's real executor stepped scan by scan, forced inputs, injected link faults."""

from __future__ import annotations

import math

import numpy as np
import pytest

import rtctl.api
from rtctl.errors import ConfigError
from rtctl.profile.loader import load_profile
from rtctl.scan.lifecycle import CycleStatus
from rtctl.scan.session import simulate
from rtctl.testing import SessionEnded, emulator, session
from rtctl.transports.base import Status

from tests.conftest import DATA

MINIMAL = DATA / "minimal.yaml"


def test_is_reached_through_the_public_api():
    assert rtctl.api.testing.session is session


def test_stepping_in_pieces_is_the_batch_run_scan_for_scan():
    profile = load_profile(str(MINIMAL))
    batch = simulate(profile, duration=0.2)
    with session(profile) as s:
        assert (s.step(1), s.step(49), s.step(150)) == (1, 49, 150)
        assert s.cycle == 200 and s.t == pytest.approx(0.199)
        run = s.trace()
    assert len(run.t) == len(batch.t) == 200
    np.testing.assert_array_equal(run.t, batch.t)
    for name in batch.inputs:
        np.testing.assert_array_equal(run.inputs[name], batch.inputs[name])
    np.testing.assert_array_equal(run.outputs["voltage"], batch.outputs["voltage"])
    np.testing.assert_array_equal(run.states["pendulum_angle"], batch.states["pendulum_angle"])
    np.testing.assert_array_equal(run.trace["u"], batch.trace["u"])


def test_values_are_read_by_name_and_by_source():
    with session(MINIMAL) as s:
        s.step_for(0.05)
        assert s.cycle == 50
        assert s["pendulum_angle"] == s["input:pendulum_angle"] == s.inputs["pendulum_angle"]
        assert s["voltage"] == s.outputs["voltage"]
        assert s["trace:u"] == s.signals["u"] == s["u"]
        assert s["state:pendulum_rate"] == s.states["pendulum_rate"]
        assert abs(s["applied:voltage"]) <= 18.0
        with pytest.raises(KeyError, match="arm_angle, pendulum_angle"):
            s["input:cart"]
        with pytest.raises(KeyError, match="no input, output, trace signal or plant state 'cart'"):
            s["cart"]


def test_a_forced_input_is_what_the_program_sees_until_released():
    with session(MINIMAL) as s:
        s.step(10)
        s.force("pendulum_angle", 3.2)      # rad, near upright (180 deg): the program keeps balancing
        s.step(20)
        assert s["pendulum_angle"] == 3.2 and s.forced == {"pendulum_angle": 3.2}
        assert s.executor.image.raw_inputs[1] != pytest.approx(3.2 * 4096 / (2 * math.pi))  # the plant's reading
        s.release("pendulum_angle")
        s.step(1)
        assert s.forced == {} and s["pendulum_angle"] != 3.2
        s.force("arm_angle", 0.25, scans=3)
        s.step(3)
        assert s["arm_angle"] == 0.25
        s.step(1)
        assert s["arm_angle"] != 0.25 and s.forced == {}
        run = s.trace()
    assert np.all(run.inputs["pendulum_angle"][10:30] == 3.2)
    assert run.inputs["pendulum_angle"][9] != 3.2 and run.inputs["pendulum_angle"][30] != 3.2
    with pytest.raises(ConfigError, match=r"force: no input channel 'cart'; the profile's io.inputs are arm_angle, pendulum_angle"), session(MINIMAL) as s:
        s.force("cart", 1.0)


def test_timed_out_reads_hold_then_write_the_safe_outputs_then_recover():
    with session(MINIMAL) as s:   # hold_cycles 3, fault_cycles 50 (defaults)
        s.step(20)
        held = s.applied["voltage"]
        s.link_fault("timeout", scans=5)
        statuses = []
        for _ in range(6):
            s.step(1)
            statuses.append(CycleStatus(s.executor.cycle_status).name)
        assert statuses == ["HELD", "HELD", "HELD", "SAFE", "SAFE", "OK"]
        assert s.executor.image.raw_outputs != [held] and s.state == "active"
        assert s.stats["io_bad_cycles"] == 5
        assert s.executor.transport.inner.counts[Status.OK] >= 26  # the plant was still sampled


def test_nan_reads_fault_the_runtime_after_fault_cycles_and_end_the_session():
    with session(MINIMAL) as s:
        s.step(5)
        s.link_fault("nan", channels=["arm_angle"])
        assert s.step(100) == 50
        assert s.state == "fault" and s.fault.startswith("I/O fault: non_finite for 50 consecutive cycles")
        assert s.applied == {"voltage": 0.0}
        with pytest.raises(SessionEnded, match="fault"):
            s.step(1)


def test_a_lost_link_stays_down_until_restored_then_reconnects():
    with session(MINIMAL) as s:
        s.step(5)
        sent = list(s.executor.transport.inner.last_written)
        s.link_fault("disconnected", on="both")
        s.step(20)
        assert s.executor.cycle_io == Status.DISCONNECTED and s.state == "active"
        assert s.executor.transport.inner.last_written == sent   # nothing reached the plant
        s.restore_link()
        s.step_for(0.2)     # past the reconnect back-off (50 ms first)
        assert s.executor.cycle_io == 0 and CycleStatus(s.executor.cycle_status) is CycleStatus.OK


def test_a_failed_write_does_not_reach_the_plant():
    with session(MINIMAL) as s:
        s.step(10)
        before = list(s.executor.transport.inner.last_written)
        s.link_fault("crc_error", scans=2, on="write")
        s.step(2)
        assert s.executor.transport.inner.last_written == before
        assert s.executor.cycle_io == Status.CRC_ERROR
        s.step(1)
        assert s.executor.cycle_io == 0


def test_step_until_returns_the_time_or_fails_with_the_values():
    with session(MINIMAL) as s:
        t = s.step_until(lambda s: s.cycle >= 30, within=1.0)
        assert t == pytest.approx(0.029)
        with pytest.raises(AssertionError, match=r"within 0.01 s of scan time .* state active"):
            s.step_until(lambda s: s["pendulum_angle"] > 100.0, within=0.01)


def test_online_parameters_change_at_the_boundary_or_not_at_all():
    with session(MINIMAL) as s:
        s.step(1)
        with pytest.raises(ConfigError, match="no online parameter 'gain'"):
            s.set_parameters(gain=2.0)
        s.step(1)
        assert s.state == "active"


def test_closing_stops_the_runtime_through_its_stop_path():
    s = session(MINIMAL)
    s.step(50)
    s.close()
    s.close()
    assert s.state == "stopped" and s.executor.stop_reason == "test session closed"
    assert s.executor.cycle_status == CycleStatus.STOPPED
    assert s.executor.transport.inner.last_written == s.executor.output_stage.safe_raw()
    with pytest.raises(SessionEnded, match="stopped"):
        s.step(1)


def test_arguments_are_checked():
    with session(MINIMAL) as s:
        for bad in (-1, 1.5, True):
            with pytest.raises(ValueError, match="whole number"):
                s.step(bad)
        with pytest.raises(ValueError, match="one of timeout"):
            s.link_fault("flaky")
        with pytest.raises(ValueError, match="on='read'"):
            s.link_fault("nan", on="write")
    with pytest.raises(ConfigError, match="no controller 'nope'"):
        session(MINIMAL, "nope")


def test_overrides_and_initial_state_reach_the_run():
    with session(MINIMAL, overrides={"plant": {"initial": {"pendulum_angle": "10 deg"}}}) as s:
        assert s.states["pendulum_angle"] == pytest.approx(math.radians(10))
    with session(MINIMAL, initial={"arm_angle": 0.5}) as s:
        assert s.states["arm_angle"] == 0.5


MODBUS_LINK = """
  links:
    modbus-tcp:
      inputs:
        - {signal: arm_angle, address: 0, type: uint16}
        - {signal: pendulum_angle, address: 1, type: uint16}
      outputs:
        - {signal: voltage, address: 10, type: int16}
"""


def test_emulator_serves_the_profile_on_loopback_and_stops(tmp_path):
    text = MINIMAL.read_text().replace("\ncontroller:", MODBUS_LINK.rstrip() + "\ncontroller:")
    text = text.replace("period: 1 ms", "period: 100 ms")   # a 50 ms reply budget: a loaded CPU does not time it out
    path = tmp_path / "minimal-modbus.yaml"
    path.write_text(text)
    profile = load_profile(str(path))
    from rtctl.scan.runtime import build_transport

    with emulator(path) as url:
        assert url.startswith("modbus-tcp://127.0.0.1:")
        link = build_transport(profile, url)
        with link:
            raw = [0.0, 0.0]
            assert link.read(0.0, raw) == Status.OK
            assert link.write(0.0, [0.0]) == Status.OK
        assert raw[1] == pytest.approx(183 * 4096 / 360, abs=2)  # 3 deg from upright (180 deg), 4096 counts a turn
    with pytest.raises(RuntimeError, match="io.links.modbus-tcp is required"):
        with emulator(MINIMAL):
            pass
