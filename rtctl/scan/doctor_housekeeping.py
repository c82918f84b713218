"""``rtctl doctor``'s housekeeping check: the housekeeping process starts, attaches and answers.

It starts the process ``rtctl run`` would start for the profile (with no
housekeeper in it: no log, HMI or dashboard is opened), writes rows into the
shared ring as a scan would, and waits until the process has taken one and
sent a request back (a stop) that the scan side took and answered.  The
figure says how long the start took, the process's niceness and scheduling
policy, and the sizes of the rows' and the changes' rings and the request block.
"""

from __future__ import annotations

import dataclasses
import os
import time

from rtctl.errors import RtctlError
from rtctl.scan.clock import SimulatedClock
from rtctl.scan.control_block import POSTED
from rtctl.scan.doctor_checks import FAIL, OK, SKIP, WARN, CheckResult
from rtctl.scan.executor import Executor
from rtctl.scan.handoff import Handoff
from rtctl.scan.rings import READ
from rtctl.scaling.linear import InputStage, OutputStage

NAME = "housekeeping process"
#: s the probe waits for the row and the request to come back
ROUND_TRIP_S = 10.0


def housekeeping(profile) -> CheckResult:
    """Start, attach and round-trip the profile's housekeeping process (SKIP without a profile)."""
    if profile is None:
        return CheckResult(NAME, SKIP, "needs --profile (the process is built for a profile's columns)")
    from rtctl.scan.runtime import build_program, new_image

    program, image = build_program(profile), new_image(profile)
    program.bind(image)
    executor = Executor(period_s=profile.scan.period, clock=SimulatedClock(), transport=None, program=program,
                        image=image, input_stage=InputStage(profile.io.inputs),
                        output_stage=OutputStage(profile.io.outputs))
    link = Handoff(dataclasses.replace(profile, hmi=None, web=None), {"controller": profile.controller, "probe": True})
    started = time.perf_counter()
    try:
        link.start(executor)
    except RtctlError as exc:
        return CheckResult(NAME, FAIL, f"did not start: {exc}", "see the message; rtctl run needs this process")
    try:
        attached_ms = (time.perf_counter() - started) * 1e3
        pid = link.pid
        nice = os.getpriority(os.PRIO_PROCESS, pid)
        policy = "SCHED_OTHER" if os.sched_getscheduler(pid) == os.SCHED_OTHER else "a real-time policy"
        n, deadline = 0, time.monotonic() + ROUND_TRIP_S
        while not (link.ring.header[READ] and link.control.words[POSTED] and link.control.free()):
            if time.monotonic() > deadline:
                break
            link.on_cycle(n, n * executor.period_s, image, program)
            n += 1
            time.sleep(0.001)
        answered = bool(link.ring.header[READ] and link.control.words[POSTED] and link.control.free())
        sizes = (f"rows ring {link.ring.nbytes / 1024:.0f} KiB ({link.ring.capacity} rows x {link.ring.width} "
                 f"float64), changes ring {link.changes.nbytes / 1024:.0f} KiB, requests "
                 f"{link.control.nbytes / 1024:.0f} KiB")
    finally:
        link.stop()
    figure = f"attached in {attached_ms:.0f} ms; nice {nice}, {policy}; {sizes}"
    if not answered:
        return CheckResult(NAME, FAIL, f"{figure}; no row taken or no request answered within {ROUND_TRIP_S:g} s",
                           "a host too loaded to run a niced process: rtctl run would lose its log and HMI")
    if policy != "SCHED_OTHER" or nice < 1:
        return CheckResult(NAME, WARN, f"{figure}; a row and a request round-tripped",
                           "the housekeeping process should run niced and never real-time")
    return CheckResult(NAME, OK, f"{figure}; a row and a request round-tripped")
