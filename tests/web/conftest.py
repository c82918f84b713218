"""One headless Chromium for every browser test of the session (its start is the slowest part of their set-up)."""

from __future__ import annotations

import pytest

from tests.web.browser import browser, browser_missing


@pytest.fixture(scope="session")
def chromium():
    """The shared driver; each test points it at its own run (:func:`tests.web.browser.run_beside`)."""
    missing = browser_missing()
    if missing:
        pytest.skip(missing)
    with browser() as driver:
        yield driver
