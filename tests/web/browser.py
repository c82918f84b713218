"""A real headless Chromium driven by selenium, and a real ``rtctl run --web`` to point it at."""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from contextlib import contextmanager
from pathlib import Path

CHROMIUM = Path("/usr/bin/chromium")
CHROMEDRIVER = Path("/usr/bin/chromedriver")
OVERRIDE = Path(__file__).with_name("dashboard-override.yaml")
#: loopback only: without the last two, Debian's Chromium still looks up its extension-update host in
#: DNS (the VM's resolver) despite --disable-background-networking (seen with strace)
CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  "--disable-dev-shm-usage", "--window-size=1500,1250",
                  "--disable-extensions", "--host-resolver-rules=MAP * ~NOTFOUND , EXCLUDE 127.0.0.1")


def browser_missing() -> str | None:
    """Why no browser test can run here, or None."""
    try:
        import selenium  # noqa: F401
    except ImportError:
        return "selenium is not installed (pip install 'rtctl[test]')"
    for path, package in ((CHROMIUM, "chromium"), (CHROMEDRIVER, "chromium-driver")):
        if not path.exists():
            return f"no {path}: install Debian's {package} (apt-get install chromium chromium-driver)"
    return None


def start_browser(profile_dir: Path, new_session: bool = False):
    """Headless Chromium with a fresh user-data dir, through /usr/bin/chromedriver.

    ``new_session``: chromedriver (and the Chromium it starts) in a process group of its own,
    ``driver.service.process.pid``, for a caller that must kill them all (a benchmark's interrupt).
    """
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = str(CHROMIUM)
    for flag in CHROMIUM_FLAGS:
        options.add_argument(flag)
    options.add_argument(f"--user-data-dir={profile_dir}")
    service = Service(str(CHROMEDRIVER), popen_kw={"start_new_session": True} if new_session else {})
    return webdriver.Chrome(service=service, options=options)


def free_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def wait_until_served(url: str, process: subprocess.Popen, timeout: float = 90.0) -> None:
    """Wait until ``url`` answers; AssertionError when the run ends first or it takes too long."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if process.poll() is not None:
            raise AssertionError(f"rtctl run ended with exit code {process.returncode} before serving {url}")
        try:
            with urllib.request.urlopen(url, timeout=2):
                return
        except OSError:
            time.sleep(0.2)
    raise AssertionError(f"{url} did not answer within {timeout:g} s")


class DashboardRun:
    """``rtctl run --profile quanser-rip --web 127.0.0.1:PORT`` on the simulated plant, in a subprocess.

    With the profile's real-time set-up (SCHED_FIFO where permitted), as a technician runs it: a
    browser starting beside a 1 kHz loop on a 2-core machine otherwise stalls the scan long enough
    for the pendulum to fall.
    """

    def __init__(self, workdir: Path, duration: float = 180.0, extra: tuple[str, ...] = (),
                 override: Path = OVERRIDE) -> None:
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}/"
        self.stats = workdir / "stats.json"
        self.stdout = open(workdir / "run.out", "w+", encoding="utf-8")
        self.stderr = open(workdir / "run.err", "w+", encoding="utf-8")
        command = [sys.executable, "-m", "rtctl", "run", "--profile", "quanser-rip", "--override", str(override),
                   "--no-hmi", "--no-status", "--duration", f"{duration:g}",
                   "--web", f"127.0.0.1:{self.port}", "--stats-json", str(self.stats), *extra]
        self.process = subprocess.Popen(command, stdout=self.stdout, stderr=self.stderr, stdin=subprocess.DEVNULL)

    def output(self) -> tuple[str, str]:
        for stream in (self.stdout, self.stderr):
            stream.flush()
            stream.seek(0)
        return self.stdout.read(), self.stderr.read()

    def close(self) -> None:
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(30)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        self.stdout.close()
        self.stderr.close()


@contextmanager
def browser():
    """A headless Chromium (:func:`start_browser`) in a fresh user-data dir; quit and removed after."""
    user_data = profile_dir()
    driver = start_browser(user_data)
    try:
        yield driver
    finally:
        driver.quit()
        remove(user_data)


@contextmanager
def run_beside(driver, workdir: Path, **run_options):
    """``(run, driver)``: a :class:`DashboardRun` (``run_options``) serving beside a started browser; ended after.

    The browser is started before the run (once, for all the tests that share it): its start-up is the
    heaviest load on the machine.  After the run the browser is left on a blank page (the run's page, its
    event stream and its timers closed).
    """
    run = DashboardRun(workdir, **run_options)
    try:
        wait_until_served(run.url + "api/session", run.process)
        yield run, driver
    finally:
        driver.get("about:blank")
        run.close()


def profile_dir() -> Path:
    return Path(tempfile.mkdtemp(prefix="rtctl-chromium-"))


def remove(path: Path) -> None:
    shutil.rmtree(path, ignore_errors=True)


def screenshot_target() -> Path | None:
    """Where to save the page's screenshot (``RTCTL_DASHBOARD_SCREENSHOT``), or None."""
    target = os.environ.get("RTCTL_DASHBOARD_SCREENSHOT")
    return Path(target) if target else None
