"""The offline replay in a real browser (issue 5): headless Chromium draws the robot, offline.

Chromium runs with every http(s) request routed to a local recording proxy (loopback too), so
"plays offline" is checked by what the page actually requests, not by reading its text. The
robot is "drawn" when the screenshot differs clearly from that of an empty scene (same camera,
same ground, no robot) and shows the torso's blue.
"""

import os
import shutil
import signal
import socketserver
import subprocess
import threading
from pathlib import Path

import numpy as np
import pytest
from conftest import require_tool
from PIL import Image
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from biped_drake import model_path
from biped_drake.model.robot import RobotModel
from biped_drake.model.terrain import Flat
from biped_drake.sim.impulse_plant import ImpulsePlant
from biped_drake.viz.meshcat import add_visualization, draw_terrain, make_meshcat

h = 2.0**-10  # [s] plant step
WINDOW = (1024, 768)  # [px]
# Chromium's own background services, contacted whatever the page (the component updater
# despite --disable-component-update, network time, account sign-in); a page's requests
# are anything else (test_proxy_sees_a_remote_request shows they are seen).
BROWSER_SERVICES = ("update.googleapis.com", "clients2.google.com", "accounts.google.com")
EYE, TARGET = np.array([0.8, -1.0, 0.7]), np.array([0.0, 0.0, 0.45])  # [m] camera, in W


def find_chromium() -> str | None:
    """Return the Chromium executable (Debian's /usr/bin/chromium first), or None."""
    for name in ("/usr/bin/chromium", "chromium", "chromium-browser"):
        path = shutil.which(name)
        if path:
            return path
    return None


CHROMIUM = find_chromium()


@pytest.fixture(autouse=True)
def chromium():
    """Every test here needs Chromium: skipped without it, but failed under CI (CI=true)."""
    require_tool(CHROMIUM, "chromium (Debian's, .ci/run installs it)")
    return CHROMIUM


class _Recorder(socketserver.BaseRequestHandler):
    """Proxy handler: records the request line and answers 502 (nothing is forwarded)."""

    def handle(self):
        data = b""
        try:
            self.request.settimeout(5.0)
            while b"\r\n" not in data and len(data) < 8192:
                chunk = self.request.recv(1024)
                if not chunk:
                    break
                data += chunk
            self.request.sendall(b"HTTP/1.1 502 Bad Gateway\r\nContent-Length: 0\r\n\r\n")
        except OSError:
            pass
        if data:
            self.server.requests.append(data.split(b"\r\n", 1)[0].decode("latin-1"))


@pytest.fixture(scope="module")
def proxy():
    """A recording HTTP proxy on 127.0.0.1; yields its server (with .requests)."""
    server = socketserver.ThreadingTCPServer(("127.0.0.1", 0), _Recorder)
    server.daemon_threads = True
    server.requests = []
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield server
    server.shutdown()
    server.server_close()


def screenshot(html: Path, png: Path, proxy, attempts: int = 3) -> np.ndarray:
    """Render html in headless Chromium to png; return the image as (H, W, 3) uint8.

    No --virtual-time-budget: with it Chromium 156 here hung on about one run in four (the
    page keeps requesting animation frames). The screenshot is taken once the page has
    loaded, after the viewer's first WebGL frames. A run that hangs is retried.
    """
    port = proxy.server_address[1]
    last = ""
    for attempt in range(attempts):
        profile = png.parent / f"profile_{png.stem}_{attempt}"  # a fresh user data dir
        cmd = [
            CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu",
            "--disable-background-networking", "--disable-component-update", "--no-first-run",
            "--disable-sync", "--enable-unsafe-swiftshader",  # WebGL by software (no GPU)
            f"--user-data-dir={profile}",
            f"--proxy-server=http://127.0.0.1:{port}", "--proxy-bypass-list=<-loopback>",
            f"--window-size={WINDOW[0]},{WINDOW[1]}", f"--screenshot={png}",
            html.resolve().as_uri(),
        ]  # fmt: skip
        png.unlink(missing_ok=True)
        # Own process group: on a hang, kill Chromium and all its helper processes.
        proc = subprocess.Popen(
            cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
            start_new_session=True,
        )  # fmt: skip
        try:
            _, err = proc.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
            last = "timed out after 60 s"
            continue
        if png.is_file():
            with Image.open(png) as im:
                return np.asarray(im.convert("RGB"))
        last = f"exit {proc.returncode}: {err[-2000:]}"
    pytest.fail(f"chromium wrote no screenshot of {html.name} in {attempts} attempts ({last})")


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    """Write the robot's replay (a recorded drop) and an empty scene with the same camera."""
    out = tmp_path_factory.mktemp("browser")
    robot = RobotModel.from_file(model_path("biped20.urdf"))
    meshcat = make_meshcat(port=0)
    builder = DiagramBuilder()
    plant = builder.AddSystem(ImpulsePlant(robot, time_step=h))
    viz = add_visualization(
        builder, robot, plant.GetOutputPort("state"), meshcat,
        foot_wrench_port=plant.GetOutputPort("foot_wrenches"),
    )  # fmt: skip
    sim = Simulator(builder.Build())
    ctx = sim.get_mutable_context()
    x = robot.neutral_configuration()
    x[2] += 0.02 - min(robot.foot_pose(robot.kinematics(x), f)[1][2] for f in robot.feet)
    plant.set_state(plant.GetMyMutableContextFromRoot(ctx), x, np.zeros(robot.num_velocities))
    viz.set_camera(EYE, TARGET)
    viz.start_recording()
    sim.Initialize()
    sim.AdvanceTo(0.25)
    replay = viz.save_replay(out / "replay.html")

    empty = make_meshcat(port=0)
    draw_terrain(empty, Flat())
    empty.SetProperty("/Axes", "visible", False)
    empty.SetProperty("/Grid", "visible", False)
    empty.SetCameraPose(EYE, TARGET)
    blank = out / "empty.html"
    blank.write_text(empty.StaticHtml(), encoding="utf-8")
    return out, replay, blank


def test_replay_draws_the_robot_offline(scenes, proxy):
    """The replay's screenshot differs clearly from the empty scene's and shows the torso."""
    out, replay, blank = scenes
    proxy.requests.clear()
    robot_img = screenshot(replay, out / "replay.png", proxy)
    empty_img = screenshot(blank, out / "empty.png", proxy)
    page_requests = [r for r in proxy.requests if not any(h in r for h in BROWSER_SERVICES)]
    assert page_requests == [], f"the offline pages made network requests: {page_requests}"
    assert robot_img.shape == empty_img.shape == (WINDOW[1], WINDOW[0], 3)
    # The empty scene rendered WebGL at all: ground and sky, not a blank page.
    assert empty_img.reshape(-1, 3).std(axis=0).max() > 10.0
    diff = np.abs(robot_img.astype(int) - empty_img.astype(int)).max(axis=2)
    changed = diff > 40  # [0-255] well above antialiasing and shading noise
    frac = changed.mean()
    # The 1 m robot seen from 1.4 m fills ~3 % of the view (3.1 % measured with Chromium 156
    # and SwiftShader); 1 % is a clear margin below that and far above rendering noise
    # (repeated renders of one page were pixel-identical here).
    assert frac > 0.01, f"only {frac:.4f} of the pixels differ from the empty scene"
    # The changes are the robot near the camera target (the view's center), not all over.
    rows, cols = np.nonzero(changed)
    assert abs(np.median(cols) - WINDOW[0] / 2) < WINDOW[0] / 4
    assert abs(np.median(rows) - WINDOW[1] / 2) < WINDOW[1] / 4
    # The torso is blue (model rgba 0.25 0.35 0.6): strongly blue pixels appear only with it.
    r, g, b = (robot_img[..., k].astype(int) for k in range(3))
    blue = (b > r + 50) & (b > g + 30)
    er, eg, eb = (empty_img[..., k].astype(int) for k in range(3))
    assert blue.sum() > 5000, f"{blue.sum()} blue pixels"  # torso ~ 100 x 170 px (14390 seen)
    assert ((eb > er + 50) & (eb > eg + 30)).sum() == 0


def test_proxy_sees_a_remote_request(scenes, proxy):
    """Control: a page that does load a remote image is seen by the recording proxy."""
    out, _, _ = scenes
    page = out / "remote.html"
    page.write_text('<html><body><img src="http://example.invalid/probe.png"></body></html>')
    proxy.requests.clear()
    screenshot(page, out / "remote.png", proxy)
    assert any("example.invalid/probe.png" in r for r in proxy.requests), proxy.requests
