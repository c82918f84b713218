"""Seed 001's cart-pole on a geared DC motor (goBilda 5202): the ``gobilda-cart`` machine.

What is here, one module each:

``motor_cart_pole``   the plant model (entry point ``motor-cart-pole``)
``design``            ``rtctl design``: LQR + pre-compensator, the two PDs, the MPC, on the plant's
                      linear model
``experiments``       ``rtctl sim``: Table II for LQR, PD and MPC (``performance``: the seed's
                      metrics, eqs. 41-48)
``campaign_metrics``  Table II's figures and Table I's objectives of a campaign trial

The controllers themselves are general (:mod:`rtctl.control.cart_lqr`,
:mod:`rtctl.control.pd`, :mod:`rtctl.control.mpc`).  Its profile is
``firmware_profiles/gobilda-cart.yaml`` (:data:`PROFILE`), its campaign
``campaigns/gobilda-cart-motor-error.yaml`` (:data:`CAMPAIGNS`).
"""

from __future__ import annotations

from rtctl.api import ModuleMachine

PROFILE = "gobilda-cart"
CAMPAIGNS = ("campaigns/gobilda-cart-motor-error.yaml",)


class GobildaCart(ModuleMachine):
    """Seed 001 cart-pole on a goBilda DC motor: Table II of LQR, PD and MPC, and their design."""

    name = "gobilda-cart"
    summary = __doc__.splitlines()[0]
    experiments_module = ".experiments"
    design_module = ".design"
    metrics_module = ".campaign_metrics"


#: the entry point of ``rtctl.machines``
machine = GobildaCart()
