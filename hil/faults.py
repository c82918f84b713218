"""Fault injection for the plant emulators.

A :class:`FaultPlan` says what goes wrong and when (times in s since the
controller's first command reached the emulator); a :class:`FaultInjector` applies it inside a device server
and counts what it did.  The faults, as a drive or encoder board shows them:

``latency``        every reply is sent this much later (a slow drive)
``late_every``     every N-th reply is sent ``late_by`` s later still (a reply
                   that comes after the master's timeout)
``drop``           probability that a reply is not sent at all
``corrupt``        probability that a reply is damaged on the wire (a flipped
                   bit; for Modbus TCP, which has no CRC of its own, the MBAP
                   length is damaged so the frame does not decode)
``freeze_at``      from then on the encoder values *and* the sample counter /
                   heartbeat stop changing (the acquisition stalled)
``disconnect_at``  the device drops the link (TCP: closes its sockets and stops
                   listening; pty: stops reading and writing) for
                   ``disconnect_for`` s (``inf``: for good)
``silent_at``      the slave stops answering but the link stays up, for
                   ``silent_for`` s (``inf``: for good)
``silent_at_disable`` the slave stops answering, for good, from the command
                   that disables the drive (its reply is the first one lost):
                   the runtime's disable at its stop goes unanswered,
                   whenever the stop comes
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import random
import threading
import time
from dataclasses import dataclass


@dataclass(frozen=True)
class FaultPlan:
    latency: float = 0.0
    late_every: int = 0
    late_by: float = 0.0
    drop: float = 0.0
    corrupt: float = 0.0
    freeze_at: float | None = None
    disconnect_at: float | None = None
    disconnect_for: float = 1.0
    silent_at: float | None = None
    silent_for: float = math.inf
    silent_at_disable: bool = False
    seed: int = 0

    @staticmethod
    def add_arguments(parser: argparse.ArgumentParser) -> None:
        from rtctl.commands.arguments import number, whole

        time, span, probability = number("s", 0.0), number("s", 0.0, infinite=True), number("1", 0.0, 1.0)
        group = parser.add_argument_group("fault injection (times in s since the first command)")
        group.add_argument("--latency", type=time, default=0.0, metavar="S", help="delay every reply by S seconds")
        group.add_argument("--late-every", type=whole(0), default=0, metavar="N", help="delay every N-th reply by --late-by more")
        group.add_argument("--late-by", type=time, default=0.0, metavar="S", help="...by S seconds (after the master's timeout)")
        group.add_argument("--drop", type=probability, default=0.0, metavar="P", help="drop each reply with probability P (0-1)")
        group.add_argument("--corrupt", type=probability, default=0.0, metavar="P", help="corrupt each reply with probability P (0-1)")
        group.add_argument("--freeze-at", type=time, default=None, metavar="T", help="freeze the encoder (values and sample counter) at T")
        group.add_argument("--disconnect-at", type=time, default=None, metavar="T", help="drop the link at T")
        group.add_argument("--disconnect-for", type=span, default=1.0, metavar="S", help="...for S seconds (inf = for good)")
        group.add_argument("--silent-at", type=time, default=None, metavar="T", help="stop answering at T, link up")
        group.add_argument("--silent-for", type=span, default=math.inf, metavar="S", help="...for S seconds (inf = for good)")
        group.add_argument("--silent-at-disable", action="store_true",
                           help="stop answering, for good, from the command that disables the drive")
        group.add_argument("--fault-seed", type=int, default=0, help="seed of the drop/corrupt draws")

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> "FaultPlan":
        values = {f.name: getattr(args, f.name) for f in dataclasses.fields(cls) if f.name != "seed"}
        return cls(seed=args.fault_seed, **values)

    def to_argv(self) -> list[str]:
        """The command-line options that recreate this plan (for starting an emulator process)."""
        argv = []
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if value != f.default:
                flag = "--fault-seed" if f.name == "seed" else "--" + f.name.replace("_", "-")
                argv += [flag] if isinstance(value, bool) else [flag, str(value)]
        return argv


def _within(t: float, start: float | None, length: float) -> bool:
    return start is not None and start <= t < start + length


class FaultInjector:
    """Applies a :class:`FaultPlan`; ``counts`` says how often each fault struck.

    Besides the timed plan, each fault can be switched on and off directly
    (``down``, ``silent``, ``freeze``, ``corrupt_all``), as an operator pulling
    a cable would; the device servers report the link's actual state in
    ``link_is_down`` and set ``link_changed`` when it changes.
    """

    def __init__(self, plan: FaultPlan) -> None:
        self.plan = plan
        self._random = random.Random(plan.seed)
        self.counts = {"dropped": 0, "corrupted": 0, "silent": 0, "delayed": 0, "late": 0}
        self._replies = 0
        self.down = False
        self.silent = False
        self.freeze = False
        self.corrupt_all = False
        self.link_is_down = False
        self.link_changed = threading.Event()
        #: the plan holds no reply fault (latency, late replies, drops, damage, planned silence or link-down)
        self.quiet = (plan.latency == 0.0 and plan.late_every == 0 and plan.drop == 0.0 and plan.corrupt == 0.0
                      and plan.silent_at is None and plan.disconnect_at is None)

    def passes(self) -> bool:
        """No reply fault can strike now (a quiet plan and no switch set): a reply goes out at once, as it is,
        and :meth:`delay`, :meth:`suppress_reply` and :meth:`damage` would count and draw nothing."""
        return self.quiet and not (self.silent or self.down or self.corrupt_all)

    def report_link(self, down: bool) -> None:
        """Called by a device server after it closed or reopened the link."""
        self.link_is_down = down
        self.link_changed.set()

    def link_down(self, t: float) -> bool:
        return self.down or _within(t, self.plan.disconnect_at, self.plan.disconnect_for)

    def frozen(self, t: float) -> bool:
        return self.freeze or (self.plan.freeze_at is not None and t >= self.plan.freeze_at)

    def delay(self) -> float:
        """s this reply waits: ``latency``, plus ``late_by`` for every ``late_every``-th reply."""
        delay = self.plan.latency
        if delay > 0.0:
            self.counts["delayed"] += 1
        if self.plan.late_every > 0:
            self._replies += 1
            if self._replies % self.plan.late_every == 0:
                self.counts["late"] += 1
                delay += self.plan.late_by
        return delay

    def suppress_reply(self, t: float) -> bool:
        """True when this reply is not sent (slave silent, link down or a dropped frame)."""
        if self.silent or _within(t, self.plan.silent_at, self.plan.silent_for) or self.link_down(t):
            self.counts["silent"] += 1
            return True
        if self.plan.drop > 0.0 and self._random.random() < self.plan.drop:
            self.counts["dropped"] += 1
            return True
        return False

    def hold_reply(self, t: float) -> bool:
        """Apply the reply faults at ``t``: True when the reply is not sent, else sleep the added latency."""
        if self.suppress_reply(t):
            return True
        delay = self.delay()
        if delay > 0.0:
            time.sleep(delay)
        return False

    def corrupts(self) -> bool:
        """Draw whether this reply is corrupted (probability ``corrupt``); counts it."""
        if not self.corrupt_all and (self.plan.corrupt <= 0.0 or self._random.random() >= self.plan.corrupt):
            return False
        self.counts["corrupted"] += 1
        return True

    def damage(self, reply: bytes, first: int = 0, last: int | None = None) -> bytes:
        """Flip one random bit in ``reply[first:last]`` with probability ``corrupt``."""
        if not reply or not self.corrupts():
            return reply
        end = len(reply) if last is None else min(last, len(reply))
        index = self._random.randrange(first, max(first + 1, end))
        data = bytearray(reply)
        data[index] ^= 1 << self._random.randrange(8)
        return bytes(data)
