"""The web viewer in a real browser: Debian's Chromium driven by Playwright opens the page, waits
for the scene, flips the wrist's contact switch (the sim's command changes), moves the hand's damping
slider (the simulated part's damping changes), and saves screenshots. The Makefile installs
Chromium (apt, as root); set ``CONTACTMIMIC_SCREENSHOTS=DIR`` to keep the screenshots there."""

from __future__ import annotations

import contextlib
import os
import shutil
import threading
import time
from pathlib import Path

import pytest

from contactmimic.viewer.policy import load_policy
from contactmimic.viewer.session import make_session
from contactmimic.viewer.web import WebViewer

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(CHROMIUM is None, reason="no Chromium (the Makefile installs Debian's as root)"),
]
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
"""Flags for this machine's closed network: without the background-networking ones Chromium keeps
trying to reach Google's hosts."""


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield browser
        browser.close()


@contextlib.contextmanager
def _served(browser, policy: str):
    """(session, page): ``policy`` served by the web viewer on a free port, opened paused (a running
    scene drawn by software WebGL beside the other test workers can keep the page's main thread busy
    for longer than a click's timeout), its page open and loaded; afterwards the page is closed (one
    left open keeps rendering beside the next test's), then the server."""
    session = make_session(load_policy(policy))
    viewer = WebViewer(session, port=0, paused=True)
    thread = threading.Thread(target=viewer.run, kwargs={"seconds": 120}, daemon=True)
    thread.start()
    page = None
    try:
        page = browser.new_page(viewport={"width": 1100, "height": 700})  # software WebGL: pixels cost time
        page.goto(viewer.url)
        page.wait_for_selector("canvas", timeout=60_000)
        page.get_by_role("button", name="Reset").wait_for(timeout=60_000)
        yield session, page
    finally:
        if page is not None:
            page.close()
        viewer.stop()
        thread.join(10)
        session.close()


def _until(predicate, timeout: float = 30.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.1)
    return predicate()


def _screenshot(page, tmp_path: Path, name: str) -> Path:
    page.add_style_tag(content=".mantine-Notification-root { display: none; }")  # "software WebGL" notice
    out = Path(os.environ.get("CONTACTMIMIC_SCREENSHOTS") or tmp_path) / name
    out.parent.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(out))
    assert out.stat().st_size > 10_000  # a rendered page, not a blank one
    return out


def test_contact_switch_in_the_browser_changes_the_command(browser, tmp_path):
    with _served(browser, "wipe_whiteboard") as (session, page):
        wrist = session.bodies.index("right_wrist")
        assert session.paused and page.get_by_role("checkbox", name="Pause").is_checked()
        page.get_by_role("button", name="on", exact=True).click()
        assert _until(lambda: session.modes["right_wrist"] == "on" and bool(session.commanded()[wrist]))
        page.get_by_role("button", name="off", exact=True).click()
        assert _until(lambda: session.modes["right_wrist"] == "off" and not session.commanded()[wrist])
        steps = session.steps
        for _ in range(3):
            page.get_by_role("button", name="Step").click()
        assert _until(lambda: session.steps == steps + 3) and not session.commanded()[wrist]
        assert session.frame > 0
        page.get_by_role("button", name="Reset").click()
        assert _until(lambda: session.frame == 0)
        page.get_by_role("button", name="Step").click()
        assert _until(lambda: session.steps == steps + 4)
        time.sleep(1.0)  # let the scene draw the paused state
        _screenshot(page, tmp_path, "play_humanoid.png")
        page.get_by_text("Pause").click()  # unticked: the sim runs on its own
        assert _until(lambda: not session.paused and session.steps > steps + 10)


def test_damping_slider_in_the_browser_changes_the_model(browser, tmp_path):
    with _served(browser, "pica-door_left") as (session, page):
        nominal = session.part_damping()  # paused: the slider's round trips are quick
        slider = page.get_by_role("slider").nth(1)  # Speed, then Damping x
        slider.focus()
        for _ in range(6):  # six steps of 0.5: x1 -> x4
            page.keyboard.press("ArrowRight")
        assert _until(lambda: session.damping == 4.0)
        assert session.part_damping() == pytest.approx(4.0 * nominal)
        steps = session.steps
        page.get_by_role("button", name="Step").click()  # one step at x4 is drawn
        assert _until(lambda: session.steps == steps + 1)
        time.sleep(1.0)
        _screenshot(page, tmp_path, "play_hand.png")
