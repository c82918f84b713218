"""Simulated plants: the plant contract, RK4 integration, the seed machines' models and the generic plants.

:func:`build` makes the profile's plant; read plant names from what it returns.
"""

from rtctl.plant.builder import build, require

__all__ = ["build", "require"]
