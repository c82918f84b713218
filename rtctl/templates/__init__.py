"""What ``rtctl new NAME --template T`` writes: one folder per template, rendered by :mod:`rtctl.commands.new`.

Each folder holds ``profile.yaml`` (written as ``NAME/NAME.yaml``), ``program.py``
(the program, written with :mod:`rtctl.blocks` against :mod:`rtctl.api` only),
``test_profile.py`` (written as ``NAME/test_MODULE.py``, pytest with
:mod:`rtctl.testing`), ``campaign.yaml`` and ``README.md``; ``motor-speed`` also
``plant.py`` (a :class:`~rtctl.api.PlantModel` subclass).  ``__NAME__`` in a file
becomes the machine's name, ``__MODULE__`` its Python identifier (``-`` as ``_``).
"""

#: template -> one line for ``rtctl new --help``
TEMPLATES: dict[str, str] = {
    "tank-level": "a tank's level held by a PI block on its inflow pump; a block-diagram plant in the profile",
    "motor-speed": "a DC motor's speed held by a PID block on its voltage; the motor a PlantModel in plant.py",
    "blank": "a first-order plant (transfer-function) and a minimal PI program, to make your own",
}
