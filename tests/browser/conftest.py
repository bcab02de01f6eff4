"""Fixtures of the real-browser tests: one `emma serve` on a free port and one Chromium.

The server prints its one-time login URL; the shared browser context signs in with it
(as the local admin) before any test, and the tests' own HTTP client uses an admin token
made in the station's user store.

Chromium is Debian's (`/usr/bin/chromium`), driven headless through Playwright with the
flags of shared/BROWSER_TESTING.md (WebGL on SwiftShader). The whole module shares one
server and one browser: each check costs seconds under software WebGL.
"""

from __future__ import annotations

import shutil
from collections.abc import Iterator
from typing import Any

import pytest
from _browser_station import StationServer, launch, serve, signed_in


@pytest.fixture(scope="module")
def station_server() -> Iterator[StationServer]:
    with serve() as server:
        yield server


@pytest.fixture(scope="module")
def playwright_driver() -> Iterator[Any]:
    sync_api = pytest.importorskip("playwright.sync_api")
    with sync_api.sync_playwright() as playwright:
        yield playwright


@pytest.fixture(scope="module")
def browser_context(playwright_driver: Any, station_server: StationServer) -> Iterator[Any]:
    with signed_in(playwright_driver, station_server) as context:
        yield context


@pytest.fixture
def other_browser(playwright_driver: Any) -> Iterator[Any]:
    """Another Chromium, signed in as nobody."""
    context, profile = launch(playwright_driver)
    try:
        yield context
    finally:
        context.close()
        shutil.rmtree(profile, ignore_errors=True)
