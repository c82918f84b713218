"""The long fuzz run: many mutants of the shipped profiles, CLI arguments and damaged logs, with counts.

Each input goes through rtctl in this process (``rtctl validate`` for
profiles, then ``rtctl run --fast`` for the ones that validate, checking every
value written stays inside its channel's limits; ``rtctl run`` with bad flags;
``rtctl report`` for damaged logs; ``rtctl campaign`` with bad flags and
spec mutants, inline, 1 trial of 20 ms; ``rtctl hil serve|test`` with bad
flags, their start stubbed so nothing starts).  Prints, per kind: tried, rejected cleanly
(one line, exit 2), accepted, and tracebacks (must be 0), and the first few
crashes in full.  ``--web N`` also sends N write bodies and N URL queries
to a live dashboard on loopback (the test profile's): "rejected cleanly" is
a refusal with its JSON reason, a traceback is a 500 or one on the web
process's stderr.  The property-based tests in ``tests/test_fuzz_inputs.py``
run the same mutators, briefly, in the suite.

    .venv/bin/python scripts/fuzz.py [--profiles 1000] [--args 300] [--logs 500] [--campaign 100] [--hil 500]
                                     [--web 0] [--seed 1]
"""

from __future__ import annotations

import argparse
import random
import sys
import tempfile
import time
import traceback
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tests import fuzzing  # noqa: E402


class Tally:
    def __init__(self, kind: str) -> None:
        self.kind = kind
        self.tried = self.rejected = self.accepted = self.crashes = self.unsafe = self.failed = 0
        self.examples: list[str] = []

    def add(self, outcome: fuzzing.Outcome, what: str) -> None:
        self.tried += 1
        if not outcome.clean:
            self.crashes += 1
            if len(self.examples) < 5:
                detail = ("".join(traceback.format_exception(outcome.crash)) if outcome.crash
                          else f"exit {outcome.code}\n{outcome.err}")
                self.examples.append(f"{what}\n{detail}")
        elif outcome.code == 0:
            self.accepted += 1
        elif self.kind == "campaign" and outcome.code == 1:
            self.failed += 1    # ran, and a trial failed to run (documented exit 1)
        else:
            self.rejected += 1

    def line(self) -> str:
        if self.kind == "run":
            return (f"{self.kind:<9} tried {self.tried:>5}  ran to the end {self.accepted:>5}  named fault (exit 4) "
                    f"{self.rejected:>5}  tracebacks {self.crashes}")
        text = (f"{self.kind:<9} tried {self.tried:>5}  rejected cleanly {self.rejected:>5}  accepted {self.accepted:>5}  "
                f"tracebacks {self.crashes}")
        if self.kind == "campaign":
            text += f"  ran with a failed trial (exit 1) {self.failed}"
        return text + (f"  written outside limits {self.unsafe}" if self.kind == "profiles" else "")


def fuzz_profiles(rng: random.Random, count: int, tmp: Path) -> Tally:
    tally, started = Tally("profiles"), Tally("run")
    for i in range(count):
        path = fuzzing.write_mutant(rng, tmp, i)
        outcome = fuzzing.call(["validate", str(path)])
        tally.add(outcome, f"rtctl validate {path}")
        if outcome.clean and outcome.code == 0:
            # validate ok means run starts: a short run on the simulated clock, exit 0 or a named fault (4)
            run = fuzzing.call(["run", "--profile", str(path), "--fast", "--duration", "0.2", "--no-hmi"])
            started.add(run, f"rtctl run --fast {path}")
            if run.code == 2:
                started.crashes += 1
                started.examples.append(f"validate ok but run refused {path}: {run.err}")
            if not fuzzing.written_inside_limits(path):
                tally.unsafe += 1
                tally.examples.append(f"written outside limits: {path}")
        path.rename(tmp / f"last-{i % 20}.yaml")
    return tally, started


def fuzz_command(kind: str, mutant, rng: random.Random, count: int, tmp: Path) -> Tally:
    """``count`` command lines from ``mutant(rng, tmp)`` (``rtctl run`` or ``rtctl campaign`` mutants), run in process."""
    tally = Tally(kind)
    for _ in range(count):
        argv = mutant(rng, tmp)
        tally.add(fuzzing.call(argv), "rtctl " + " ".join(argv))
    return tally


def fuzz_hil(rng: random.Random, count: int, tmp: Path) -> Tally:
    tally = Tally("hil")
    for _ in range(count):
        argv = fuzzing.hil_arguments(rng, tmp)
        with fuzzing.hil_not_started():
            tally.add(fuzzing.call(argv), "rtctl " + " ".join(argv))
    return tally


def fuzz_logs(rng: random.Random, count: int, tmp: Path) -> Tally:
    tally = Tally("logs")
    sources = {}
    for fmt in ("csv", "rlog"):
        path = tmp / f"source.{fmt}"
        fuzzing.call(["run", "--profile", "cp1h-cart", "--fast", "--duration", "0.5", "--log", str(path)])
        sources[fmt] = path.read_bytes()
    for i in range(count):
        fmt = rng.choice(sorted(sources))
        path = tmp / f"damaged-{i % 20}.{fmt}"
        path.write_bytes(fuzzing.mutate_log(rng, sources[fmt], fmt))
        tally.add(fuzzing.call(["report", str(path), "--no-plots"]), f"rtctl report {path}")
    return tally


def fuzz_web(rng: random.Random, count: int, tmp: Path) -> list[Tally]:
    from urllib.parse import quote

    from tests.web import live

    bodies, queries = Tally("web body"), Tally("web query")
    with live.serving(tmp / "web.err") as (run, dashboard, page):
        for _ in range(count):
            body, path = fuzzing.web_body(rng), rng.choice(["/api/params", "/api/ack"])
            _web_answer(bodies, page.http.post(path, content=body, headers=page.headers), f"POST {path} {body[:200]!r}")
            query, path = fuzzing.web_query(rng), rng.choice(fuzzing.WEB_PATHS)
            url = f"{path}?{quote(query, safe='=&;%')}"
            sent = (page.http.post(url, json={"id": 1}, headers=page.headers) if path in ("/api/params", "/api/ack")
                    else page.http.get(url, timeout=5))
            _web_answer(queries, sent, f"{path} ?{query!r}")
        stderr = live.tracebacks(tmp / "web.err")
    if stderr:
        bodies.crashes += 1
        bodies.examples.append(f"the web process's stderr:\n{stderr[:3000]}")
    return [bodies, queries]


def _web_answer(tally: Tally, response, what: str) -> None:
    """A refusal with its JSON reason is clean, a 500 or a refusal without one is counted as a traceback."""
    tally.tried += 1
    status = response.status_code
    if status >= 400 and (status < 500 or status == 503) and _reason(response):
        tally.rejected += 1
    elif status < 400:
        tally.accepted += 1
    else:
        tally.crashes += 1
        if len(tally.examples) < 5:
            tally.examples.append(f"{what}\n{status} {response.text[:500]}")


def _reason(response) -> str | None:
    try:
        return response.json().get("refused")
    except ValueError:
        return None


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--profiles", type=int, default=1000)
    parser.add_argument("--args", type=int, default=300)
    parser.add_argument("--logs", type=int, default=500)
    parser.add_argument("--campaign", type=int, default=100)
    parser.add_argument("--hil", type=int, default=500)
    parser.add_argument("--web", type=int, default=0)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args(argv)
    rng = random.Random(args.seed)
    started = time.monotonic()
    with tempfile.TemporaryDirectory() as directory:
        tmp = Path(directory)
        profiles, runs = fuzz_profiles(rng, args.profiles, tmp)
        tallies = [profiles, runs, fuzz_command("arguments", fuzzing.run_arguments, rng, args.args, tmp),
                   fuzz_logs(rng, args.logs, tmp),
                   fuzz_command("campaign", fuzzing.campaign_arguments, rng, args.campaign, tmp),
                   fuzz_hil(rng, args.hil, tmp)]
        if args.web:
            tallies += fuzz_web(rng, args.web, tmp)
    for tally in tallies:
        print(tally.line())
    print(f"seed {args.seed}, {time.monotonic() - started:.0f} s")
    for tally in tallies:
        for example in tally.examples:
            print(f"\n--- {tally.kind}: {example}")
    return 1 if any(t.crashes or (t.kind == "profiles" and t.unsafe) for t in tallies) else 0


if __name__ == "__main__":
    raise SystemExit(main())
