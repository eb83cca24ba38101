"""The dashboard in a real browser: the local stack (Redis, renderer, planner API, one
worker) with a token, Debian's Chromium driven by Playwright. The page asks for the
token, refuses bad input with the service's 422, runs a job submitted through its form,
and the job's page shows the attempts and a replay GIF that loads.

Slow (the stack and a planning job); skipped, saying why, where Chromium or Playwright is
missing: `apt-get install -y chromium` (README, Development).
"""

from __future__ import annotations

import importlib.util
import os
import shutil
from pathlib import Path

import pytest

from services.stack.stack import StackConfig, down, up

TOKEN = "dashboard-test-token"


def chromium() -> str | None:
    """A Chromium to drive: $PIGI_CHROMIUM, else Debian's on the PATH."""
    found = os.environ.get("PIGI_CHROMIUM") or shutil.which("chromium")
    return found or shutil.which("chromium-browser")


def _missing() -> str | None:
    if importlib.util.find_spec("playwright") is None:
        return "the playwright package is not installed (pip install -e '.[dev]')"
    if chromium() is None:
        return "no Chromium installed: apt-get update && apt-get install -y chromium"
    return None


pytestmark = [pytest.mark.slow, pytest.mark.skipif(_missing() is not None, reason=_missing() or "")]


@pytest.fixture(scope="module")
def stack(tmp_path_factory):
    directory = tmp_path_factory.mktemp("stack")
    config = StackConfig(
        dir=directory,
        workers=1,
        model=None,  # baseline jobs only: no scorer needed
        redis_url=None,
        ports={"redis": 0, "renderer": 0, "scorer": 0, "planner": 0},
        timeout=150.0,
        api_token=TOKEN,
        env={"OMP_NUM_THREADS": "1", "HF_HUB_OFFLINE": "1"},
    )
    state = up(config)
    yield state
    down(directory, grace=5.0)


@pytest.fixture
def page():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium(), args=["--no-sandbox"])
        page = browser.new_page(viewport={"width": 1280, "height": 800})
        yield page
        browser.close()


def test_submit_a_job_in_the_browser_and_watch_it_finish(stack, page, tmp_path: Path):
    from playwright.sync_api import expect

    page.goto(f"{stack.planner_url}/")
    assert page.url.endswith("/ui")
    token = page.locator("#token-form")
    expect(token).to_be_visible()  # the API said 401: the page asks, once
    page.fill("#token", TOKEN)
    page.click("#token-form button")
    expect(token).to_be_hidden()
    expect(page.locator("#queue")).to_contain_text("workers: 1 live")
    assert page.evaluate("localStorage.getItem('pigi.token')") == TOKEN

    page.select_option("#problem-set", "table-to-fridge")
    page.fill("#seed", "2")
    page.select_option("#planner", "baseline")
    page.fill("#k", "10")
    page.fill("#plan-seconds", "3")
    page.fill("#plan-attempts", "20")
    message = page.locator("#submit-message")
    for too_long, says in [
        ("100000", "options.max_seconds: Input should be less than or equal to 86400"),  # schema
        ("1000", "options.max_seconds 1000.0 exceeds the limit max_seconds=600.0"),  # service
    ]:
        page.fill("#max-seconds", too_long)
        page.click("#submit-form button")
        expect(message).to_have_text(says)
        expect(message).to_have_class("message error")

    page.fill("#max-seconds", "60")
    page.click("#submit-form button")
    expect(message).to_contain_text("queued job")
    job_id = message.locator("a").inner_text()
    row = page.locator(f'#jobs tbody tr[data-id="{job_id}"]')
    expect(row).to_contain_text("table-to-fridge seed 2")
    expect(row).to_have_attribute("data-state", "finished", timeout=180_000)
    expect(row.locator("td.outcome")).to_contain_text("solved:")
    page.screenshot(path=str(tmp_path / "jobs.png"))

    row.locator("a").click()
    page.wait_for_url(f"**/ui/jobs/{job_id}")
    expect(page.locator("#state")).to_have_text("finished")
    attempts = page.locator("#attempts tbody tr")
    expect(attempts.first).to_be_visible()
    assert attempts.count() >= 1
    expect(attempts.last).to_have_attribute("data-status", "success")
    expect(page.locator("#solution-link")).to_be_visible()
    page.wait_for_function(
        "() => { const img = document.getElementById('replay');"
        " return img.complete && img.naturalWidth > 0; }",
        timeout=120_000,
    )
    size = page.evaluate(
        "() => { const img = document.getElementById('replay');"
        " return [img.naturalWidth, img.naturalHeight]; }"
    )
    assert size == [320, 240]
    box = page.locator("#replay").bounding_box()
    assert box["width"] > 0 and box["height"] > 0
    expect(page.locator("#replay-caption")).to_contain_text("replay of the solution")
    page.screenshot(path=str(tmp_path / "job.png"), full_page=True)
