"""A program's blocks reached by name: ``block.parameter`` online parameters and ``block.state`` retained values.

:class:`BlockSet` is a mixin for :class:`~rtctl.control.program.Program`.  A
program lists its blocks once, in its constructor::

    class Tank(BlockSet, Program):
        def __init__(self, params):
            super().__init__()
            self.level = Pid(gain=2.0, integral_time=30.0, output_low=0.0, output_high=100.0)
            self.pump_delay = TON(5.0)
            self.named_blocks = {"level": self.level, "pump_delay": self.pump_delay}

and the program contract's ``parameters()`` / ``set_parameter(name, value)``
and ``retained_state()`` / ``restore_state(values)`` then answer for all of
them: ``level.gain``, ``pump_delay.preset_time``, ``level.integral`` ... as a
profile's ``param:`` registers and ``retain:`` list name them.  A name that is
not a block's, or a value a block refuses, raises ConfigError before anything
changes; a restore is checked whole, every block, before any block is written.
"""

from __future__ import annotations

from collections.abc import Mapping

from rtctl.blocks.block import Block
from rtctl.errors import ConfigError


class BlockSet:
    """Mixin: a Program's online parameters and retained state from its ``named_blocks``."""

    kind: str
    #: the program's blocks by the name a profile uses for them (insertion order is the listing order)
    named_blocks: Mapping[str, Block] = {}

    def parameters(self) -> dict[str, float]:
        return {f"{name}.{key}": value for name, block in self.named_blocks.items()
                for key, value in block.parameters().items()}

    def set_parameter(self, name: str, value: float) -> None:
        block, key = self._block_for(name, self.parameters())
        block.set_parameter(key, value)

    def retained_state(self) -> dict[str, float]:
        return {f"{name}.{key}": value for name, block in self.named_blocks.items()
                for key, value in block.retained().items()}

    def restore_state(self, values: Mapping[str, float]) -> None:
        kept = self.retained_state()
        unknown = sorted(set(values) - set(kept))
        if unknown:
            raise ConfigError(f"{self.kind}: no retained state {', '.join(map(repr, unknown))}; "
                              f"it keeps {sorted(kept)}")
        per_block: dict[str, dict[str, float]] = {}
        for name, value in values.items():
            block_name, _, key = name.partition(".")
            per_block.setdefault(block_name, {})[key] = value
        checked = [(self.named_blocks[block_name], self.named_blocks[block_name].check_restore(state))
                   for block_name, state in per_block.items()]
        for block, state in checked:
            block._restore(state)

    def _block_for(self, name: str, known: Mapping[str, float]) -> tuple[Block, str]:
        block_name, _, key = name.partition(".")
        block = self.named_blocks.get(block_name)
        if block is None or name not in known:
            raise ConfigError(f"{self.kind}: no online parameter {name!r}; it has {sorted(known)}")
        return block, key
