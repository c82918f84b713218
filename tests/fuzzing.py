"""Mutants of the shipped profiles, CLI arguments and log files, and the oracle every one must satisfy.

Shared by the property-based tests (``tests/test_fuzz_inputs.py``, Hypothesis
drives the ``random.Random`` each function takes) and the long run
``scripts/fuzz.py``.  The oracle: rtctl turns each input into exit 0 (or
another documented code), or one error line and exit 2 -- never a traceback --
and a profile that validates also starts (``run --fast``), and keeps every
value it writes inside its channels' limits.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import random
import signal
from pathlib import Path
from typing import Any

import yaml

from rtctl import cli

REPO = Path(__file__).resolve().parents[1]
PROFILES = ("cp1h-cart", "quanser-rip", "gobilda-cart")
#: exit codes the CLI documents (README "Exit codes")
EXIT_CODES = {0, 1, 2, 3, 4}

INTERESTING: tuple[Any, ...] = (
    math.nan, math.inf, -math.inf, "1e400", "-1e400 V", "nan", ".nan ms", 0, -1, 1e-300, 1e300, 10**30, 2**63,
    -(2**31), "", "abc", "45 deg", "10 ms", "1e400 Hz", "5 kHz", True, None, [], {}, [1, 2], [2, 1], [0, 0],
    [[[]]], {"x": 1}, [math.nan, 1.0], [1.0, math.inf], "!!python/object:os.system", "\u00e9\u00e8", 1.5,
)


# -- profiles ---------------------------------------------------------------------------------

def profile_data(name: str) -> dict:
    return yaml.safe_load((REPO / "firmware_profiles" / f"{name}.yaml").read_text(encoding="utf-8"))


def _paths(node: Any, prefix: tuple = ()) -> list[tuple]:
    paths = [prefix]
    if isinstance(node, dict):
        for key, value in node.items():
            paths += _paths(value, prefix + (key,))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            paths += _paths(value, prefix + (i,))
    return paths


def _get(node: Any, path: tuple) -> Any:
    for part in path:
        node = node[part]
    return node


def _numeric_twist(rng: random.Random, value: Any) -> Any:
    if isinstance(value, bool):
        return not value
    if isinstance(value, (int, float)):
        return rng.choice([-value, 0, value * 1e6, value * 1e-6, value + 1, -abs(value) - 1, math.nan, math.inf])
    if isinstance(value, list) and len(value) == 2:
        return rng.choice([[value[1], value[0]], [value[0], value[0]], [value[0]], value + value])
    if isinstance(value, str) and value[:1].isdigit():
        number, _, unit = value.partition(" ")
        return rng.choice([f"-{value}", f"1e400 {unit}", f"nan {unit}", f"{number} parsecs", f"0 {unit}"])
    return rng.choice(INTERESTING)


def mutate_data(rng: random.Random, data: dict, mutations: int = 1) -> dict:
    """``data`` with ``mutations`` random edits: a value replaced or twisted, a key dropped or added, a list emptied."""
    data = json.loads(json.dumps(data, default=str))  # a deep copy, plain types only
    # fewer controllers: keep the default and one other, so each mutant designs quickly
    controllers = data.get("controllers") or {}
    keep = {data.get("controller"), rng.choice(sorted(controllers))} if controllers else set()
    data["controllers"] = {k: v for k, v in controllers.items() if k in keep}
    for _ in range(mutations):
        paths = [p for p in _paths(data) if p]
        path = rng.choice(paths)
        parent, key = _get(data, path[:-1]), path[-1]
        action = rng.random()
        if action < 0.45:
            parent[key] = _numeric_twist(rng, parent[key])
        elif action < 0.75:
            parent[key] = rng.choice(INTERESTING)
        elif action < 0.85 and isinstance(parent, dict):
            del parent[key]
        elif action < 0.92 and isinstance(parent, dict):
            parent[rng.choice(["extra", key + "_", "safe", "limits", "<<"])] = rng.choice(INTERESTING)
        elif isinstance(parent[key], list):
            parent[key] = [] if rng.random() < 0.5 else parent[key][::-1]
        else:
            parent[key] = rng.choice(INTERESTING)
    return data


def mutate_text(rng: random.Random, text: str) -> bytes:
    """A text-level mutant of a profile file: encodings, binary, tags, nesting, cuts, anchors and merge keys."""
    kind = rng.randrange(9)
    if kind == 0:
        return text.encode("utf-16")
    if kind == 1:
        return text.replace("description: ", "description: caf\u00e9 ", 1).encode("latin-1", errors="replace")
    if kind == 2:
        return bytes(rng.randrange(256) for _ in range(rng.randrange(1, 400)))
    if kind == 3:
        lines = text.splitlines()
        i = rng.randrange(len(lines))
        lines[i] = lines[i].replace(": ", f": !{rng.choice(['foo', '!python/object:os.system', '!!set', 'bar'])} ", 1)
        return "\n".join(lines).encode()
    if kind == 4:
        depth = rng.choice([50, 500, 5000])
        where = rng.choice(["description: ", "  period: "])
        return text.replace(where, where + "[" * depth, 1).encode()
    if kind == 5:
        data = text.encode()
        return data[: rng.randrange(len(data))]
    if kind == 6:
        return text.replace("\n", "\n" + " " * rng.randrange(1, 4), rng.randrange(1, 6)).encode()
    if kind == 7:  # an alias bomb
        bomb = "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
            f"{chr(98 + i)}: &{chr(98 + i)} [*{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, "
            f"*{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}]\n" for i in range(8))
        return (bomb + text).encode()
    # anchors and merge keys on the first output channel (valid YAML; the profile stays the same)
    return text.replace("  outputs:\n    - name:", "  outputs:\n    - &first\n      name:", 1).encode()


def write_mutant(rng: random.Random, directory: Path, index: int) -> Path:
    """One mutant profile file in ``directory``: mostly a data mutant, sometimes a text mutant."""
    name = rng.choice(PROFILES)
    path = directory / f"mutant-{index}.yaml"
    if rng.random() < 0.2:
        path.write_bytes(mutate_text(rng, (REPO / "firmware_profiles" / f"{name}.yaml").read_text()))
    else:
        data = mutate_data(rng, profile_data(name), mutations=rng.choice([1, 1, 1, 2, 3]))
        path.write_text(yaml.safe_dump(data, allow_unicode=True, sort_keys=False), encoding="utf-8")
    return path


# -- log files --------------------------------------------------------------------------------

def mutate_log(rng: random.Random, data: bytes, fmt: str) -> bytes:
    """A damaged copy of a log: cut at any byte, bytes flipped, lines of garbage, header or end marker edited."""
    kind = rng.randrange(7)
    if kind == 0:
        return data[: rng.randrange(len(data) + 1)]
    if kind == 1:
        out = bytearray(data)
        for _ in range(rng.randrange(1, 20)):
            out[rng.randrange(len(out))] = rng.randrange(256)
        return bytes(out)
    if kind == 2 and fmt == "csv":
        lines = data.split(b"\n")
        for _ in range(rng.randrange(1, 10)):
            lines.insert(rng.randrange(2, len(lines)), rng.choice([b"garbage", b"1,2", b"nan,,", b"\xff\xfe", b"#",
                                                                   b",".join([b"x"] * 15)]))
        return b"\n".join(lines)
    if kind == 3:
        return rng.choice([b"", b"RTCTLLOG", b"# rtctl-log {}\n", b"# rtctl-log [1,2]\n", b"# rtctl-log {\"columns\": 5}\n",
                           b"# rtctl-log {\"columns\": [\"t\"], \"period\": \"fast\"}\nt\n1\n2\n",
                           b"RTCTLLOG\x01\x00\x00\x00\xff\xff\xff\x7f"]) + data[rng.randrange(len(data)):]
    if kind == 4 and fmt == "csv":
        head, _, rest = data.partition(b"\n")
        info = json.loads(head[len(b"# rtctl-log "):])
        key = rng.choice(sorted(info))
        info[key] = rng.choice([None, "x", 5, [], {}, math.nan, -1, ["t"]])
        return b"# rtctl-log " + json.dumps(info).encode() + b"\n" + rest
    if kind == 5 and fmt == "csv":
        end = data.rfind(b"# end ")
        claim = json.dumps({"complete": True, "rows": rng.choice([0, 99999, -1, "many"]), "state": "stopped"})
        return (data[:end] if end >= 0 else data) + b"# end " + claim.encode() + b"\n"
    return data + bytes(rng.randrange(256) for _ in range(rng.randrange(1, 30)))


# -- CLI arguments ----------------------------------------------------------------------------

def run_arguments(rng: random.Random, tmp: Path) -> list[str]:
    """``rtctl run`` arguments: one or two flags with bad or edge values, on the simulated clock or briefly in real time."""
    argv = ["run", "--profile", rng.choice(PROFILES + ("no-such-profile", str(tmp / "missing.yaml"))), "--no-status",
            "--no-rt", "--no-hmi"]
    fast = rng.random() < 0.7
    duration = rng.choice(["1e400", "nan", "-1", "0", "20 ms", "abc", "1e-300", "50 ms", "1 ms", "2 deg", "inf"])
    argv += ["--duration", duration] + (["--fast"] if fast else [])
    flags = {
        "--io": ["serial:///dev/null?baud=0", "modbus-tcp://[::1", "modbus-tcp://", "modbus-tcp://127.0.0.1:0",
                 "modbus-tcp://127.0.0.1:99999", "modbus-tcp://127.0.0.1:abc", "modbus-tcp://:5020", "nope://x",
                 "can://socketcand/127.0.0.1:1/can0", "modbus-rtu:///dev/null?baud=1e400",
                 "modbus-rtu:///nonexistent?io_budget=nan", "serial://", "sim", "sim://x", "modbus-tcp://127.0.0.1:1",
                 "modbus-rtu:///dev/null?unknown=1", "modbus-tcp://127.0.0.1:1?timeout=-5"],
        "--log": [str(tmp / "nonexistent" / "x.csv"), str(tmp), str(tmp / "x.txt"), str(tmp / "ok.csv"),
                  str(tmp / "ok.rlog"), "/proc/x.csv"],
        "--stats-json": [str(tmp / "nonexistent" / "x.json"), str(tmp), str(tmp / "ok.json")],
        "--priority": ["0", "100", "-5", "x", "50"],
        "--cpu": ["-1", "99999", "x", "0"],
        "--controller": ["nope", "lqr", "mpc", "stand-in", ""],
        "--override": [str(tmp / "missing.yaml"), str(tmp)],
        "--seed": ["-1", "x", str(2**70)],
        "--gc": ["freeze", "off"],
    }
    for flag in rng.sample(sorted(flags), rng.choice([1, 1, 2])):
        argv += [flag, rng.choice(flags[flag])]
    return argv


@contextlib.contextmanager
def hil_not_started():
    """``rtctl hil serve`` / ``rtctl hil test`` in this process up to their start, which is stubbed.

    Every check runs as it would; an argument list that passes them all reaches
    the stub (``serve`` / ``closed_loop`` of :mod:`rtctl.commands.hil`), which
    records its namespace in the list yielded and returns 0, so no emulator,
    thread or process starts.  The closed loop's own entry raises, in case a
    path around the stubs starts it.
    """
    from unittest import mock

    started: list = []

    def start(args) -> int:
        started.append(args)
        return 0

    def never(args):
        raise AssertionError("the closed loop started: the arguments were not refused first")

    with mock.patch("rtctl.commands.hil.serve", start), \
            mock.patch("rtctl.commands.hil.closed_loop", start, create=True), \
            mock.patch("rtctl_hil.closed_loop.run_test", never):
        yield started


def campaign_arguments(rng: random.Random, tmp: Path) -> list[str]:
    """``rtctl campaign`` arguments: a shipped spec (sometimes with one value changed), one or two flags with
    bad or edge values; always ``--inline`` with results under ``tmp``, 1 trial of 20 ms unless a flag says else."""
    specs = sorted((REPO / "campaigns").glob("*.yaml"))
    spec = str(rng.choice(specs))
    if rng.random() < 0.3:
        spec = str(write_spec_mutant(rng, Path(spec), tmp))
    elif rng.random() < 0.1:
        spec = rng.choice([str(tmp / "missing.yaml"), str(tmp), str(REPO / "firmware_profiles" / "cp1h-cart.yaml")])
    argv = ["campaign", spec, "--inline", "--trials", "1", "--duration", "20 ms", "--output", str(tmp / "out.parquet")]
    flags = {
        "--output": ["/proc/x.parquet", str(tmp / "file.txt"), str(tmp / "missing" / "deep" / "x.parquet"),
                     str(tmp / "file.txt" / "x.parquet"), "/proc/nope/x.parquet"],
        "--figures": ["/proc/nope/x", str(tmp / "fig"), str(tmp / "missing" / "x"), str(tmp / "file.txt")],
        "--trials": ["0", "-1", "x", "2"],   # no huge counts: the trial cap is another change
        "--duration": ["0", "-1 s", "nan", "1e400", "2 kg", "abc", "1 ms", "inf"],
        "--controller": ["nope", "default", "lqr", "", "plc-flow"],
        "--seed": ["-1", "x", str(2**70), "3"],
        "--time-limit": ["0", "-1", "nan", "60 s", "2 kg", "1e400"],
        "--workers": ["0", "-1", "1", "x"],
        "--scheduler": ["tcp://127.0.0.1:1", ""],
        "--worst": ["-1", "0", "x", "2", str(2**70)],
    }
    (tmp / "file.txt").write_text("a file, not a folder\n")
    chosen = rng.sample(sorted(flags), rng.choice([1, 1, 2]))
    for flag in chosen:
        argv += [flag, rng.choice(flags[flag])]
    return argv + ([] if "--figures" in chosen else ["--no-figures"])


def write_spec_mutant(rng: random.Random, spec: Path, tmp: Path) -> Path:
    """``spec`` (a campaign file) with one value twisted or replaced, written under ``tmp`` (its profile by name)."""
    data = yaml.safe_load(spec.read_text(encoding="utf-8"))
    path = rng.choice([p for p in _paths(data) if p])
    parent, key = _get(data, path[:-1]), path[-1]
    parent[key] = _numeric_twist(rng, parent[key]) if rng.random() < 0.6 else rng.choice(INTERESTING + ([],))
    out = tmp / f"spec-{rng.randrange(10**6)}.yaml"
    out.write_text(yaml.safe_dump(data, allow_unicode=True), encoding="utf-8")
    return out


def hil_arguments(rng: random.Random, tmp: Path) -> list[str]:
    """``rtctl hil serve`` / ``rtctl hil test`` arguments: one to three flags with bad or edge values (run them
    under :func:`hil_not_started`: nothing starts)."""
    command = rng.choice(["serve", "test"])
    argv = ["hil", command, "--profile", rng.choice(PROFILES + ("no-such-profile",)),
            "--link", rng.choice(["modbus-tcp", "modbus-rtu", "can", "serial", "nope"])]
    numbers = ["nan", "inf", "-inf", "-1", "0", "0.5", "1", "2", "1e400", "x", "", "2 ms", "5 kg", "-0", "1e-300"]
    flags = {flag: numbers for flag in ("--oversample", "--latency", "--late-by", "--drop", "--corrupt", "--freeze-at",
                                        "--disconnect-at", "--disconnect-for", "--silent-at", "--silent-for",
                                        "--duration", "--late-every", "--fault-seed")}
    flags["--cpu"] = ["-1", "0", "1", "99", "x", str(2**70)]
    if command == "serve":
        flags.update({"--host": ["", "0.0.0.0", "::1", "[::1]", "localhost", "127.0.0.1", "127.1.2.3", " 127.0.0.1",
                                 "no.such.host.invalid", "10.0.0.1", "LOCALHOST"],
                      "--port": ["-1", "0", "65535", "65536", "x", str(2**70)],
                      "--record": ["/proc/x.npz", str(tmp / "ok.npz"), str(tmp), str(tmp / "missing" / "x.npz")],
                      "--priority": ["-5", "0", "100", "x", "50"]})
    else:
        flags.update({"--json": ["/proc/x.json", str(tmp / "ok.json"), str(tmp), str(tmp / "missing" / "x.json")],
                      "--tolerance": numbers, "--controller": ["nope", "lqr", "", "default"]})
    for flag in rng.sample(sorted(flags), rng.choice([1, 2, 3])):
        argv += [flag, rng.choice(flags[flag])]
    return argv + (["--silent-at-disable"] if rng.random() < 0.1 else [])


# -- the oracle -------------------------------------------------------------------------------

# -- plugin references ----------------------------------------------------------------------------

#: modules that exist and import without side effects (``module:attr`` references to them resolve or refuse)
SAFE_MODULES = ("math", "json", "rtctl.api", "rtctl.plugins", "rtctl.control.pd", "tank_plant", "pi_level")
#: where a file reference may point, relative to the profile's folder (the user's tank folder)
FILE_PARTS = ("./", "../", "/", "./sub/", "//", "~/", "./../../", "", "\\", "./tank_plant", "./pi_level",
              "./line_link", "./notes")
REFERENCE_ATTRIBUTES = ("Tank", "Params", "make", "PiLevel", "OVERFLOW", "sqrt", "pi", "Program", "loads",
                        "__init__", "Tank.Params", "x.y.z", "", "1x", "Ünïcode", "a b")


def reference(rng: random.Random) -> str:
    """A plugin reference, well formed or not: a name, module:attr, ./file.py:attr, garbage, unicode, huge."""
    kind = rng.randrange(7)
    attr = rng.choice(REFERENCE_ATTRIBUTES)
    if kind == 0:       # an entry-point name, known or not
        return rng.choice(["sim", "rotary-pendulum", "lqr", "modbus-tcp", "tank", "pi-level", "Sim", "lqr ",
                           "no-such-plugin", "-", "ä"])
    if kind == 1:       # module:attr on a module that exists, or one that does not (never imported for real)
        module = rng.choice(SAFE_MODULES + ("zz_fuzz_missing", "zz_fuzz_missing.sub", "rtctl.zz_missing",
                                            "math.zz", ".rel", "a..b", "1abc"))
        return f"{module}:{attr}"
    if kind == 2:       # a file beside the profile or elsewhere
        return f"{rng.choice(FILE_PARTS)}{rng.choice(['', 'x', 'tank_plant', '..'])}.py:{attr}"
    if kind == 3:       # separators in odd places
        return rng.choice([":", "::", ":x", "x:", "a:b:c", "./:x", ".py:x", "./.py:Tank", "./tank_plant.py::Tank",
                           "./tank_plant.py:Tank:", " ./tank_plant.py:Tank", "./tank_plant.py :Tank"])
    if kind == 4:       # unicode and control characters
        return "".join(rng.choice("aé€😀\n\t\x00\u202e:./\\ ") for _ in range(rng.randrange(1, 30)))
    if kind == 5:       # huge
        return rng.choice(["a", ":", "./", "x" * 300 + "/"]) * rng.choice([1000, 20000]) + rng.choice(["", ":x"])
    return "".join(chr(rng.randrange(1, 0x3000)) for _ in range(rng.randrange(1, 60)))


# -- web dashboard requests -------------------------------------------------------------------

#: the dashboard's paths a fuzzer may ask (``/api/stop`` left out: a well-formed one ends the run)
WEB_PATHS = ("/api/session", "/api/history", "/api/trend.csv", "/api/events", "/api/params", "/api/ack")
#: JSON number and value tokens, well formed or not
WEB_TOKENS = ("1", "-0", "2.5", "1e400", "-1e400", "1e-400", "NaN", "Infinity", "-Infinity", "nan", "9" * 400,
              "-" + "9" * 17, str(2**53), str(2**53 + 1), "0x10", "01", "1.", ".5", "true", "null", '"5"', "[]", "{}",
              '"\\ud800"', '"\\u0000"', "[[[[[[[[[1]]]]]]]]]")
WEB_KEYS = ("values", "id", "gain", "setpoint", "P", "Tik", "Tdk", "locked", "", "é", "\u202e", "x" * 300)


def web_body(rng: random.Random) -> bytes:
    """A write's body: the page's own shapes with a value, a key or the bytes twisted, nested, cut or padded."""
    key = rng.choice(WEB_KEYS)
    value = rng.choice(WEB_TOKENS)
    text = rng.choice([f'{{"values": {{"{key}": {value}}}}}', f'{{"id": {value}}}', f'{{"{key}": {value}}}',
                       f'{{"values": {{"gain": {value}, "gain": 1}}}}', value, f'{{"values": {value}}}'])
    kind = rng.randrange(6)
    if kind == 1:       # nested
        depth = rng.choice([2, 9, 1300, 2000])
        text = rng.choice(["[", '{"a":']) * depth + value + rng.choice(["]", "}"]) * depth
    elif kind == 2:     # cut anywhere
        text = text[:rng.randrange(len(text) + 1)]
    elif kind == 3:     # padded past the size limit, or near it
        text = text[:-1] + ', "pad": "' + "x" * rng.choice([4000, 5000, 70_000]) + '"}'
    data = text.encode("utf-8")
    if kind == 4:       # bytes that are not UTF-8, or another encoding
        data = rng.choice([data.replace(b"a", b"\xff"), b"\xef\xbb\xbf" + data, text.encode("utf-16"),
                           b"\x00" + data])
    return data


def web_query(rng: random.Random) -> str:
    """A URL query: known and unknown keys, repeated, empty or without ``=``, odd values and escapes."""
    keys = ("from", "to", "session", "x", "", "FROM", "é", "%ff", "from%00", "k" * 300)
    values = ("", "1", "-1", "nan", "inf", "1e400", "5", "0x1", "1" * 400, "%zz", "%00", "a b", "é", "\u202e")
    pairs = []
    for _ in range(rng.randrange(1, 4)):
        key = rng.choice(keys)
        pairs.append(key if rng.random() < 0.15 else f"{key}={rng.choice(values)}")
        if rng.random() < 0.2:
            pairs.append(pairs[-1])
    return (";" if rng.random() < 0.1 else "&").join(pairs)


class Outcome:
    """What one in-process CLI call did: exit code, output, and a traceback if it raised."""

    def __init__(self, code: int | None, out: str, err: str, crash: BaseException | None) -> None:
        self.code, self.out, self.err, self.crash = code, out, err, crash

    @property
    def clean(self) -> bool:
        """No traceback, a documented exit code, and an error (if any) as one line on stderr."""
        if self.crash is not None or self.code not in EXIT_CODES:
            return False
        errors = [line for line in self.err.splitlines() if "error:" in line]
        return "Traceback" not in self.err and len(errors) <= 1


def call(argv: list[str]) -> Outcome:
    """``rtctl ARGV`` in this process (no subprocess), stdout and stderr captured."""
    out, err = io.StringIO(), io.StringIO()
    code, crash = None, None
    handlers = {signum: signal.getsignal(signum) for signum in (signal.SIGINT, signal.SIGTERM)}
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = cli.main(argv)
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else 2
        except Exception as exc:  # a crash is exactly what the oracle looks for
            crash = exc
        finally:
            for signum, handler in handlers.items():  # 'rtctl run' installs its own
                signal.signal(signum, handler)
    return Outcome(code, out.getvalue(), err.getvalue(), crash)


def written_inside_limits(path: Path) -> bool:
    """Validate-ok profile: a short simulated run must keep every written raw value inside its channel's limits."""
    from rtctl.profile.loader import load_profile
    from rtctl.scaling.linear import ChannelScaling
    from rtctl.scan.runtime import build_executor, build_program
    from rtctl.transports.sim import SimTransport

    profile = load_profile(str(path))
    received: list[list[float]] = []

    class Drive(SimTransport):
        def _write(self, t, raw_outputs):
            received.append(list(raw_outputs))
            return super()._write(t, raw_outputs)

    transport = Drive(profile)
    executor = build_executor(profile, build_program(profile), transport, simulated=True,
                              duration_s=30 * profile.scan.period)
    with transport:
        executor.run()
    for i, channel in enumerate(profile.io.outputs):
        if channel.limits is None:
            continue
        scaling = ChannelScaling(channel.scaling, channel.name)
        low, high = channel.limits
        for raw in received:
            value = scaling.to_eng(raw[i])
            if not low - scaling.resolution <= value <= high + scaling.resolution:
                return False
    return True
