"""Both profiles on the labelled sample recordings, their figures against stated floors.

The floors sit a little under what was measured when they were set (README, "Evaluation"),
so a change that makes the detector worse on the samples fails here.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

RECORDINGS = Path(__file__).parents[2] / "recordings"

FLOORS = {
    # profile: {class: 3-class F1 floor}, 2-class unmoving F1 floor, unknown rate ceiling,
    # ceiling of the unsafe rate (moving at 0.3 km/h and above called static or vibration).
    # default: 1 of 45 (stop_and_go's first launch frame at 0.3 km/h); 3 without the onset
    # rule, so the ceiling of 0.03 fails if it is lost.
    "default": ({"static": 0.95, "vibration": 0.88, "moving": 0.90}, 0.93, 0.02, 0.03),
    "paper": ({"static": 0.70, "vibration": 0.75, "moving": 0.90}, 0.93, 0.02, 0.05),
}


@pytest.fixture(scope="module")
def scores(tmp_path_factory) -> dict:
    report = tmp_path_factory.mktemp("eval")
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "zsd_replay",
            "eval",
            str(RECORDINGS),
            "--json",
            "--report",
            str(report),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    out["report_dir"] = str(report)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("profile", sorted(FLOORS))
def test_profile_meets_its_floors(scores, profile):
    s = scores["profiles"][profile]
    f1_floors, unmoving_floor, unknown_ceiling, unsafe_ceiling = FLOORS[profile]
    for cls, floor in f1_floors.items():
        assert s["three_class"][cls]["f1"] >= floor, (profile, cls, s["three_class"][cls])
    assert s["two_class"]["unmoving"]["f1"] >= unmoving_floor
    assert s["unknown_rate"] <= unknown_ceiling
    assert s["unsafe_rate_from_0_3_kmh"] <= unsafe_ceiling, s["unsafe_by_band"]
    assert s["frames"] == 4 * (45 - 4)  # four recordings of 45 frames, warm-up left out


@pytest.mark.slow
def test_default_separates_standing_from_idling_better_than_the_paper(scores):
    d, p = scores["profiles"]["default"], scores["profiles"]["paper"]
    for cls in ("static", "vibration"):
        assert d["three_class"][cls]["f1"] > p["three_class"][cls]["f1"]


@pytest.mark.slow
def test_report_has_tables_and_pictures(scores):
    report = Path(scores["report_dir"])
    text = (report / "report.md").read_text()
    assert "Three classes (paper table 3)" in text and "published" in text
    pngs = sorted(p.name for p in report.glob("*.png"))
    assert pngs == [
        f"confusion_{p}_{k}.png" for p in ("default", "paper") for k in ("2class", "3class")
    ]


def test_a_recording_named_twice_is_scored_once(tmp_path: Path) -> None:
    from click.testing import CliRunner

    from zsd_replay.cli import main

    folder = tmp_path / "recs"
    folder.mkdir()
    rec = folder / "idle_false_brake.mcap"
    rec.write_bytes((RECORDINGS / "idle_false_brake.mcap").read_bytes())
    runner = CliRunner()

    def frames(*args: Path) -> int:
        out = runner.invoke(main, ["eval", *map(str, args), "--profile", "default", "--json"])
        assert out.exit_code == 0, out.output
        return int(json.loads(out.stdout)["profiles"]["default"]["frames"])

    once = frames(rec)
    assert once > 0
    # a folder and a file in it, and the file again by another path: counted three times
    assert frames(folder, rec, folder / ".." / "recs" / rec.name) == once


def test_recordings_without_labels_are_said_to_be_left_out(tmp_path: Path) -> None:
    from click.testing import CliRunner

    from tests.framegen import clip
    from tests.recgen import write_recording
    from zsd_replay.cli import main

    bare = write_recording(tmp_path / "bare.mcap", clip(lambda i: (0.0, 0.0), frames=8))
    out = CliRunner().invoke(
        main, ["eval", str(RECORDINGS / "idle_false_brake.mcap"), str(bare), "--profile", "paper"]
    )
    assert out.exit_code == 0, out.output
    assert (
        f"zsd-replay: warning: 1 of 2 recordings have no labels and are left out of the "
        f"scores: {bare}" in out.stderr
    )
