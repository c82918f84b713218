"""The runtime's Modbus register map: profile entries -> addresses, words and checks.

Built once from the profile's ``hmi.registers`` (see
:class:`rtctl.profile.schema.HmiRegister`).  ``param:`` sources are holding
registers (function codes 3, 6, 16, 23); every other source is an input
register (function code 4).  The engineering value of a register is
``raw * scale + offset`` in SI ``unit``; 32-bit values (``int32``, ``uint32``,
``float32``) take two registers, high word first.

Writes are checked here, before anything reaches the program:

* a write must cover whole values and whole groups (a 32-bit value written as
  two single-register writes is refused, so it can never apply half);
* only ``writable`` registers, and none in read-only mode;
* the engineering value within ``minimum``/``maximum`` (for a set point the
  range the machine can hold, checked against ``travel`` / ``balance`` when
  the profile is loaded: ``within``);
* PID(190) words within the instruction's ranges (``check``).

A write further than ``max_step`` from the present value is refused when the
scan applies it (:class:`rtctl.scan.lifecycle.Mailbox`: it needs the value of
that cycle), through the same refusal path.

A refusal is a Modbus exception code (:data:`ILLEGAL_ADDRESS`,
:data:`ILLEGAL_VALUE`) and a one-line reason.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Mapping, Sequence

from rtctl.errors import ConfigError
from rtctl.profile.record import record
from rtctl.profile.schema import HmiRegister
from rtctl.units import UNITS

#: Modbus exception codes used for refusals
ILLEGAL_FUNCTION = 1
ILLEGAL_ADDRESS = 2
ILLEGAL_VALUE = 3
DEVICE_FAILURE = 4
DEVICE_BUSY = 6

SOURCE_KINDS = ("input", "output", "trace", "stats", "status", "param")

_WORDS = {"int16": 1, "uint16": 1, "int32": 2, "uint32": 2, "float32": 2}
_STRUCT = {"int16": ">h", "uint16": ">H", "int32": ">i", "uint32": ">I", "float32": ">f"}
_RANGE = {"int16": (-32768, 32767), "uint16": (0, 65535),
          "int32": (-2**31, 2**31 - 1), "uint32": (0, 2**32 - 1)}

#: PID(190) parameter-word checks: (lowest, highest, extra allowed words, what the word is)
PID190_CHECKS: dict[str, tuple[int, int, tuple[int, ...], str]] = {
    "pid190-p": (1, 9999, (), "proportional band P, 0.1 % units, 1..9999 (0.1..999.9 %)"),
    "pid190-ti": (1, 8191, (9999,), "integral constant Tik, 1..8191 or 9999 (no integral)"),
    "pid190-td": (0, 8191, (), "derivative constant Tdk, 0..8191 (0 = no derivative)"),
}


@record
class Register:
    """One resolved map entry."""

    config: HmiRegister
    table: str          #: "input" or "holding"
    kind: str           #: source kind: input, output, trace, stats, status, param
    target: str         #: source name after the colon
    words: int          #: registers it occupies

    @property
    def address(self) -> int:
        return self.config.address

    @property
    def end(self) -> int:
        """One past the last register address."""
        return self.config.address + self.words

    def encode(self, value: float) -> tuple[int, ...]:
        """Engineering value (SI) -> register words; integers are rounded and clamped."""
        c = self.config
        raw = (value - c.offset) / c.scale
        if c.type == "float32":
            if math.isfinite(raw) and abs(raw) > 3.4028234e38:
                raw = math.copysign(math.inf, raw)
            packed = struct.pack(">f", raw)
        else:
            low, high = _RANGE[c.type]
            if math.isnan(raw):
                raw_int = 0
            elif math.isinf(raw):
                raw_int = high if raw > 0 else low
            else:
                raw_int = min(max(round(raw), low), high)
            packed = struct.pack(_STRUCT[c.type], raw_int)
        return struct.unpack(">%dH" % self.words, packed)

    def raw(self, words: Sequence[int]) -> float:
        """Register words -> raw value (integer for integer types)."""
        packed = struct.pack(">%dH" % self.words, *words)
        return struct.unpack(_STRUCT[self.config.type], packed)[0]

    def decode(self, words: Sequence[int]) -> float:
        """Register words -> engineering value (SI)."""
        return self.raw(words) * self.config.scale + self.config.offset

    def refusal(self, words: Sequence[int]) -> str | None:
        """Why a write of ``words`` is refused (range or PID(190) check), or None."""
        c = self.config
        raw = self.raw(words)
        if c.type == "float32" and not math.isfinite(raw):
            return f"{c.name}: not a finite number"
        if c.check != "none":
            low, high, extra, what = PID190_CHECKS[c.check]
            if not (low <= raw <= high or raw in extra):
                return f"{c.name}: PID(190) {what}; got {raw:g}"
        value = self.decode(words)
        tolerance = 1e-9 * max(1.0, abs(value))
        unit = "" if c.unit == "1" else f" {c.unit}"
        if c.minimum is not None and value < c.minimum - tolerance:
            return f"{c.name}: {value:g} below the minimum {c.minimum:g}{unit}"
        if c.maximum is not None and value > c.maximum + tolerance:
            return f"{c.name}: {value:g} above the maximum {c.maximum:g}{unit}"
        return None


#: the runtime's answer to a write it applied as a ramp (``on_large_step: ramp``): the holding words keep the
#: scan's present value, refreshed as it ramps, not the written target
RAMPED = (0, "ramped")


class WriteRefused(Exception):
    """A write the map refuses; ``code`` is the Modbus exception code."""

    def __init__(self, code: int, reason: str) -> None:
        super().__init__(reason)
        self.code = code
        self.reason = reason


class RegisterMap:
    """The resolved register map of one profile.

    Parameters
    ----------
    registers
        The profile's ``hmi.registers``.
    read_only
        Refuse every write (the holding registers are still readable).
    where
        Prefix for error messages, e.g. ``"cp1h-cart.yaml: hmi.registers"``.
    """

    def __init__(self, registers: Sequence[HmiRegister], read_only: bool = False,
                 where: str = "hmi.registers") -> None:
        self.read_only = read_only
        entries = [_resolve(r, f"{where}[{i}]") for i, r in enumerate(registers)]
        self.registers: tuple[Register, ...] = tuple(entries)
        self.input = tuple(sorted((r for r in entries if r.table == "input"), key=lambda r: r.address))
        self.holding = tuple(sorted((r for r in entries if r.table == "holding"), key=lambda r: r.address))
        for table in (self.input, self.holding):
            for a, b in zip(table, table[1:]):
                if b.address < a.end:
                    raise ConfigError(f"{where}: {b.config.name!r} at {b.address} overlaps "
                                      f"{a.config.name!r} ({a.address}..{a.end - 1}); expected distinct addresses")
        names = [r.config.name for r in entries]
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise ConfigError(f"{where}: register names must be unique; found {duplicates} more than once")
        self.groups: dict[str, tuple[Register, ...]] = {}
        for r in self.holding:
            if r.config.group:
                self.groups[r.config.group] = self.groups.get(r.config.group, ()) + (r,)
        self._by_address = {("input", a): r for r in self.input for a in range(r.address, r.end)}
        self._by_address.update({("holding", a): r for r in self.holding for a in range(r.address, r.end)})

    def at(self, table: str, address: int) -> Register | None:
        """The register of ``table`` ("input"/"holding") that covers ``address``."""
        return self._by_address.get((table, address))

    def decode_write(self, address: int, words: Sequence[int]) -> tuple[tuple[str, float], ...]:
        """Check a holding-register write and turn it into program-parameter changes.

        Returns
        -------
        The ``(parameter, SI value)`` pairs to apply together, in address order.

        Raises
        ------
        WriteRefused
            With the Modbus exception code and the reason; nothing is applied.
        """
        if self.read_only:
            raise WriteRefused(ILLEGAL_ADDRESS, "the HMI server is read-only")
        end = address + len(words)
        touched: list[Register] = []
        position = address
        while position < end:
            register = self.at("holding", position)
            if register is None:
                raise WriteRefused(ILLEGAL_ADDRESS, f"no holding register at {position}")
            if register.address != position or register.end > end:
                raise WriteRefused(ILLEGAL_ADDRESS, f"{register.config.name}: a {register.config.type} at "
                                   f"{register.address}..{register.end - 1} must be written whole in one request")
            if not register.config.writable:
                raise WriteRefused(ILLEGAL_ADDRESS, f"{register.config.name} is not writable")
            touched.append(register)
            position = register.end
        return self._changes(touched, lambda register: words[register.address - address:register.end - address])

    def decode_values(self, values: Mapping[str, float]) -> tuple[tuple[str, float], ...]:
        """Check a write of engineering values by register name (the web dashboard's form).

        The same rules as :meth:`decode_write`: writable holding registers only,
        whole groups, and the range and PID(190) checks on the word the value
        becomes (a value the register's type cannot hold is refused, not clamped).

        Returns
        -------
        The ``(parameter, SI value)`` pairs to apply together, in address order.

        Raises
        ------
        WriteRefused
            With the Modbus exception code and the reason; nothing is applied.
        """
        if self.read_only:
            raise WriteRefused(ILLEGAL_ADDRESS, "the HMI server is read-only")
        by_name = {r.config.name: r for r in self.holding}
        touched: list[Register] = []
        for name in values:
            register = by_name.get(name)
            if register is None:
                raise WriteRefused(ILLEGAL_ADDRESS, f"no holding register named {name!r}")
            if not register.config.writable:
                raise WriteRefused(ILLEGAL_ADDRESS, f"{name} is not writable")
            touched.append(register)
        touched.sort(key=lambda r: r.address)

        def words_of(register: Register) -> tuple[int, ...]:
            c = register.config
            value = float(values[c.name])
            if not math.isfinite(value):
                raise WriteRefused(ILLEGAL_VALUE, f"{c.name}: not a finite number")
            if c.type in _RANGE:
                low, high = _RANGE[c.type]
                raw = round((value - c.offset) / c.scale)
                if not low <= raw <= high:
                    raise WriteRefused(ILLEGAL_VALUE, f"{c.name}: {value:g} {c.unit} is raw {raw}, outside the "
                                                      f"{c.type} range {low}..{high}")
            return register.encode(value)

        return self._changes(touched, words_of)

    def _changes(self, touched: Sequence[Register], words_of) -> tuple[tuple[str, float], ...]:
        """Whole groups, then each register's words (``words_of(register)``) checked and decoded, in order."""
        self._check_groups(touched)
        changes = []
        for register in touched:
            words = words_of(register)
            reason = register.refusal(words)
            if reason is not None:
                raise WriteRefused(ILLEGAL_VALUE, reason)
            changes.append((register.target, register.decode(words)))
        return tuple(changes)

    def _check_groups(self, touched: Sequence[Register]) -> None:
        """Refuse a write that covers part of a group."""
        names = {r.config.name for r in touched}
        for register in touched:
            group = register.config.group
            if group and not all(m.config.name in names for m in self.groups[group]):
                members = ", ".join(m.config.name for m in self.groups[group])
                raise WriteRefused(ILLEGAL_ADDRESS, f"group {group!r} ({members}) must be written in one request")

    def rows(self) -> list[dict[str, object]]:
        """One JSON-able row per register, in table then address order (``rtctl hmi map``)."""
        rows = []
        for r in self.input + self.holding:
            c = r.config
            rows.append({
                "table": r.table, "address": c.address, "words": r.words, "name": c.name,
                "type": c.type, "unit": c.unit, "scale": c.scale, "offset": c.offset,
                "writable": bool(c.writable and not self.read_only),
                "minimum": c.minimum, "maximum": c.maximum, "max_step": c.max_step, "within": c.within,
                "check": c.check,
                "group": c.group, "source": c.source, "controllers": list(c.controllers),
            })
        return rows

    def format(self) -> str:
        """The map as a fixed-width table."""
        header = ("table", "address", "name", "type", "unit", "scaling", "writable", "range", "source")
        lines = [header]
        for row in self.rows():
            span = str(row["address"]) if row["words"] == 1 else f"{row['address']}-{row['address'] + row['words'] - 1}"
            scaling = f"raw*{row['scale']:g}" + (f"{row['offset']:+g}" if row["offset"] else "")
            low = "" if row["minimum"] is None else f"{row['minimum']:g}"
            high = "" if row["maximum"] is None else f"{row['maximum']:g}"
            limits = f"{low}..{high}" if (low or high) else ""
            if row["max_step"] is not None:
                limits += f" step {row['max_step']:g}"
            if row["within"]:
                limits += f" in {row['within']}"
            if row["check"] != "none":
                limits = (limits + " " if limits else "") + str(row["check"])
            writable = "yes" if row["writable"] else "no"
            if row["group"]:
                writable += f" (group {row['group']})"
            lines.append(("IR" if row["table"] == "input" else "HR", span, row["name"], row["type"],
                          row["unit"], scaling, writable, limits, row["source"]))
        widths = [max(len(str(line[i])) for line in lines) for i in range(len(header))]
        return "\n".join("  ".join(str(v).ljust(w) for v, w in zip(line, widths)).rstrip() for line in lines)


def served_registers(registers: Sequence[HmiRegister], controller: str) -> tuple[HmiRegister, ...]:
    """The entries served while ``controller`` runs: those without a ``controllers`` list, or naming it.

    One profile map can so carry each controller's own parameters and trace
    signals (the PID(190) words of a PLC flow, an LQR's gains) beside the
    words every controller has (state, fault, cycle, channels, statistics).
    """
    return tuple(r for r in registers if not r.controllers or controller in r.controllers)


def _resolve(register: HmiRegister, where: str) -> Register:
    kind, _, target = register.source.partition(":")
    if kind not in SOURCE_KINDS or not target:
        raise ConfigError(f"{where}.source: expected one of {', '.join(k + ':NAME' for k in SOURCE_KINDS)}; "
                          f"found {register.source!r}")
    if register.type not in _WORDS:
        raise ConfigError(f"{where}.type: expected one of {', '.join(_WORDS)}; found {register.type!r}")
    if register.unit not in UNITS:
        raise ConfigError(f"{where}.unit: expected an SI dimension ({', '.join(UNITS)}); found {register.unit!r}")
    if register.scale == 0.0 or not math.isfinite(register.scale):
        raise ConfigError(f"{where}.scale: expected a finite non-zero number; found {register.scale!r}")
    table = "holding" if kind == "param" else "input"
    if register.writable and table != "holding":
        raise ConfigError(f"{where} ({register.name}): only param: registers can be writable; "
                          f"found writable with source {register.source!r}")
    if register.group and table != "holding":
        raise ConfigError(f"{where} ({register.name}): groups are for param: registers; found {register.source!r}")
    if register.check != "none" and register.type not in ("int16", "uint16", "int32", "uint32"):
        raise ConfigError(f"{where} ({register.name}): a PID(190) check needs an integer type; found {register.type}")
    words = _WORDS[register.type]
    if register.address + words > 65536:
        raise ConfigError(f"{where} ({register.name}): address {register.address} + {words} words passes 65535")
    return Register(register, table, kind, target, words)
