"""A live dashboard on loopback (the real executor and web process) whose web process writes its stderr to a file.

For the bad-request tests and the web fuzz: whatever the requests, the web
process must never write a traceback, and :func:`tracebacks` reads what it wrote.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

from rtctl.profile.loader import load_profile
from tests.hmi.harness import PROFILE, Run, wait_for
from tests.web.test_dashboard import Page, _dashboard


@contextlib.contextmanager
def serving(stderr: Path):
    """(run, dashboard, page): the test profile's dashboard, its web process's stderr going to ``stderr``."""
    profile = load_profile(str(PROFILE))
    dashboard = _dashboard(profile)
    run = Run([dashboard], profile=profile)
    saved = os.dup(2)
    try:
        with open(stderr, "wb") as sink:
            os.dup2(sink.fileno(), 2)        # inherited by the web process as it starts
            run.__enter__()
            wait_for(lambda: dashboard.port is not None or run.error is not None, what="the web process")
    finally:
        os.dup2(saved, 2)
        os.close(saved)
    try:
        page = Page(dashboard)
        wait_for(lambda: page.http.get("/api/history").json()["status"]["state"] == "active", what="active")
        yield run, dashboard, page
        page.close()
    finally:
        run.__exit__(None, None, None)


def tracebacks(stderr: Path) -> str:
    """The web process's stderr so far when it holds a traceback or an ASGI exception, else ''."""
    text = stderr.read_text(errors="replace")
    return text if "Traceback" in text or "Exception in ASGI" in text else ""
