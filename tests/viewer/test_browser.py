"""The viewer in a real browser: a viser server on a free loopback port, showing a small plan, opened by the
distribution's Chromium (headless, software WebGL), driven by playwright.

Set VIEWER_SCREENSHOT to a PNG path to keep the screenshot (docs/figures/viewer.png is made so)."""

from __future__ import annotations

import io
import os
import shutil
import time
from collections.abc import Callable, Iterator

import numpy as np
import pytest
from matplotlib.image import imread
from playwright.sync_api import BrowserContext, ConsoleMessage, Page, sync_playwright

from service.viewer.app import Viewer
from service.viewer.drawing import GOAL_COLOUR, OBJECT_COLOUR
from service.viewer.sources import LocalSource
from service.wire import PlanRequest, RegionSpec, Resolution
from tests.live import loopback_socket

CHROMIUM = "/usr/bin/chromium"
# Headless and offline: no GPU (software WebGL through SwiftShader), no network beyond the loopback.
ARGUMENTS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
]
# A small search (a coarse human grasp grid, few handover poses) with a goal.
REQUEST = PlanRequest(
    object="mug",
    goals=["shelf_right_upright"],
    top_k=3,
    region=RegionSpec(counts=(2, 2, 1), orientations=8),
    human_resolution=Resolution(metres=0.05, radians=1.0),
)
SETTLE_MS = 2500  # for the software renderer to draw what the server sent


def wait_for(condition: Callable[[], bool], timeout_s: float = 60.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError("timed out waiting for the viewer")
        time.sleep(0.05)


@pytest.fixture(scope="module")
def viewer() -> Iterator[Viewer]:
    sock = loopback_socket()
    port = sock.getsockname()[1]
    sock.close()
    shown = Viewer(LocalSource(), REQUEST, host="127.0.0.1", port=port)
    yield shown
    shown.server.stop()


@pytest.fixture(scope="module")
def browser(tmp_path_factory) -> Iterator[BrowserContext]:
    """Chromium with a fresh profile."""
    assert shutil.which(CHROMIUM), "Chromium is missing: ./dev setup installs it"
    profile = tmp_path_factory.mktemp("chromium-profile")
    with sync_playwright() as playwright:
        context = playwright.chromium.launch_persistent_context(
            profile, executable_path=CHROMIUM, args=ARGUMENTS, headless=True, viewport={"width": 1024, "height": 640}
        )
        yield context
        context.close()


@pytest.fixture(scope="module")
def page(viewer: Viewer, browser: BrowserContext) -> Iterator[tuple[Page, list[str]]]:
    """The viewer's page once the plan is on it, and every console error and uncaught exception of the page."""
    opened = browser.new_page()
    problems: list[str] = []

    def console(message: ConsoleMessage) -> None:
        if message.type == "error":
            problems.append(f"console: {message.text}")

    opened.on("console", console)
    opened.on("pageerror", lambda error: problems.append(f"page error: {error}"))
    opened.goto(viewer.url)
    opened.get_by_text("of 3 by expected cost").wait_for(timeout=60_000)
    # The notice that WebGL runs in software covers part of the scene.
    notice = opened.get_by_text("Software WebGL rendering detected")
    if notice.count():
        notice.locator("xpath=../..").get_by_role("button").first.click()
    opened.wait_for_timeout(SETTLE_MS)
    yield opened, problems
    opened.close()


def screenshot(page: Page) -> np.ndarray:
    return imread(io.BytesIO(page.screenshot()), format="png")[..., :3]


def test_the_page_loads_without_console_errors(page):
    opened, problems = page
    assert opened.title() == "Viser"
    assert problems == []


def test_the_scene_has_the_person_the_robot_and_the_object_where_the_plan_puts_them(viewer, page):
    assert len(viewer.server.get_clients()) == 1  # the page is connected and was sent the scene
    drawing = viewer.drawing
    names = {drawing.person_frame.name, drawing.robot_frame.name, drawing.handover.name, drawing.goal.name}
    assert names == {"/plan/person", "/plan/robot", "/plan/object_at_handover", "/plan/object_at_goal"}
    plan = viewer.plan(REQUEST).plans[0]
    position = plan.world_T_object.position
    np.testing.assert_allclose(drawing.handover.position, (position.x, position.y, position.z), atol=1e-6)
    assert drawing.goal.visible and drawing.robot_q == plan.robot_q
    mug = viewer.source.object_spec("mug")
    assert len(drawing.shapes) == 2 * len(mug.shapes)  # at the handover and at the goal


def test_the_screenshot_shows_the_scene(page):
    opened, _ = page
    image = screenshot(opened)
    scene = image[:, : int(image.shape[1] * 0.7)]  # left of the control panel
    assert scene.std() > 0.05  # not blank
    # The object's colours are rendered: orange at the handover, green at the goal (shading darkens them).
    for colour in (OBJECT_COLOUR, GOAL_COLOUR):
        hue = np.array(colour) / 255
        direction = (hue - hue.mean()) / np.linalg.norm(hue - hue.mean())
        chroma = scene - scene.mean(-1, keepdims=True)
        along = chroma @ direction
        assert (along > 0.8 * np.linalg.norm(hue - hue.mean())).sum() > 20, colour
    if path := os.environ.get("VIEWER_SCREENSHOT"):
        opened.screenshot(path=path)


def test_changing_the_plan_rank_in_the_browser_changes_the_robot_configuration(viewer, page):
    opened, problems = page
    plans = viewer.plan(REQUEST).plans
    assert plans[0].robot_q != plans[1].robot_q
    before = screenshot(opened)
    target = opened.get_by_text("plan rank", exact=True).get_attribute("for")
    opened.locator(f"[id='{target}']").get_by_role("slider").focus()
    opened.keyboard.press("ArrowRight")
    wait_for(lambda: viewer.drawing.robot_q == plans[1].robot_q)
    assert viewer.rank.value == 2
    opened.get_by_text("of 3 by expected cost").filter(has_text="Plan 2").wait_for(timeout=30_000)
    opened.wait_for_timeout(SETTLE_MS)
    after = screenshot(opened)
    assert np.abs(after - before).max(-1).__gt__(0.1).sum() > 100  # the robot moved on screen
    assert problems == []


def test_unticking_the_capsules_in_the_browser_hides_them(viewer, page):
    opened, problems = page
    assert viewer.capsules.value and viewer.drawing.capsules_visible
    before = screenshot(opened)
    target = opened.get_by_text("collision capsules", exact=True).get_attribute("for")
    opened.locator(f"[id='{target}']").click()
    wait_for(lambda: not viewer.drawing.capsules_visible)
    opened.wait_for_timeout(SETTLE_MS)
    after = screenshot(opened)
    assert np.abs(after - before).max(-1).__gt__(0.1).sum() > 1000  # the translucent shells are gone
    assert problems == []
