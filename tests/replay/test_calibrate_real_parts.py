"""A real drive with a truck's parts laid over it: the parts rule and calibrate's mask.

The shared lanes clip (real, moving at highway speed throughout) with a sun visor, a hood
and burned-in text laid over it, fixed in the image as the parts of a truck are
(``synth/overlay.py``), encoded by ffmpeg and imported with a CAN log at 50 km/h. The
visor and the hood hold most of the tracked features and RANSAC takes their stillness for
the image's: without the parts rule (``matching.parts``, detector/parts.py) `default`
reads much of the drive as standing, with it no frame, and hardly a frame behind parts
that reach into the middle of the view. ``calibrate --mask-only`` on the recording (CAN
speed over 5 km/h: the scene moves; the sensitivity needs 3-8 km/h, which a highway clip
has not) learns the parts as the mask, and with it no frame is standing. A floor of 2
grey levels for a textured cell left the visor's grain of 1.7 unmasked.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from click.testing import CliRunner

from tests.recorded import import_with_speed
from zsd_replay.cli import main
from zsd_replay.synth.overlay import lay_parts, read_video, write_h264

DATA = Path(__file__).parents[3] / "shared" / "data"
CLIP = DATA / "dashcam_lanes_960x540.mp4"
WARMUP = 4


def _drive(folder: Path, laid: tuple[str, ...] = ("visor", "hood", "osd"), **parts: float) -> Path:
    """The lanes clip behind a visor, a hood and burned-in text (or the ``laid`` parts;
    ``parts``: ``lay_parts``'s sizes and grain), imported with a CAN log at 50 km/h and
    labelled moving throughout."""
    if not CLIP.is_file():
        pytest.skip(f"{CLIP} is not here (it sits beside the repository in CI)")
    frames, fps = read_video(CLIP)
    h, w = frames[0].shape[:2]
    video = folder / "parts.mp4"
    write_h264(lay_parts(frames, laid, fps=fps, **parts), video, size=(w, h), fps=fps)
    seconds = len(frames) / fps
    return import_with_speed(video, ["moving"] * len(frames), speed_kmh=50.0, seconds=seconds)


@pytest.fixture(scope="module")
def drive(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _drive(tmp_path_factory.mktemp("parts"))


def _states(rec: Path, tmp_path: Path, *args: str) -> list[str]:
    jsonl = tmp_path / "states.jsonl"
    result = CliRunner().invoke(main, ["replay", str(rec), "--jsonl", str(jsonl), *args])
    assert result.exit_code == 0, result.output
    return [json.loads(line)["state"] for line in jsonl.read_text().splitlines()][WARMUP:]


def _standing(states: list[str]) -> int:
    return sum(s in ("static", "vibration") for s in states)


@pytest.mark.slow
def test_default_reads_a_real_drive_behind_a_truck_s_parts_as_not_standing(
    drive: Path, tmp_path: Path
) -> None:
    text = (Path(__file__).parents[2] / "configs" / "default.toml").read_text(encoding="utf-8")
    off = tmp_path / "no_parts.toml"
    off.write_text(re.sub(r"(?m)^parts = true", "parts = false", text), encoding="utf-8")
    without = _states(drive, tmp_path, "--config", str(off))
    assert _standing(without) >= len(without) // 4, f"{_standing(without)} of {len(without)}"
    states = _states(drive, tmp_path)
    # measured: 0 of 217 (108 without the rule; 7 while the background rule could give the
    # parts' stillness back and the return rule took the drive's window for a shake come
    # back), 151 moving, the rest unknown (few_tracks: the scene's near field lives a frame
    # or two), both of which let the brake through
    assert len(states) == 217 and _standing(states) == 0, f"{_standing(states)} standing"
    assert states.count("moving") >= 150, f"{states.count('moving')} moving"


@pytest.mark.slow
def test_calibrate_masks_a_truck_s_parts_on_a_real_drive(drive: Path, tmp_path: Path) -> None:
    before = _states(drive, tmp_path)
    vehicle = tmp_path / "truck.toml"
    result = CliRunner().invoke(
        main, ["calibrate", str(drive), "-o", str(vehicle), "--mask-only", "--json"]
    )
    assert result.exit_code == 0, result.output
    learned = json.loads(result.output)
    # the visor (top 18 %) and the hood (bottom 22 %) of a 64 x 36 grid: over a third of it
    assert learned["cells"] >= 0.35 * 64 * 36, learned["cells"]
    after = _states(drive, tmp_path, "--vehicle", str(vehicle))
    assert len(after) == len(before) == 217
    # measured: 216 of 217 moving. The other: with libx264 as Debian 12's ffmpeg 5.1.9
    # encodes the clip, one frame vibration (110: the parts masked, the window's
    # trajectories are the far field's, a mean of 0.91 px and a spread of 0.96 px, just
    # under the spread bound); with the encoder of the machine the test was written on,
    # one unknown (few_tracks) where a far field held RANSAC's still motion and the parts
    # rule's strips fitted the road's below it. The far field is the forward camera's
    # limit (README, "Evaluation"); CAN speed vetoes such a frame in the gate.
    assert _standing(after) <= 1, f"{_standing(after)} standing: {after}"
    assert after.count("moving") >= 216, f"{after.count('moving')} of {len(after)}"


@pytest.mark.slow
def test_default_reads_a_real_drive_behind_large_parts_as_hardly_standing(
    tmp_path_factory: pytest.TempPathFactory, tmp_path: Path
) -> None:
    """A visor over the top 30 % and a hood over the bottom 30 %, grain 3: both reach into
    the middle rows of the ROI's grid, which are then more than a quarter still, and only
    the eighths of the ROI between them show the view moving (detector/parts.py)."""
    rec = _drive(
        tmp_path_factory.mktemp("large_parts"), visor_share=0.3, hood_share=0.3, texture_std=3.0
    )
    states = _states(rec, tmp_path)
    # measured: 5 of 217 (65 on the grid's middle rows alone, before the background rule
    # left the parts alone and the return rule asked the trajectories to follow the image:
    # 59); the rest moving or unknown
    assert len(states) == 217 and _standing(states) <= 5, f"{_standing(states)} standing"


@pytest.mark.slow
def test_default_reads_a_real_drive_beside_a_pillar_and_above_a_hood_as_not_standing(
    tmp_path_factory: pytest.TempPathFactory, tmp_path: Path
) -> None:
    """An A-pillar down the left and a hood along the bottom, grain 2.5: every row of the
    ROI holds the pillar's still points and every column the hood's, so no band between
    parts is a quarter still or less; the view moves in the block beside and above them
    (detector/parts.py, ``moving_block``)."""
    rec = _drive(tmp_path_factory.mktemp("pillar"), ("pillar", "hood"), texture_std=2.5)
    states = _states(rec, tmp_path)
    # measured: 1 of 217 (42 without the block against the edges), the second decided
    # frame, where the rule first fits the scene and the window's trajectories that survive
    # the switch are the far field's, near still; 108 moving (97 with Debian 12's ffmpeg
    # 5.1.9: the encoder's build moves these figures), the rest unknown (few_tracks), which
    # lets the brake through as moving does
    assert len(states) == 217 and _standing(states) <= 1, f"{_standing(states)} standing"
    assert states.count("moving") >= 97, f"{states.count('moving')} moving"
