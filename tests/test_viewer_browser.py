"""The viewer in a real headless browser: exported pages and the live server, screenshotted.

Each test renders a page in headless Chromium (WebGL through SwiftShader), saves the
screenshot under test-artifacts/viewer/ and checks the pixels: a substantial count of
non-background pixels (the arm is drawn), red pixels (the failed joints), and the red
pixels where the camera model projects the failed joint (the view is framed). A blank
scene is the negative control. Skipped when no Chromium is found (``.ci/run`` installs
Debian's ``chromium``). ``FT_UPDATE_DOC_IMAGES=1`` also takes each arm with its colour
key and copies it to docs/images/ for the README.
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest

import fault_tolerance as ft

REPO = Path(__file__).resolve().parent.parent
ARTIFACTS = REPO / "test-artifacts" / "viewer"
DOC_IMAGES = REPO / "docs" / "images"
WIDTH, HEIGHT = 800, 600
#: Virtual time for the page to load and draw (ms) and the wall-clock limit per shot (s).
VIRTUAL_TIME_MS = 8000
SHOT_TIMEOUT = 120
#: A pixel is foreground when a channel differs from the row's background by more than this.
FG_DELTA = 30
#: Thresholds: foreground pixels (fraction of the image) and red pixels.
MIN_FOREGROUND = 0.015
MIN_RED = 300

pytestmark = [pytest.mark.browser, pytest.mark.slow, pytest.mark.xdist_group("browser")]


def find_chromium() -> str | None:
    """The Chromium executable: $FT_CHROMIUM, else chromium / chrome on PATH."""
    env = os.environ.get("FT_CHROMIUM")
    if env:
        return env
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        path = shutil.which(name)
        if path:
            return path
    return None


@pytest.fixture(scope="module")
def chromium() -> str:
    path = find_chromium()
    if path is None:
        pytest.skip(
            "no chromium found (install Debian's chromium: apt-get install chromium, "
            "or set FT_CHROMIUM); browser tests skipped"
        )
    return path


def screenshot(chromium: str, url: str, name: str) -> Path:
    """Render ``url`` in headless Chromium and save test-artifacts/viewer/<name>.png."""
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    out = ARTIFACTS / f"{name}.png"
    if out.exists():
        out.unlink()
    with tempfile.TemporaryDirectory(prefix="ft-chromium-") as profile:
        cmd = [
            chromium, "--headless", "--no-sandbox", "--use-gl=swiftshader",
            "--enable-unsafe-swiftshader", "--disable-background-networking",
            "--disable-component-update", "--disable-sync", "--no-first-run",
            "--hide-scrollbars", f"--user-data-dir={profile}", f"--screenshot={out}",
            f"--window-size={WIDTH},{HEIGHT}", f"--virtual-time-budget={VIRTUAL_TIME_MS}", url,
        ]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=SHOT_TIMEOUT)
    assert out.is_file(), f"no screenshot (exit {proc.returncode}): {proc.stderr[-2000:]}"
    return out


def pixels(path: Path) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(path).convert("RGB")).astype(int)


def masks(img: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(foreground, red) boolean masks; the top rows (meshcat's controls bar) are ignored.

    The background is a vertical gradient, so each row's background colour is the median
    of its four leftmost and four rightmost pixels.
    """
    edge = np.concatenate([img[:, :4], img[:, -4:]], axis=1)
    background = np.median(edge, axis=1)[:, None, :]
    valid = np.ones(img.shape[:2], dtype=bool)
    valid[:24] = False
    fg = (np.abs(img - background).max(axis=2) > FG_DELTA) & valid
    red = (img[..., 0] > 150) & (img[..., 1] < 80) & (img[..., 2] < 80) & valid
    return fg, red


def project(scene_info, point: np.ndarray) -> tuple[float, float]:
    """Pixel (column, row) of a world point in meshcat's default camera, as set up."""
    from fault_tolerance.viewer.scene import CAMERA_FOV

    eye = scene_info.camera - scene_info.center  # the target is the origin after the shift
    x = np.asarray(point, float) - scene_info.center
    forward = -eye / np.linalg.norm(eye)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    v = x - eye
    depth = v @ forward
    f = (HEIGHT / 2) / math.tan(math.radians(CAMERA_FOV / 2))
    return WIDTH / 2 + f * (v @ right) / depth, HEIGHT / 2 - f * (v @ up) / depth


def failed_point(mech, name: str) -> np.ndarray:
    """World position of a failed joint (its origin) or strut (its closest point r_i)."""
    k = mech.joint_names.index(name)
    if mech.source == "struts":
        return mech.struts[k, 3:]
    import pinocchio as pin

    data = mech.model.createData()
    pin.forwardKinematics(mech.model, data, mech.configuration(mech.q0))
    return np.array(data.oMi[mech.joint_ids[k]].translation)


def test_blank_scene_has_no_foreground(chromium, tmp_path):
    """Negative control: the same page with nothing drawn has no arm and no red pixels."""
    from fault_tolerance.viewer.export import finish_html, recording_visualizer
    from fault_tolerance.viewer.scene import _setup_background

    vis = recording_visualizer()
    _setup_background(vis, grid=False)
    page = tmp_path / "blank.html"
    page.write_text(finish_html(vis.static_html(), "blank"))
    fg, red = masks(pixels(screenshot(chromium, page.as_uri(), "blank")))
    assert fg.sum() < 200 and red.sum() == 0, (fg.sum(), red.sum())


ARMS = [
    ("table2-7r", ["joint3"]),
    ("table4-8r", ["joint4", "joint5"]),
    ("panda", ["panda_joint4"]),
    ("table1-gsp7", ["strut2"]),
]


@pytest.mark.parametrize("source, failed", ARMS, ids=[a[0] for a in ARMS])
def test_exported_page_draws_the_arm_with_red_failed_joints(chromium, tmp_path, run_cli,
                                                            source, failed):
    page = tmp_path / f"{source}.html"
    code, _, err = run_cli("view", source, "--failed", ",".join(failed), "--html", str(page))
    assert code == 0, err
    shot = screenshot(chromium, page.as_uri() + "#nolegend", source)
    if os.environ.get("FT_UPDATE_DOC_IMAGES") == "1":  # the README's copy, with the key
        DOC_IMAGES.mkdir(parents=True, exist_ok=True)
        doc = screenshot(chromium, page.as_uri(), f"{source}-with-key")
        shutil.copyfile(doc, DOC_IMAGES / f"view-{source}.png")
    fg, red = masks(pixels(shot))
    print(f"{source}: {fg.sum()} foreground pixels, {red.sum()} red pixels ({shot})")
    assert fg.sum() > MIN_FOREGROUND * WIDTH * HEIGHT, fg.sum()
    assert red.sum() > MIN_RED, red.sum()
    assert fg.sum() < 0.6 * WIDTH * HEIGHT  # the arm, not a page full of colour
    if source != "panda":  # generated geometry: red exactly at the failed joints
        scene = ft.viewer.scene(source, failed=failed)
        rows, cols = np.nonzero(red)
        for name in failed:
            u, v = project(scene.info, failed_point(scene.mechanism, name))
            near = np.hypot(cols - u, rows - v) < 0.06 * WIDTH
            assert near.sum() > 0.2 * MIN_RED, (name, u, v, near.sum())


def test_live_server_page_draws_the_arm(chromium):
    """The served page (websocket scene, sent before the browser connected)."""
    server = ft.viewer.serve("table2-7r", failed=["joint3"], port=0)
    try:
        shot = screenshot(chromium, server.url, "live-table2-7r")
    finally:
        server.close()
    fg, red = masks(pixels(shot))
    print(f"live table2-7r: {fg.sum()} foreground pixels, {red.sum()} red pixels")
    assert fg.sum() > MIN_FOREGROUND * WIDTH * HEIGHT and red.sum() > MIN_RED
