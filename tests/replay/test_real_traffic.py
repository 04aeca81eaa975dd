"""A still camera over a busy road, of real texture: traffic read as the truck moving.

Issue 14's held-back case: a static camera over a busy road, cars filling a third of the
image, must read unmoving on 95 % of its frames (at filing `default` called 406 of 912
`moving`). We hold no such footage, and the simulator's traffic is flat quads, so the
stand-in is ``synth/traffic.py``: one real frame of the shared lanes clip held still, with
sensor noise (and, for `vibration`, an idling shake), and patches of real texture cut from
the other frames of both shared clips crossing it at 2-40 px a frame, up to about a
third of the image at once. Encoded by ffmpeg, imported with a real CAN log at 0 km/h and its
labels, replayed through the CLI with `default`. The floors are the figures measured on
main when the test was written: a rule that reads more of it moving fails here.
"""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Iterator
from pathlib import Path

import pytest
from click.testing import CliRunner

from tests.recorded import import_with_speed
from zsd_replay.cli import main
from zsd_replay.synth.overlay import U8Array, read_video, write_h264
from zsd_replay.synth.traffic import TrafficSpec, compose_traffic

DATA = Path(__file__).parents[3] / "shared" / "data"
CLIP = DATA / "dashcam_lanes_960x540.mp4"
DONOR = DATA / "dashcam_highway_1280x720.mp4"
WARMUP = 4
SECONDS = 8.0

# shake px -> (the fewest frames unmoving, the most `moving`) of the 196 after warm-up,
# for seed 14, cover 0.5 (README, "Evaluation"). Main at f68e416 read the still clip 108
# unmoving (49 static, 59 vibration), 36 unknown, 52 moving; the shaking one 106
# vibration, 6 unknown, 84 moving. The parts rule's changes since (the background rule
# no longer gives back a stillness the parts rule found to be the truck's parts; bands on
# eighths of the ROI, edge to edge) read the still clip 81 unmoving (39 static, 42
# vibration), 33 unknown, 82 moving, the shaking one the same as before: accepted, since
# the same changes take a truck's parts on real footage from 198 to 2 of 1,255 moving
# frames read standing (the unsafe side; this is benefit). Far from issue 14's 95 %.
# The block against the edges no part covers (the view beside a pillar and above a hood)
# reads it 58 unmoving (30 static, 28 vibration), 49 unknown, 89 moving, the shaking one
# the same again: accepted, since it takes a real drive beside a pillar and above a hood
# from 42 of 217 frames read standing to 1 (test_calibrate_real_parts.py). With Debian 12's
# ffmpeg 5.1.9 encoding the clip, the same main reads it 110 unmoving and 73 moving, the
# shaking one 106 and 79, and the scene-span check (a band two cars fill together is no
# view) changes neither: the floors are what both encoders reach.
FLOORS = {0.0: (58, 89), 0.7: (106, 84)}


@pytest.fixture(scope="module", params=sorted(FLOORS))
def road(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> tuple[Path, float]:
    if not CLIP.is_file() or not DONOR.is_file():
        pytest.skip(f"{DATA} lacks the shared clips (they sit beside the repository in CI)")
    shake = float(request.param)
    folder = tmp_path_factory.mktemp("traffic")
    source, fps = read_video(CLIP)
    donors = read_video(DONOR)[0][::2]
    spec = TrafficSpec(frames=round(SECONDS * fps), fps=fps, shake_px=shake, cover=0.5, seed=14)
    h, w = source[0].shape[:2]
    states: list[str] = []
    covered: list[float] = []

    def images() -> Iterator[U8Array]:
        for frame in compose_traffic(source, donors, spec):
            states.append(frame.state)
            covered.append(frame.covered)
            yield frame.image

    video = folder / "traffic.mp4"
    write_h264(images(), video, size=(w, h), fps=fps)
    # the movers are in view and cover up to about a third of the image (`cover` bounds
    # their boxes summed: what they cover at once is less)
    assert max(covered) > 0.28 and sum(covered) / len(covered) > 0.15
    return import_with_speed(video, states, speed_kmh=0.0, seconds=SECONDS), shake


@pytest.mark.slow
def test_default_reads_a_still_camera_with_real_traffic_crossing_it_as_unmoving(
    road: tuple[Path, float], tmp_path: Path
) -> None:
    rec, shake = road
    jsonl = tmp_path / "states.jsonl"
    result = CliRunner().invoke(main, ["replay", str(rec), "--jsonl", str(jsonl)])
    assert result.exit_code == 0, result.output
    states = [json.loads(line)["state"] for line in jsonl.read_text().splitlines()][WARMUP:]
    counts = Counter(states)
    assert len(states) == round(SECONDS * 25) - WARMUP
    unmoving = counts["static"] + counts["vibration"]
    fewest, most_moving = FLOORS[shake]
    assert unmoving >= fewest, f"{unmoving} of {len(states)} unmoving: {dict(counts)}"
    assert counts["moving"] <= most_moving, f"{counts['moving']} moving: {dict(counts)}"
