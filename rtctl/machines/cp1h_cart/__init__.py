"""Seed 000's cart-pole on an Omron CP1H PLC (R88D-KP pulse-train servo): the ``cp1h-cart`` machine.

What is here, one module each:

``servo_cart_pole``   the plant model (entry point ``servo-cart-pole``)
``plc_cart``          the working flow: zoning, swing-up rungs, two PID(190) summed (``plc-flow``)
``plc_flow``          the seed's flow as printed, Fig. 5 (``plc-flow-fig5``)
``plc_inputs``        the input rung both flows share; ``energy_pump``: the swing-up rungs
``design``            ``rtctl design``: the LQR-designed PID gains (``design_model``: the error
                      model and the algebraic method; ``design_loops``: gear inference and the
                      two-loop design)
``experiments``       ``rtctl sim``: swing-up, Table II's stability trials, hold, push, robustness,
                      gear sweep (``cart_outcomes``: what they share)
``campaign_metrics``  the S / MS / US score of a campaign trial

Its profile is ``firmware_profiles/cp1h-cart.yaml`` (:data:`PROFILE`), its
campaigns ``campaigns/cp1h-cart-*.yaml`` (:data:`CAMPAIGNS`).
"""

from __future__ import annotations

from rtctl.api import ModuleMachine

#: the profile of this machine (a name on the profile search path)
PROFILE = "cp1h-cart"
#: its campaign specs, relative to the checkout
CAMPAIGNS = ("campaigns/cp1h-cart-mass-length-noise.yaml", "campaigns/cp1h-cart-swing-up.yaml",
             "campaigns/cp1h-cart-swing-up-grid.yaml", "campaigns/cp1h-cart-swing-up-wide.yaml")


class Cp1hCart(ModuleMachine):
    """Seed 000 cart-pole, CP1H PLC + R88D-KP servo: PID(190) flows, their design report and experiments."""

    name = "cp1h-cart"
    summary = __doc__.splitlines()[0]
    experiments_module = ".experiments"
    design_module = ".design"
    metrics_module = ".campaign_metrics"


#: the entry point of ``rtctl.machines``
machine = Cp1hCart()
