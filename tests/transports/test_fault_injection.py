"""FaultInjector: the exchanges it is told to fail return the field's Status; the others reach the link."""

from __future__ import annotations

import math

from rtctl.profile.loader import load_profile
from rtctl.transports.base import Status
from rtctl.transports.fault_injection import FaultInjector
from rtctl.transports.sim import SimTransport

from tests.conftest import DATA


def injector() -> FaultInjector:
    link = FaultInjector(SimTransport(load_profile(str(DATA / "minimal.yaml"))))
    link.open()
    return link


def test_counted_read_faults_then_the_links_own_reads():
    link = injector()
    raw = [0.0, 0.0]
    assert link.read(0.0, raw) == Status.OK
    good = list(raw)
    link.fail("timeout", 2, "read", ())
    assert [link.read(0.001 * k, raw) for k in (1, 2, 3)] == [Status.TIMEOUT, Status.TIMEOUT, Status.OK]
    assert link.inner.counts[Status.OK] == 4          # the failed reads still sampled the plant
    link.fail("nan", 1, "read", (1,))
    assert link.read(0.004, raw) == Status.OK and math.isnan(raw[1]) and raw[0] == good[0]


def test_failed_writes_do_not_reach_the_link_and_a_lost_link_does_not_reconnect():
    link = injector()
    assert link.write(0.0, [100.0]) == Status.OK
    link.fail("disconnected", -1, "both", ())
    assert link.write(0.001, [200.0]) == Status.DISCONNECTED
    assert link.inner.last_written == [100.0]
    assert link.reconnect() is False
    link.restore()
    assert link.reconnect() is True and link.write(0.002, [200.0]) == Status.OK
    assert link.inner.last_written == [200.0]
    link.close()
    assert not link.inner.is_open
