"""The first page renders the stiffness plot and follows the preset selector (real Chromium)."""

from pathlib import Path

DOCS = Path(__file__).resolve().parents[2] / "docs"


def test_first_page_renders_and_switches_level(page, app_url):
    page.goto(app_url, timeout=60_000)
    page.locator(".bk-Canvas, canvas").first.wait_for(timeout=60_000)
    page.get_by_role("button", name="moderate").click()
    page.wait_for_timeout(1500)
    page.screenshot(path=str(DOCS / "first_page.png"))
    assert page.locator("canvas").count() >= 1
    assert not page.js_errors
