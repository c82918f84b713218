"""The ``rtctl`` command: a thin dispatcher to one module per subcommand.

Only the chosen subcommand's module is imported, so ``rtctl`` starts fast.
Every error the user can cause is one line on stderr and exit code 2; a
runtime fault exits 4 with its reason (README, "Exit codes", lists them all).
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import os
import sys

from rtctl import __version__
from rtctl.errors import RtctlError

#: subcommand -> (module, one line)
COMMANDS: dict[str, tuple[str, str]] = {
    "run": ("rtctl.commands.run", "run a profile's controller in real time (or --fast on the simulated clock)"),
    "sim": ("rtctl.commands.sim", "run a seed's experiments on the simulated plant and print their tables"),
    "design": ("rtctl.commands.design", "show the design behind a profile's controllers (Riccati, gains, filters)"),
    "profiles": ("rtctl.commands.profiles", "list the machine profiles"),
    "validate": ("rtctl.commands.validate", "check a profile; exit non-zero on error"),
    "tune": ("rtctl.commands.tune", "tune a controller's parameters in simulation"),
    "hil": ("rtctl.commands.hil", "plant emulators on real wire protocols, and closed-loop HIL tests"),
    "hmi": ("rtctl.commands.hmi", "the runtime's operator (Modbus TCP) register map"),
    "report": ("rtctl.commands.report", "figures and tables from a data log"),
    "doctor": ("rtctl.commands.doctor", "can this machine hold a profile's scan period?"),
    "campaign": ("rtctl.commands.campaign", "robustness campaigns and parameter sweeps on Dask (results in Parquet)"),
    "new": ("rtctl.commands.new", "write a folder for your own machine: profile, program, plant, tests, campaign"),
    "schema": ("rtctl.commands.schema", "print the JSON Schema of the profile format (editor completion and checks)"),
    "plugins": ("rtctl.commands.plugins", "list the plants, programs, transports and machines rtctl finds"),
}


class OneLineParser(argparse.ArgumentParser):
    """argparse with one-line errors and exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"{self.prog}: error: {message} (see '{self.prog} --help')\n")
        raise SystemExit(2)


def available() -> dict[str, tuple[str, str]]:
    return {name: entry for name, entry in COMMANDS.items() if importlib.util.find_spec(entry[0]) is not None}


def build_parser(command: str | None, commands: dict[str, tuple[str, str]]) -> OneLineParser:
    """The parser of ``rtctl`` over ``commands`` (:func:`available`), with ``command``'s options when it is one."""
    width = max(len(name) for name in commands)
    listing = "\n".join(f"  {name:<{width}}  {text}" for name, (_, text) in commands.items())
    parser = OneLineParser(prog="rtctl", formatter_class=argparse.RawDescriptionHelpFormatter,
                           description="rtctl: a real-time controller runtime in the style of a soft PLC.",
                           epilog=f"commands:\n{listing}\n\n'rtctl COMMAND --help' for a command's options.")
    parser.add_argument("--version", action="version", version=f"rtctl {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    if command in commands:
        module = importlib.import_module(commands[command][0])
        child = sub.add_parser(command, help=commands[command][1], description=commands[command][1])
        module.add_arguments(child)
        child.set_defaults(handler=module.main)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    command = next((a for a in argv if not a.startswith("-")), None)
    commands = available()
    parser = build_parser(command, commands)
    if command is not None and command not in commands:
        parser.error(f"unknown command {command!r}; commands: {', '.join(commands)}")
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    try:
        return int(args.handler(args) or 0)
    except RtctlError as exc:
        sys.stderr.write(f"rtctl {args.command}: error: {exc}\n")
        return exc.exit_code
    except KeyboardInterrupt:
        sys.stderr.write(f"rtctl {args.command}: interrupted\n")
        return 130
    except BrokenPipeError:  # stdout closed early ('rtctl report FILE | head'): stop quietly, as a shell tool does
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


if __name__ == "__main__":
    raise SystemExit(main())
