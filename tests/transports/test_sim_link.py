"""The simulated link's latency, jitter and lost samples (campaigns sweep them)."""

import math

import numpy as np

from rtctl.profile.loader import load_profile
from rtctl.scan.session import simulate
from rtctl.transports.sim import LinkImpairment


def test_latency_delays_the_command_and_an_exchange_longer_than_the_period_overruns():
    profile = load_profile("quanser-rip")
    ideal = simulate(profile, "lqr", duration=0.5)
    delayed = simulate(profile, "lqr", duration=0.5, link=LinkImpairment(latency=0.4e-3))
    assert delayed.fault is None and delayed.stats["overruns"] == 0
    assert not np.array_equal(ideal.states["pendulum_angle"], delayed.states["pendulum_angle"])
    zero = simulate(profile, "lqr", duration=0.5, link=LinkImpairment())
    assert np.array_equal(ideal.states["pendulum_angle"], zero.states["pendulum_angle"])   # an ideal link is no link
    slow = simulate(profile, "lqr", duration=0.5, link=LinkImpairment(latency=1.5e-3))
    assert slow.stats["overruns"] >= 20 and "consecutive overruns" in slow.fault


def test_lost_samples_are_bad_io_cycles_and_the_link_is_seeded():
    profile = load_profile("quanser-rip")
    link = LinkImpairment(jitter=0.5e-3, drop=0.05, seed=3)
    first, again = (simulate(profile, "lqr", duration=1.0, link=link) for _ in range(2))
    assert 20 < first.stats["io_bad_cycles"] < 100
    assert np.array_equal(first.states["pendulum_angle"], again.states["pendulum_angle"])
    other = simulate(profile, "lqr", duration=1.0, link=LinkImpairment(jitter=0.5e-3, drop=0.05, seed=4))
    assert other.stats["io_bad_cycles"] != first.stats["io_bad_cycles"] or not np.array_equal(
        first.states["pendulum_angle"], other.states["pendulum_angle"])
    assert math.isfinite(first.states["pendulum_angle"][-1])


def test_the_sim_counts_each_exchange_once_and_a_subclass_hook_keeps_the_contract():
    from rtctl.transports.base import Status, Transport
    from rtctl.transports.sim import SimTransport

    class Flaky(SimTransport):
        """Extends the read hook: every second read is lost after the plant was sampled."""

        def _read(self, t, raw_inputs):
            status = super()._read(t, raw_inputs)
            return Status.TIMEOUT if round(t * 1e3) % 2 else status

    profile = load_profile("quanser-rip")
    plain, flaky = SimTransport(profile), Flaky(profile)
    assert SimTransport.read is SimTransport._read and Flaky.read is Transport.read   # one call, or the contract's two
    for transport in (plain, flaky):
        raw_inputs, raw_outputs = [0.0] * len(transport.input_names), [0.0] * len(transport.output_names)
        assert transport.read(0.0, raw_inputs) == Status.NOT_OPEN
        assert transport.write(0.0, raw_outputs) == Status.NOT_OPEN
        with transport:
            for k in range(1, 7):
                transport.read(k * 1e-3, raw_inputs)
                transport.write(k * 1e-3, raw_outputs)
    # the folded read and write count once each; Transport's read counts what the extended hook answered
    assert plain.counts[Status.NOT_OPEN] == 2 and plain.counts[Status.OK] == 12 and sum(plain.counts) == 14
    assert (flaky.counts[Status.NOT_OPEN], flaky.counts[Status.OK], flaky.counts[Status.TIMEOUT]) == (2, 9, 3)
    assert sum(flaky.counts) == 14 and plain.x == flaky.x   # the lost reads still sampled the same plant
