"""Start-up time of ``rtctl validate`` and ``rtctl run``: the lean import path against the eager one.

Each command is started as a fresh interpreter, in rounds that alternate the
variants, each round starting with the next one (so load from other jobs, and
whatever a command leaves behind, spreads over all of them):

- ``lean``: ``python -m rtctl ARGS``, this tree as it is;
- ``eager``: the same command after importing what the runtime loaded at
  start before the design-time libraries were made lazy (filterpy.kalman,
  which pulls scipy.stats, and scipy.linalg); needs the ``test`` extra;
- ``baseline-tree`` (with ``--baseline-tree DIR``): the same command from
  another source tree (e.g. the previous release, ``git archive v0 | tar -x
  -C DIR``, with the ``rtctl.egg-info`` of that tree's editable install copied
  in, so its own entry points are found) run by the same interpreter, on that
  tree's own profiles;
- ``python -c pass``, ``import numpy`` and ``import numpy, yaml``: the floor every variant pays (the
  last is the issue's baseline for ``run quanser-rip --fast 0.01 s``).

Prints the median wall time per command and variant and the ratio to
``lean``, then the goal's ratio (``run quanser-rip --fast 0.01 s`` over
``import numpy, yaml``): of the medians, and round by round (the command over
the floor measured in the same round, seconds apart); ``--json`` writes the medians.

    python -m benchmarks.bench_startup [--rounds 7] [--baseline-tree DIR] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

COMMANDS = {
    "validate quanser-rip": ["validate", "quanser-rip"],
    "validate cp1h-cart": ["validate", "cp1h-cart"],
    "run quanser-rip --fast 0.01 s": ["run", "--profile", "quanser-rip", "--fast", "--duration", "0.01"],
    "run quanser-rip --fast 0.1 s": ["run", "--profile", "quanser-rip", "--fast", "--duration", "0.1", "--no-hmi"],
    "run cp1h-cart --fast 0.1 s": ["run", "--profile", "cp1h-cart", "--fast", "--duration", "0.1", "--no-hmi"],
}
EAGER = "import filterpy.kalman, scipy.stats, scipy.linalg"
FLOORS = {"python -c pass": "pass", "import numpy": "import numpy", "import numpy, yaml": "import numpy, yaml"}
#: the issue's figure: this command against this floor (both lean, the same round's)
GOAL = ("run quanser-rip --fast 0.01 s", "import numpy, yaml")


def _cli(args: list[str], preload: str = "") -> list[str]:
    code = f"{preload}\nimport sys\nfrom rtctl.cli import main\nsys.exit(main({args!r}))"
    return [sys.executable, "-c", code]


def seconds_to_exit(argv: list[str], cwd: Path | str, env: dict[str, str],
                    who: str = "bench_startup") -> float:
    """Seconds from the start of ``argv`` to its exit; a failed command ends the benchmark ``who`` with its last line."""
    start = time.perf_counter()
    done = subprocess.run(argv, cwd=cwd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    elapsed = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"{who}: {' '.join(argv[:4])}... failed: {done.stderr.strip().splitlines()[-1:]}")
    return elapsed


def _has_filterpy() -> bool:
    return subprocess.run([sys.executable, "-c", "import filterpy"], capture_output=True).returncode == 0


def measure(rounds: int, baseline_tree: Path | None) -> dict[str, dict[str, list[float]]]:
    """Seconds per command and variant, one per round, in round order."""
    here = Path(__file__).resolve().parent.parent
    env = dict(os.environ, RTCTL_PROFILES=str(here / "firmware_profiles"))
    env.pop("PYTHONDONTWRITEBYTECODE", None)   # the warm-up run leaves byte code, as an install does
    # each variant its own entry-point cache (rtctl/plugins/entry_points.py): the baseline tree's search path
    # differs, and one shared cache file would be rewritten by every other start, a miss for every variant
    cache = Path(tempfile.mkdtemp(prefix="bench-startup-"))
    env = dict(env, RTCTL_CACHE_DIR=str(cache / "tree"))
    variants = {"lean": lambda args: (_cli(args), here, env)}
    if _has_filterpy():
        variants["eager"] = lambda args: (_cli(args, EAGER), here, env)
    if baseline_tree is not None:
        # the tree's own profiles (their format may differ) and its own entry points: a checkout with the
        # rtctl.egg-info of its own `pip install -e`, found on PYTHONPATH before this venv's rtctl
        tree_env = dict(env, PYTHONPATH=str(baseline_tree), RTCTL_PROFILES=str(baseline_tree / "firmware_profiles"),
                        RTCTL_CACHE_DIR=str(cache / "baseline-tree"))
        variants["baseline-tree"] = lambda args: (_cli(args), baseline_tree, tree_env)
    samples: dict[str, dict[str, list[float]]] = {name: {} for name in (*COMMANDS, *FLOORS)}
    for argv, cwd, e in [v(a) for a in COMMANDS.values() for v in variants.values()]:
        seconds_to_exit(argv, cwd, e)   # warm the file cache and the byte code once
    names = list(variants)
    for round_ in range(rounds):
        for label, code in FLOORS.items():
            samples[label].setdefault("lean", []).append(seconds_to_exit([sys.executable, "-c", code], here, env))
        # each round starts with another variant, so that none always runs right after the same command (in a
        # fixed order the lean `run ... 0.01 s`, always right after the tree before's `validate cp1h-cart`, came out
        # slower than the tree before in three runs out of three, its `0.1 s` faster)
        order = names[round_ % len(names):] + names[:round_ % len(names)]
        for label, args in COMMANDS.items():
            for variant in order:
                samples[label].setdefault(variant, []).append(seconds_to_exit(*variants[variant](args)))
    shutil.rmtree(cache, ignore_errors=True)
    return samples


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--baseline-tree", type=Path, help="another source tree to time beside this one")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    samples = measure(args.rounds, args.baseline_tree)
    results = {label: {variant: statistics.median(values) for variant, values in by_variant.items()}
               for label, by_variant in samples.items()}
    variants = sorted({v for r in results.values() for v in r}, key=["lean", "eager", "baseline-tree"].index)
    print(f"start-up, median of {args.rounds} rounds, seconds (ratio to lean); {sys.executable}")
    print(f"{'command':<30}" + "".join(f"{v:>22}" for v in variants))
    for label, by_variant in results.items():
        lean = by_variant["lean"]
        cells = [f"{by_variant[v]:8.3f} ({by_variant[v] / lean:4.2f}x)" if v in by_variant else "-" for v in variants]
        print(f"{label:<30}" + "".join(f"{c:>22}" for c in cells))
    command, floor = samples[GOAL[0]]["lean"], samples[GOAL[1]]["lean"]
    paired = sorted(c / f for c, f in zip(command, floor))
    print(f"{GOAL[0]} / {GOAL[1]}: {results[GOAL[0]]['lean'] / results[GOAL[1]]['lean']:.2f}x (medians); round by "
          f"round {statistics.median(paired):.2f}x median, {paired[0]:.2f}-{paired[-1]:.2f}x; goal <= 1.5x")
    if args.json:
        args.json.write_text(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
