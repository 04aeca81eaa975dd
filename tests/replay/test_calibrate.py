"""``calibrate``: the vehicle's mask learned from a drive, written into its vehicle file."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.desk_data import invoke
from tests.framegen import clip, texture
from tests.recgen import write_recording
from zsd_replay.errors import ConfigError
from zsd_replay.replay.calibrate import Calibration, cells_to_rects, check_written, set_mask
from zsd_replay.vehicle_config import load_vehicle

DATA = Path(__file__).parents[3] / "shared" / "data"
SIZE = (352, 288)
# A textured panel fixed to the image (a DVR's burned-in panel, a mirror arm's end).
PANEL = (slice(32, 112), slice(198, 308))  # rows, cols of the 352 x 288 frame


def _drive(path: Path, *, speed: float, frames: int = 60) -> Path:
    panel = texture(80, 110, seed=11)

    def paint(i, img):
        img[PANEL] = panel

    shots = clip(lambda i: (3.0 * i, 0.7 * i), frames=frames, size=SIZE, overlay=paint)
    return write_recording(path, shots, speed=lambda i: speed, quality=90)


def _masked_share(rects, frame_size=SIZE) -> np.ndarray:
    w, h = frame_size
    keep = np.zeros((h, w), bool)
    for x0, y0, x1, y1 in rects:
        keep[round(y0 * h) : round(y1 * h), round(x0 * w) : round(x1 * w)] = True
    return keep


def test_calibrate_masks_a_fixed_panel_and_not_the_moving_scene(tmp_path: Path) -> None:
    rec = _drive(tmp_path / "drive.mcap", speed=6.0)  # in the sensitivity's band too
    out = tmp_path / "truck.toml"
    result = invoke("calibrate", str(rec), "-o", str(out), "--min-pairs", "40", "--json")
    assert result.exit_code == 0, result.output
    found = json.loads(result.output)
    assert found["basis"] == "can_speed" and found["profiles"] == ["default"]
    masked = _masked_share(found["mask"])
    panel = np.zeros_like(masked)
    panel[PANEL] = True
    # the panel's inside is masked; nothing of the moving scene beside it is
    assert masked[PANEL][8:-8, 8:-8].mean() > 0.9
    assert masked[~panel].mean() < 0.02
    vehicle = load_vehicle(out)
    assert vehicle.detector.roi.profiles["default"].mask == tuple(tuple(r) for r in found["mask"])


def test_calibrate_refuses_a_standstill_in_one_line(tmp_path: Path) -> None:
    rec = _drive(tmp_path / "standing.mcap", speed=0.0, frames=30)
    out = tmp_path / "truck.toml"
    proc = subprocess.run(
        [sys.executable, "-m", "zsd_replay", "calibrate", str(rec), "-o", str(out)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert proc.returncode == 1
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "only 0 frame pairs with the scene moving" in lines[0]
    assert not out.exists()


def test_calibrate_keeps_the_vehicle_file_s_other_keys_and_comments(tmp_path: Path) -> None:
    vehicle = tmp_path / "truck.toml"
    vehicle.write_text(
        "# truck 42, cab camera\n"
        '[vehicle]\nname = "truck-42"\nprofile = "default"\n\n'
        "[gate]\nconfirm_ms = 600  # our fleet's choice\n\n"
        "[detector.roi.profiles.default]\nleft = 0.2\n"
        "mask = [\n  [0.0, 0.9, 1.0, 1.0],\n]\n\n"
        "[detector.decision]\nmin_tracks = 12\n",
        encoding="utf-8",
    )
    rec = _drive(tmp_path / "drive.mcap", speed=6.0)  # in the sensitivity's band too
    result = invoke("calibrate", str(rec), "--vehicle", str(vehicle), "--min-pairs", "40")
    assert result.exit_code == 0, result.output
    text = vehicle.read_text(encoding="utf-8")
    assert "# truck 42, cab camera" in text and "# our fleet's choice" in text
    loaded = load_vehicle(vehicle)
    assert loaded.name == "truck-42" and loaded.gate.confirm_ns == 600_000_000
    prof = loaded.detector.roi.profiles["default"]
    assert prof.left == 0.2 and loaded.detector.decision.min_tracks == 12
    assert prof.mask and (0.0, 0.9, 1.0, 1.0) not in prof.mask  # the old mask replaced


def test_set_mask_reaches_every_roi_profile_of_a_dynamic_roi() -> None:
    text = '[vehicle]\nname = "t"\n\n[detector.roi.profiles.slow]\ntop = 0.1\n'
    edited = set_mask(text, ["default", "slow"], [(0.0, 0.5, 0.25, 1.0)])
    import tomllib

    profiles = tomllib.loads(edited)["detector"]["roi"]["profiles"]
    assert profiles["slow"] == {"top": 0.1, "mask": [[0.0, 0.5, 0.25, 1.0]]}
    assert profiles["default"] == {"mask": [[0.0, 0.5, 0.25, 1.0]]}


def test_an_inline_profile_table_is_refused_rather_than_guessed() -> None:
    text = '[vehicle]\nname = "t"\n[detector]\nroi = { profiles = { default = { left = 0.2 } } }\n'
    import tomllib

    before = tomllib.loads(text)
    with pytest.raises(ConfigError, match=r"cannot edit safely|not TOML"):
        check_written(set_mask(text, ["default"], [(0.0, 0.5, 1.0, 1.0)]), before, ["default"],
                      [(0.0, 0.5, 1.0, 1.0)])  # fmt: skip


def test_cells_to_rects_merges_runs_into_rectangles() -> None:
    cells = np.zeros((4, 8), bool)
    cells[2:, :] = True  # a hood along the bottom
    cells[0, 6:8] = True  # a corner badge
    rects = cells_to_rects(cells)
    assert rects == [(0.75, 0.0, 1.0, 0.25), (0.0, 0.5, 1.0, 1.0)]
    assert Calibration(tuple(rects), 18, (8, 4), 50, 60, "can_speed").to_dict()["cells"] == 18


@pytest.fixture(scope="module")
def highway(tmp_path_factory) -> Path:
    video = DATA / "dashcam_highway_1280x720.mp4"
    if not video.is_file():
        pytest.skip(f"{video} is not here (it sits beside the repository in CI)")
    folder = tmp_path_factory.mktemp("highway")
    out = folder / "highway.mcap"
    result = invoke("import", str(video), "-o", str(out))
    assert result.exit_code == 0, result.output
    return out


@pytest.mark.slow
def test_calibrate_on_the_real_dashcam_finds_the_hood_and_not_the_road(
    highway: Path, tmp_path: Path
) -> None:
    """The highway clip: the car's hood fills the bottom 7 % of the frame (its edge at
    660-690 px of 720; the ROI's bottom 10 % leaves most of it out already). 38 frames,
    no CAN: the detector's moving frames are the basis."""
    out = tmp_path / "car.toml"
    result = invoke(
        "calibrate", str(highway), "-o", str(out), "--min-pairs", "20", "--json", "--mask-only"
    )
    assert result.exit_code == 0, result.output
    found = json.loads(result.output)
    assert found["basis"] == "detector"
    masked = _masked_share(found["mask"], (1280, 720))
    assert masked[690:, :].mean() > 0.5  # the hood, under its edge
    assert masked[520:650, :].mean() == 0.0  # the road ahead, with its lane lines
    assert masked[:300, :].mean() == 0.0  # the sky and the trees
    # Not asserted: the black car ahead (410-500 px high, 780-960 across) keeps its
    # distance for the clip's 1.5 s and is partly masked. Only a longer drive (the
    # default --min-pairs 100 asks for 4 s of motion) can tell it from the vehicle.
    # With the mask, every moving frame after warm-up is still moving.
    jsonl = tmp_path / "states.jsonl"
    result = invoke("replay", str(highway), "--vehicle", str(out), "--jsonl", str(jsonl))
    assert result.exit_code == 0, result.output
    states = [json.loads(line)["state"] for line in jsonl.read_text().splitlines()]
    assert states[4:] == ["moving"] * (len(states) - 4)
