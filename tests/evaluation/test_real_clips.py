"""The real dashcam clips in ../shared/data: imported, labelled moving, scored by eval.

Both cameras move on every frame (README of ../shared/data). The floors are the figures
the default profile reaches (README, "Evaluation"), not looser: a detector change that
calls one more moving frame of real footage standing fails here.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import cv2
import pytest

DATA = Path(__file__).parents[3] / "shared" / "data"

# clip: (frames after the window fills that default must call moving, of how many).
FLOORS: dict[str, tuple[int, int]] = {
    # Every frame after the 4 of warm-up (measured: 34 of 34 and 217 of 217; main at
    # 644a4b2 called 53 of dashcam_lanes' frames vibration).
    "dashcam_highway_1280x720.mp4": (34, 34),
    "dashcam_lanes_960x540.mp4": (217, 217),
}


def _frames(video: Path) -> int:
    cap = cv2.VideoCapture(str(video))
    n = 0
    while cap.read()[0]:
        n += 1
    cap.release()
    return n


@pytest.fixture(scope="module")
def imported(tmp_path_factory) -> Path:
    if not DATA.is_dir():
        pytest.skip(f"{DATA} is not here (it sits beside the repository in CI)")
    folder = tmp_path_factory.mktemp("real")
    for name in FLOORS:
        video = DATA / name
        labels = folder / f"{video.stem}.csv"
        rows = ["frame,state"] + [f"{i},moving" for i in range(_frames(video))]
        labels.write_text("\n".join(rows) + "\n", encoding="utf-8")
        out = folder / f"{video.stem}.mcap"
        proc = subprocess.run(
            [sys.executable, "-m", "zsd_replay", "import", str(video), "--labels", str(labels),
             "-o", str(out)],
            capture_output=True, text=True, check=False,
        )  # fmt: skip
        assert proc.returncode == 0, proc.stderr
    return folder


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(FLOORS))
def test_default_calls_real_moving_footage_moving(imported: Path, name: str) -> None:
    path = imported / f"{Path(name).stem}.mcap"
    proc = subprocess.run(
        [sys.executable, "-m", "zsd_replay", "eval", str(path), "--profile", "default", "--json"],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    scores = json.loads(proc.stdout)["profiles"]["default"]
    # The true-moving row: called static, vibration, moving, unknown.
    moving_row = scores["confusion3"]["counts"][2]
    decided_moving, total = moving_row[2], sum(moving_row)
    want, of = FLOORS[name]
    assert total == of
    assert decided_moving >= want, f"{name}: {decided_moving} of {total} moving, floor {want}"
