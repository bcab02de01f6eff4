"""The station page at /station in a real Chromium: tables with their pictures, a job
started from the form and followed through its live progress to success."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

SCREENSHOTS = Path(__file__).resolve().parent / "screenshots"

pytestmark = pytest.mark.browser


def test_page_lists_tables_and_trains_a_job_from_the_form(
    station_server: Any, browser_context: Any
) -> None:
    page = browser_context.new_page()
    page.goto(station_server.api + "/station")

    # The committed default table, with its picture loaded.
    card = page.locator('[data-table="default"]')
    card.wait_for(timeout=30_000)
    assert "active" in card.inner_text()
    page.wait_for_function(
        """() => {
            const img = document.querySelector('[data-table="default"] img');
            return img && img.complete && img.naturalWidth > 0;
        }""",
        timeout=60_000,
    )
    # Signed in (the login URL): the page says who, and links to the 3-D UI at /.
    page.wait_for_function(
        "document.getElementById('who').textContent.includes('local (admin)')", timeout=10_000
    )
    assert page.locator('a[href="/"]').count() == 1

    # A small job from the form.
    page.fill("#job-name", "browser-small")
    page.fill("#job-spacing", "7")
    page.fill("#job-settings", '{"coevolution_passes": 10}')
    page.click("#job-submit")
    row = page.locator("tr[data-job-id]", has_text="browser-small")
    row.wait_for(timeout=10_000)

    # Live progress from the event stream, then success.
    page.wait_for_function(
        """() => Array.from(document.querySelectorAll('tr[data-job-id]')).some(
            r => r.textContent.includes('browser-small') &&
                 r.querySelector('.job-progress-text').textContent.includes('nodes reached'))""",
        timeout=60_000,
    )
    page.wait_for_function(
        """() => Array.from(document.querySelectorAll('tr[data-job-id]')).some(
            r => r.textContent.includes('browser-small') && r.dataset.status === 'succeeded')""",
        timeout=90_000,
    )
    assert row.locator("progress").evaluate("p => p.value") == 1.0
    # The new table is listed with its picture.
    page.locator('[data-table="browser-small"]').wait_for(timeout=30_000)
    SCREENSHOTS.mkdir(exist_ok=True)
    page.screenshot(path=str(SCREENSHOTS / "static-page.png"), full_page=True)
    page.close()


def test_docs_render_offline(station_server: Any, browser_context: Any) -> None:
    """/docs and /redoc render with every request outside the station refused, as on a
    plant network with no internet."""
    page = browser_context.new_page()
    outside: list[str] = []

    def only_the_station(route: Any) -> None:
        if route.request.url.startswith(station_server.api):
            route.continue_()
        else:
            outside.append(route.request.url)
            route.abort()

    page.route("**/*", only_the_station)
    page.goto(station_server.api + "/docs")
    # Locators, not page scripts: the docs' Content-Security-Policy forbids eval.
    page.locator(".opblock").nth(20).wait_for(state="attached", timeout=60_000)
    SCREENSHOTS.mkdir(exist_ok=True)
    page.screenshot(path=str(SCREENSHOTS / "docs.png"))
    page.goto(station_server.api + "/redoc")
    page.locator("[data-section-id]").nth(20).wait_for(state="attached", timeout=60_000)
    assert outside == []
    page.close()
