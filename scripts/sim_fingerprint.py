"""Every recorded array of :func:`rtctl.scan.session.simulate`, saved and compared bit for bit.

Runs each shipped profile with each of its controllers, plus its default
controller behind an impaired link (latency, jitter, lost reads) and with
sensor noise on every input, and writes every recorded array (time, inputs,
outputs, applied, states, trace; not ``compute``, which is wall time) and the
fault to one ``.npz``.  ``compare`` runs the same set again and checks each
array with ``np.array_equal`` against a saved file: a change to the scan path
that must not change results (a faster plant step, leaner statistics) is
checked with it before and after.  Equal means the same dtype, shape and
bytes (stricter than ``np.array_equal``: NaN equals NaN, 0.0 differs from -0.0).

    .venv/bin/python scripts/sim_fingerprint.py save FILE.npz [--seconds 10]
    .venv/bin/python scripts/sim_fingerprint.py compare FILE.npz [--seconds 10]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

import numpy as np

from rtctl.profile.loader import load_profile
from rtctl.scan.session import simulate
from rtctl.transports.sim import LinkImpairment

PROFILES = ("quanser-rip", "cp1h-cart", "gobilda-cart")


def noisy(profile):
    """``profile`` with sensor noise of three raw steps (or 1e-3 SI without scaling) on every input."""
    channels = []
    for channel in profile.io.inputs:
        step = 1e-3 if channel.scaling is None else abs(
            (channel.scaling.eng[1] - channel.scaling.eng[0]) / (channel.scaling.raw[1] - channel.scaling.raw[0]))
        channels.append(dataclasses.replace(channel, noise=3.0 * step))
    return dataclasses.replace(profile, io=dataclasses.replace(profile.io, inputs=tuple(channels)))


def runs(seconds: float):
    """(name, SimulationResult) of every run of the set."""
    for name in PROFILES:
        profile = load_profile(name)
        for controller in profile.controllers:
            yield f"{name}/{controller}", simulate(profile, controller, duration=seconds)
        period = profile.scan.period
        link = LinkImpairment(latency=0.3 * period, jitter=0.9 * period, drop=0.01, seed=4)
        yield f"{name}/link", simulate(profile, duration=seconds, link=link)
        yield f"{name}/noise", simulate(noisy(profile), duration=seconds, seed=11)


def arrays(seconds: float) -> dict[str, np.ndarray]:
    found = {}
    for run, result in runs(seconds):
        found[f"{run}:t"] = result.t
        for group in ("inputs", "outputs", "applied", "states", "trace"):
            for signal, values in getattr(result, group).items():
                found[f"{run}:{group}.{signal}"] = values
        found[f"{run}:fault"] = np.array(str(result.fault))
        found[f"{run}:cycles"] = np.array(result.stats["cycles"])
    return found


def same(a: np.ndarray, b: np.ndarray) -> bool:
    """The same dtype, shape and bytes."""
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("mode", choices=("save", "compare"))
    parser.add_argument("file")
    parser.add_argument("--seconds", type=float, default=10.0)
    args = parser.parse_args()
    found = arrays(args.seconds)
    if args.mode == "save":
        np.savez(args.file, **found)
        print(f"saved {len(found)} arrays to {args.file}")
        return 0
    saved = np.load(args.file)
    differ = [key for key in saved.files if key not in found or not same(saved[key], found[key])]
    differ += [key for key in found if key not in saved.files]
    runs_seen = sorted({key.split(":")[0] for key in found})
    print(f"{len(found) - len(differ)} of {len(found)} arrays bit-identical over {len(runs_seen)} runs "
          f"({args.seconds:g} s each)")
    for key in differ:
        print(f"differs: {key}")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
