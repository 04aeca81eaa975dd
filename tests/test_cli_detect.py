"""The ``detect`` and ``bench`` commands, run as a user would."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import cv2
import jsonschema
import numpy as np
import pytest

from tests.framegen import clip

ROOT = Path(__file__).parents[1]
DASHCAM = ROOT / "tests" / "data" / "dashcam_highway_1280x720.mp4"
SCHEMA = json.loads((ROOT / "schemas" / "detector_result.schema.json").read_text())


def zsd(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "zsd_replay", *args], capture_output=True, text=True, timeout=300
    )


@pytest.fixture(scope="module")
def still_video(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("video") / "still.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 25.0, (352, 288))
    for frame in clip(lambda i: (0.0, 0.0), frames=10):
        writer.write(cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR))
    writer.release()
    return path


def test_detect_writes_schema_valid_json_lines_and_a_span_summary(tmp_path, still_video):
    out = tmp_path / "r.jsonl"
    proc = zsd("detect", str(still_video), "--jsonl", str(out), "--profile", "paper")
    assert proc.returncode == 0, proc.stderr
    lines = [json.loads(x) for x in out.read_text().splitlines()]
    assert len(lines) == 10
    for obj in lines:
        jsonschema.validate(obj, SCHEMA)
    assert [o["state"] for o in lines[4:]] == ["static"] * 6
    assert "static" in proc.stdout and "digest:" in proc.stdout


def test_detect_to_stdout_keeps_the_summary_on_stderr(still_video):
    proc = zsd("detect", str(still_video), "--max-frames", "6", "--json")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert len(lines) == 6 and all(json.loads(x)["frame"] == i for i, x in enumerate(lines))
    summary = json.loads(proc.stderr)
    assert summary["frames"] == 6 and summary["profile"] == "default"


def test_detect_dashcam_summary_is_moving(tmp_path):
    proc = zsd("detect", str(DASHCAM), "--jsonl", str(tmp_path / "d.jsonl"), "--json")
    summary = json.loads(proc.stdout)
    assert summary["frames"] == 38
    assert summary["states"]["moving"] >= 30


@pytest.mark.parametrize(
    ("make", "expected"),
    [
        (lambda p: None, "no such file"),
        (lambda p: p.write_bytes(b"not a video at all" * 100), "cannot be opened as video"),
        (lambda p: p.write_bytes(DASHCAM.read_bytes()[:4000]), "video"),
        (lambda p: p.mkdir(), "not a file"),
    ],
    ids=["missing", "garbage", "truncated", "directory"],
)
def test_detect_on_a_bad_file_fails_with_one_line(tmp_path, make, expected):
    path = tmp_path / "clip.mp4"
    make(path)
    proc = zsd("detect", str(path))
    assert proc.returncode != 0
    assert proc.stderr.count("\n") == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    assert expected in proc.stderr and str(path) in proc.stderr


def test_detect_with_a_bad_config_fails_with_one_line(tmp_path, still_video):
    cfg = tmp_path / "bad.toml"
    cfg.write_text("[decision]\nsigma_threshold_px = -1\n")
    proc = zsd("detect", str(still_video), "--config", str(cfg))
    assert proc.returncode == 1
    assert proc.stderr.strip().endswith("must be in [0, 5]")
    assert proc.stderr.count("\n") == 1


def test_bench_prints_both_profiles_at_both_sizes_as_json():
    proc = zsd("bench", "--frames", "5", "--json")
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    cases = {(c["profile"], c["width"], c["height"]) for c in report["cases"]}
    assert cases == {(p, w, h) for p in ("paper", "default") for w, h in ((704, 576), (1280, 720))}
    for case in report["cases"]:
        lat = case["latency_ms"]
        assert set(lat) >= {"features", "matching", "total"}
        assert lat["total"]["p50"] <= lat["total"]["p99"]
    assert report["machine"]["cores"] >= 1


def test_help_lists_the_commands():
    proc = zsd("--help")
    assert proc.returncode == 0
    assert "detect" in proc.stdout and "bench" in proc.stdout


def test_frames_written_as_gray_are_decoded_as_bgr(still_video):
    cap = cv2.VideoCapture(str(still_video))
    ok, frame = cap.read()
    assert ok and frame.ndim == 3 and np.asarray(frame).dtype == np.uint8


def test_detect_runs_a_vehicle_files_detector(tmp_path, still_video):
    vehicle = tmp_path / "truck.toml"
    vehicle.write_text(
        '[vehicle]\nname = "t"\n[detector.roi.profiles.default]\nleft = 0.5\n', encoding="utf-8"
    )
    plain, narrowed = tmp_path / "a.jsonl", tmp_path / "b.jsonl"
    assert zsd("detect", str(still_video), "--jsonl", str(plain)).returncode == 0
    proc = zsd("detect", str(still_video), "--jsonl", str(narrowed), "--vehicle", str(vehicle))
    assert proc.returncode == 0, proc.stderr
    rois = {json.loads(x)["roi_px"][0] for x in narrowed.read_text().splitlines()}
    assert rois == {176}  # half of 352 px: the vehicle's ROI, not the profile's 15 %
    assert {json.loads(x)["roi_px"][0] for x in plain.read_text().splitlines()} == {53}
