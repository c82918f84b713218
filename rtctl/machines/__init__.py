"""The seed machines, each a package on the same door a user's machine package uses.

``cp1h_cart``     seed 000: cart-pole on an Omron CP1H PLC, R88D-KP pulse-train servo
``quanser_rip``   seed 002: Quanser rotary inverted pendulum, 1 kHz
``gobilda_cart``  seed 001: cart-pole on a geared DC motor (goBilda 5202)

Each holds its plant model, its own programs, its design report, its
experiments and its campaign metrics, and registers them through rtctl's
``pyproject.toml`` entry points (``rtctl.plants``, ``rtctl.programs``,
``rtctl.machines``) exactly as an installed package would.  Nothing outside
this folder imports it (``tests/test_layers.py``): the core reaches a machine
only by the name its profile gives (``machine:``, :mod:`rtctl.machine`).
"""
