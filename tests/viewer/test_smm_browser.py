"""The self-motion animation (``smm --html``) in a real headless browser.

The page is loaded in headless Chromium (the DevTools-pipe browser of
tests/test_viewer_browser.py), the animation is paused and moved to chosen times
(``viewer.animator.seek``), and the screenshots are checked: the animation is loaded with one
track per moving object and lasts :data:`~fault_tolerance.viewer.animation.SECONDS`, the arm
is drawn and is somewhere else at another time, and the orange halo of a critical joint is
on screen exactly at the frames where a joint is critical (none elsewhere). Screenshots go to
test-artifacts/viewer/. Skipped without Chromium.
"""

from __future__ import annotations

import base64
import json
import shutil
import time

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.viewer.animation import SECONDS, component_frames, write_self_motion_html
from tests.helpers import DATA
from tests.viewer.test_browser import ARTIFACTS, HEIGHT, MIN_FOREGROUND, TWO_FRAMES, WIDTH, Browser
from tests.viewer.test_browser import find_chromium as _find_chromium
from tests.viewer.test_browser import masks as _masks
from tests.viewer.test_browser import pixels as _pixels

pytestmark = [pytest.mark.browser, pytest.mark.slow, pytest.mark.xdist_group("browser")]


@pytest.fixture(scope="module")
def browser():
    path = _find_chromium()
    if path is None:
        pytest.skip("no chromium found (apt-get install chromium, or set FT_CHROMIUM)")
    b = Browser(path)
    yield b
    b.close()


def _at(browser: Browser, seconds: float, name: str):
    """Screenshot of the loaded page with its animation paused at ``seconds``."""
    browser.call("Runtime.evaluate", returnByValue=True,
                 expression=f"viewer.animator.pause(); viewer.animator.seek({seconds}); 0")
    for _ in range(3):
        browser.call("Runtime.evaluate", awaitPromise=True, expression=TWO_FRAMES)
    png = base64.b64decode(browser.call("Page.captureScreenshot", format="png")["data"])
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    out = ARTIFACTS / f"{name}.png"
    out.write_bytes(png)
    return _pixels(out)


def _orange(img: np.ndarray) -> int:
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return int(((r > 200) & (g > 110) & (g < 190) & (b < 110))[24:].sum())


def test_the_arm_moves_along_its_self_motion_and_lights_critical_joints(browser, tmp_path):
    mech = ft.load(str(DATA / "planar3r.csv"), task="planar-position")
    sm = ft.self_motion(mech, [1.0, 0.3], limits="none")
    page = write_self_motion_html(sm, mech, tmp_path / "smm.html")
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(page, ARTIFACTS / "smm-planar3r.html")  # beside the screenshots
    browser.call("Page.navigate", url=page.as_uri() + "#nolegend")
    browser.wait_for("Page.loadEventFired")
    deadline = time.monotonic() + 60
    state = None
    while time.monotonic() < deadline:
        state = json.loads(browser.call("Runtime.evaluate", returnByValue=True, expression=(
            "JSON.stringify([viewer.animator.actions.length, viewer.animator.duration])"
        ))["result"]["value"])
        if state[0]:
            break
        time.sleep(0.2)
    (frames,) = component_frames(sm)
    moving = 2 * (mech.n + 2) + 1  # generated geometry (base, links, joints, tool), halos...
    assert state[0] >= moving and state[1] == pytest.approx(SECONDS, abs=1e-6), state
    lit = np.flatnonzero(frames.critical.any(axis=1))
    dark = np.flatnonzero(~frames.critical.any(axis=1))
    assert lit.size and dark.size
    t_lit = float(frames.time[lit[lit.size // 2]])
    t_dark = float(frames.time[dark[np.argmax(np.abs(frames.time[dark] - t_lit))]])
    a = _at(browser, t_lit, "smm-critical")
    b = _at(browser, t_dark, "smm-no-critical")
    fg_a, _ = _masks(a)
    fg_b, _ = _masks(b)
    assert fg_a.sum() > MIN_FOREGROUND * WIDTH * HEIGHT and fg_b.sum() > MIN_FOREGROUND * \
        WIDTH * HEIGHT
    assert (fg_a != fg_b).sum() > 0.2 * min(fg_a.sum(), fg_b.sum())  # the arm has moved
    assert _orange(a) > 150, _orange(a)
    assert _orange(b) < 20, _orange(b)
