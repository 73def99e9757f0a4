"""The viewer in a real headless browser: exported pages and the live server, screenshotted.

Each test renders a page in headless Chromium (WebGL through SwiftShader; one browser for
the module, driven over its DevTools pipe, screenshotted once the picture is still), saves the
screenshot under test-artifacts/viewer/ and checks the pixels: a substantial count of
non-background pixels (the arm is drawn), red pixels (the failed joints), and the red
pixels where the camera model projects the failed joint (the view is framed). A blank
scene is the negative control. Skipped when no Chromium is found (``.ci/run`` installs
Debian's ``chromium``). ``FT_UPDATE_DOC_IMAGES=1`` also takes each arm with its colour
key and copies it to docs/images/ for the README.
"""

from __future__ import annotations

import base64
import fcntl
import json
import math
import os
import select
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

import fault_tolerance as ft
from tests.helpers import ROOT

ARTIFACTS = ROOT / "test-artifacts" / "viewer"
DOC_IMAGES = ROOT / "docs" / "images"
WIDTH, HEIGHT = 800, 600
#: The wall-clock limit for one DevTools answer (s).
SHOT_TIMEOUT = 120
#: A page is drawn when two screenshots in a row, each after two animation frames and
#: SETTLE_S seconds apart, are the same picture (at most MAX_FRAMES screenshots).
TWO_FRAMES = "new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))"
SETTLE_S = 0.05
MAX_FRAMES = 20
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


class Browser:
    """One headless Chromium for the module, driven over the DevTools pipe (no websocket).

    Chromium reads DevTools commands on fd 3 and writes replies on fd 4, each a JSON
    message ended by a NUL byte (``--remote-debugging-pipe``). bash puts the two pipes on
    fds 3 and 4 after exec; no ``preexec_fn``, which can deadlock in a threaded xdist worker.
    Starting Chromium costs seconds, so the module's pages share one browser and one tab.
    """

    def __init__(self, executable: str) -> None:
        self.profile = tempfile.TemporaryDirectory(prefix="ft-chromium-")
        to_read, to_write = os.pipe()  # commands: we write, Chromium reads (its fd 3)
        from_read, from_write = os.pipe()  # replies: Chromium writes (its fd 4), we read
        child = [fcntl.fcntl(fd, fcntl.F_DUPFD_CLOEXEC, 10) for fd in (to_read, from_write)]
        for fd in (to_read, from_write):
            os.close(fd)
        cmd = [
            executable, "--headless", "--no-sandbox", "--use-gl=swiftshader",
            "--enable-unsafe-swiftshader", "--disable-background-networking",
            "--disable-component-update", "--disable-sync", "--no-first-run",
            "--hide-scrollbars", f"--user-data-dir={self.profile.name}",
            f"--window-size={WIDTH},{HEIGHT}", "--remote-debugging-pipe", "about:blank",
        ]
        shell = f'exec "$@" 3<&{child[0]} 4>&{child[1]} {child[0]}<&- {child[1]}>&-'
        self.log = tempfile.TemporaryFile()  # noqa: SIM115 - closed in stop(); Chromium's stderr (a pipe could fill up)
        self.proc = subprocess.Popen(["bash", "-c", shell, "bash", *cmd], pass_fds=child,
                                     stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                     stderr=self.log)
        for fd in child:
            os.close(fd)
        self._write, self._read = to_write, from_read
        self._buffer = b""
        self._id = 0
        self._events: list[dict] = []
        self.session = None
        targets = self.call("Target.getTargets")["targetInfos"]
        page = next(t for t in targets if t["type"] == "page")
        self.session = self.call("Target.attachToTarget", targetId=page["targetId"],
                                 flatten=True)["sessionId"]
        self.call("Page.enable")
        self.call("Emulation.setDeviceMetricsOverride", width=WIDTH, height=HEIGHT,
                  deviceScaleFactor=1, mobile=False)

    def _message(self, deadline: float) -> dict:
        while b"\0" not in self._buffer:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([self._read], [], [], left)[0]:
                raise TimeoutError(f"chromium did not answer within {SHOT_TIMEOUT} s")
            chunk = os.read(self._read, 1 << 20)
            if not chunk:
                self.log.seek(0)
                raise RuntimeError(f"chromium exited: {self.log.read()[-2000:]!r}")
            self._buffer += chunk
        message, self._buffer = self._buffer.split(b"\0", 1)
        return json.loads(message)

    def call(self, method: str, **params):
        """Send one DevTools command (to the page once attached) and return its result."""
        self._id += 1
        message = {"id": self._id, "method": method, "params": params}
        if self.session is not None and not method.startswith(("Target.", "Browser.")):
            message["sessionId"] = self.session
        os.write(self._write, json.dumps(message).encode() + b"\0")
        deadline = time.monotonic() + SHOT_TIMEOUT
        while True:
            reply = self._message(deadline)
            if reply.get("id") == self._id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply["result"]
            self._events.append(reply)

    def wait_for(self, event: str) -> None:
        deadline = time.monotonic() + SHOT_TIMEOUT
        while True:
            for k, message in enumerate(self._events):
                if message.get("method") == event:
                    del self._events[k]
                    return
            self._events.append(self._message(deadline))

    def settled_screenshot(self, url: str) -> bytes:
        """Load ``url`` and return a PNG once two frames in a row are the same picture."""
        self._events.clear()
        self.call("Page.navigate", url=url)
        self.wait_for("Page.loadEventFired")
        previous = None
        for _ in range(MAX_FRAMES):
            self.call("Runtime.evaluate", awaitPromise=True, expression=TWO_FRAMES)
            png = self.call("Page.captureScreenshot", format="png")["data"]
            if png == previous:
                break
            previous = png
            time.sleep(SETTLE_S)
        else:
            raise AssertionError(f"{url}: the page still changed after {MAX_FRAMES} frames")
        return base64.b64decode(png)

    def close(self) -> None:
        try:
            self.call("Browser.close")
            self.proc.wait(timeout=30)
        except (OSError, RuntimeError, TimeoutError, subprocess.TimeoutExpired):
            self.proc.kill()
            self.proc.wait()
        finally:
            os.close(self._write)
            os.close(self._read)
            self.log.close()
            self.profile.cleanup()


@pytest.fixture(scope="module")
def browser(chromium):
    b = Browser(chromium)
    yield b
    b.close()


def screenshot(browser: Browser, url: str, name: str) -> Path:
    """Render ``url`` in the module's Chromium; save test-artifacts/viewer/<name>.png."""
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    out = ARTIFACTS / f"{name}.png"
    if out.exists():
        out.unlink()
    out.write_bytes(browser.settled_screenshot(url))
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


def test_blank_scene_has_no_foreground(browser, tmp_path):
    """Negative control: the same page with nothing drawn has no arm and no red pixels."""
    from fault_tolerance.viewer.export import finish_html, recording_visualizer
    from fault_tolerance.viewer.scene import _setup_background

    vis = recording_visualizer()
    _setup_background(vis, grid=False)
    page = tmp_path / "blank.html"
    page.write_text(finish_html(vis.static_html(), "blank"))
    fg, red = masks(pixels(screenshot(browser, page.as_uri(), "blank")))
    assert fg.sum() < 200 and red.sum() == 0, (fg.sum(), red.sum())


ARMS = [
    ("table2-7r", ["joint3"]),
    ("table4-8r", ["joint4", "joint5"]),
    ("panda", ["panda_joint4"]),
    ("table1-gsp7", ["strut2"]),
]


@pytest.mark.parametrize("source, failed", ARMS, ids=[a[0] for a in ARMS])
def test_exported_page_draws_the_arm_with_red_failed_joints(browser, tmp_path, run_cli,
                                                            source, failed):
    page = tmp_path / f"{source}.html"
    code, _, err = run_cli("view", source, "--failed", ",".join(failed), "--html", str(page))
    assert code == 0, err
    shot = screenshot(browser, page.as_uri() + "#nolegend", source)
    if os.environ.get("FT_UPDATE_DOC_IMAGES") == "1":  # the README's copy, with the key
        DOC_IMAGES.mkdir(parents=True, exist_ok=True)
        doc = screenshot(browser, page.as_uri(), f"{source}-with-key")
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


def test_live_server_page_draws_the_arm(browser):
    """The served page (websocket scene, sent before the browser connected)."""
    server = ft.viewer.serve("table2-7r", failed=["joint3"], port=0)
    try:
        shot = screenshot(browser, server.url, "live-table2-7r")
    finally:
        server.close()
    fg, red = masks(pixels(shot))
    print(f"live table2-7r: {fg.sum()} foreground pixels, {red.sum()} red pixels")
    assert fg.sum() > MIN_FOREGROUND * WIDTH * HEIGHT and red.sum() > MIN_RED
