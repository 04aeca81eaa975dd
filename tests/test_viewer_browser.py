"""The web viewer in headless Chromium shows the camera with its overlay (what a person sees)."""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from tests.desk_data import DeskData, desk_data, invoke
from tests.recording.test_recover import rerun_env  # noqa: F401  (fixture)
from zsd_replay.viewer import start_web_server, stop_web_server, web_viewer_url

CHROMIUM = Path("/usr/bin/chromium")
ARGS = [
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--ignore-gpu-blocklist",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
# The camera view's area in a 1400x900 viewport with the viewer's blueprint (left column,
# top 55 %), and the overlay colours drawn in it.
CAMERA = (slice(60, 480), slice(10, 600))
INLIER_GREEN = (25, 230, 51)
ROI_YELLOW = (255, 217, 0)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _near(image: np.ndarray, rgb: tuple[int, int, int], tol: int = 40) -> int:
    diff = np.abs(image.astype(np.int16) - np.array(rgb, np.int16)).max(axis=2)
    return int((diff <= tol).sum())


def _camera_drawn(png: Path) -> bool:
    bgr = cv2.imread(str(png))
    if bgr is None:
        return False
    rgb = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)[CAMERA]
    grey = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)[CAMERA]
    return _near(rgb, INLIER_GREEN) > 200 and _near(rgb, ROI_YELLOW) > 200 and grey.std() > 10


@pytest.mark.slow
def test_web_viewer_shows_the_camera_with_keypoints_and_roi(
    tmp_path: Path,
    rerun_env: dict[str, str],  # noqa: F811
) -> None:
    if not CHROMIUM.exists() or shutil.which(str(CHROMIUM)) is None:
        pytest.skip(f"chromium not installed at {CHROMIUM} (apt-get install -y chromium)")
    sync_api = pytest.importorskip("playwright.sync_api", reason="playwright not installed")
    data: DeskData = desk_data()
    rrd = tmp_path / "view.rrd"
    out = invoke("view", str(data.results), "--save", str(rrd))
    assert out.exit_code == 0, out.output

    web_port, grpc_port = _free_port(), _free_port()
    log = (tmp_path / "rerun.log").open("w")
    proc = start_web_server(
        rrd,
        web_port=web_port,
        grpc_port=grpc_port,
        env=rerun_env,
        stdout=log,
        stderr=subprocess.STDOUT,
    )
    shot = tmp_path / "viewer.png"
    try:
        with sync_api.sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
            try:
                page = browser.new_page(viewport={"width": 1400, "height": 900})
                deadline = time.monotonic() + 30
                while True:  # the server needs a moment before it answers
                    try:
                        page.goto(web_viewer_url(web_port, grpc_port))
                        break
                    except sync_api.Error:
                        if time.monotonic() > deadline or proc.poll() is not None:
                            raise
                        time.sleep(0.5)
                # WebAssembly under software rendering takes 15-25 s to show the data.
                deadline = time.monotonic() + 120
                drawn = False
                while not drawn and time.monotonic() < deadline:
                    time.sleep(3)
                    page.screenshot(path=str(shot))
                    drawn = _camera_drawn(shot)
            finally:
                browser.close()
    finally:
        stop_web_server(proc)
        log.close()
    assert shot.exists()
    assert drawn, f"no camera view with keypoints and ROI in {shot}; rerun log {log.name}"
    bgr = cv2.imread(str(shot))
    assert bgr is not None and bgr.reshape(-1, 3).std(axis=0).max() > 20  # not uniform
    if os.environ.get("ZSD_KEEP_SCREENSHOT"):
        shutil.copy(shot, os.environ["ZSD_KEEP_SCREENSHOT"])
