"""Seed 002's Quanser rotary inverted pendulum at 1 kHz: the ``quanser-rip`` machine.

What is here, one module each:

``rotary_pendulum``   the plant model (entry point ``rotary-pendulum``)
``design``            ``rtctl design``: LQR, FO-LQR and AFO-LQR gains, the Oustaloup filters, the
                      velocity estimator's Kalman gain
``experiments``       ``rtctl sim``: experiments 1-5 and Table III's KBMs; their scenarios are
                      what a campaign's ``experiment:`` names
``tuning``            ``rtctl tune``: the seed's parameter search (section II-C)
``campaign_metrics``  the KBMs of a campaign trial

The controllers themselves are general (:mod:`rtctl.control.folqr`,
:mod:`rtctl.control.fractional`, :mod:`rtctl.control.estimators`).  Its
profile is ``firmware_profiles/quanser-rip.yaml`` (:data:`PROFILE`), its
campaign ``campaigns/quanser-rip-friction-latency.yaml`` (:data:`CAMPAIGNS`).
"""

from __future__ import annotations

from rtctl.machine import ModuleMachine, Scenario   # not rtctl.api: its plant and transport helpers are not needed here

PROFILE = "quanser-rip"
CAMPAIGNS = ("campaigns/quanser-rip-friction-latency.yaml",)


class QuanserRip(ModuleMachine):
    """Seed 002 rotary inverted pendulum: (A)FO-LQR, experiments 1-5 with their KBMs, the seed's tuning."""

    name = "quanser-rip"
    summary = __doc__.splitlines()[0]
    experiments_module = ".experiments"
    design_module = ".design"
    metrics_module = ".campaign_metrics"

    def scenario(self, name, duration):
        from rtctl.machines.quanser_rip import experiments

        scene = experiments.scenario(name, duration)
        return Scenario(initial={"pendulum_angle": scene.initial_tilt}, disturbances=tuple(scene.disturbances))

    def tune(self, profile, controller, options, engine):
        from rtctl.machines.quanser_rip import tuning

        return tuning.tune_profile(profile, controller, options, engine)


#: the entry point of ``rtctl.machines``
machine = QuanserRip()
