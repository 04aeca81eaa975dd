"""Camera health: frozen, black, saturated and blank frames, broken timelines, per kind of source.

Three kinds of source, each with a frozen camera and a still scene: a live camera (frames
straight from the synthetic sensor into the detector), a JPEG recording (``synth`` written
and replayed) and an imported video (real ffmpeg H.264, ``import``, ``replay``).
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
from pathlib import Path

import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from tests.framegen import clip
from zsd_replay.cli import main
from zsd_replay.config import HealthConfig, load_profile
from zsd_replay.detector import MotionState, Roi, UnknownReason, ZeroSpeedDetector
from zsd_replay.detector.health import (
    CameraHealth,
    changed_share,
    frame_fault,
    timeline_fault,
)
from zsd_replay.synth import generate
from zsd_replay.synth.overlay import write_h264

FFMPEG = "/usr/bin/ffmpeg"
WINDOW = 5
PERIOD = 40_000_000  # 25 fps
SIZE = (352, 288)


def run(frames, times=None, profile="default"):
    det = ZeroSpeedDetector(load_profile(profile))
    frames = list(frames)
    times = times if times is not None else [i * PERIOD for i in range(len(frames))]
    return [det.process(f, t) for f, t in zip(frames, times, strict=True)]


def first(results, reason):
    return next(i for i, r in enumerate(results) if r.reason is reason)


# --- the pure checks ----------------------------------------------------------------------------


def test_changed_share_counts_every_pixel_that_differs_at_all():
    a = np.zeros((10, 10), np.uint8)
    b = a.copy()
    assert changed_share(a, b) == 0.0
    b[0, :3] = 1
    assert changed_share(a, b) == pytest.approx(0.03)
    assert changed_share(a, np.zeros((5, 5), np.uint8)) == 1.0  # other sizes: not a repeat


@pytest.mark.parametrize(
    ("fill", "reason"),
    [
        (0, UnknownReason.BLACK),
        (16, UnknownReason.BLACK),  # video black
        (255, UnknownReason.SATURATED),
        (235, UnknownReason.SATURATED),  # video white
        (128, UnknownReason.BAD_FRAME),  # a uniform grey: blank
    ],
)
def test_frame_fault_names_what_the_roi_shows(fill, reason):
    rng = np.random.default_rng(0)
    crop = np.full((100, 100), fill, np.uint8)
    # 1 % of the pixels anything at all: still black or white, not blank by accident.
    idx = rng.choice(crop.size, 100, replace=False)
    crop.flat[idx] = rng.integers(0, 256, 100) if fill in (0, 255) else fill
    assert frame_fault(crop) is reason


def test_frame_fault_passes_a_dark_but_textured_night_roi():
    rng = np.random.default_rng(1)
    crop = rng.integers(10, 60, (100, 100)).astype(np.uint8)  # dark, a fifth above black
    assert frame_fault(crop) is UnknownReason.NONE


def test_timeline_fault_backwards_gap_and_fine():
    kw = {"last_seen": 1000, "last_fed": 1000, "period": 100.0, "max_gap_periods": 2.5}
    assert timeline_fault(1000, **kw) is UnknownReason.TIME_BACKWARDS  # not after: backwards
    assert timeline_fault(900, **kw) is UnknownReason.TIME_BACKWARDS
    assert timeline_fault(1250, **kw) is UnknownReason.NONE
    assert timeline_fault(1251, **kw) is UnknownReason.FRAME_GAP
    no_period = {**kw, "period": None}
    assert timeline_fault(5000, **no_period) is UnknownReason.NONE  # no period learnt yet


def test_a_rewritten_buffer_is_compared_with_a_copy_of_the_frame_before():
    health = CameraHealth(HealthConfig())
    roi = Roi(0, 0, 64, 64)
    buf = np.random.default_rng(2).integers(0, 256, (64, 64)).astype(np.uint8)
    assert health.check(buf, roi, 0).reason is UnknownReason.NONE
    health.fed(buf, 0)
    buf[:] = np.random.default_rng(3).integers(0, 256, (64, 64))  # the driver rewrote it
    assert health.check(buf, roi, PERIOD).reason is UnknownReason.NONE
    assert health.check(buf, roi, 2 * PERIOD).reason is UnknownReason.FROZEN


# --- a live camera -----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def live_still():
    """A standing truck, engine off, straight from the synthetic sensor (noise in every frame)."""
    rec = generate("static", seed=0, seconds=1.2, size=SIZE)
    return [f.image for f in rec.frames()]


@pytest.mark.parametrize("profile", ["default", "paper"])
def test_live_still_scene_is_static_and_a_frozen_live_camera_is_unknown_at_once(
    live_still, profile
):
    still = run(live_still, profile=profile)
    assert all(r.valid and r.state.standing for r in still[WINDOW - 1 :])  # paper: some vibration
    # The capture hangs at frame 10 and hands out that buffer from then on.
    frozen = run(live_still[:11] + [live_still[10]] * 19, profile=profile)
    assert [r.state for r in frozen[:11]] == [r.state for r in still[:11]]
    assert all(r.reason is UnknownReason.FROZEN for r in frozen[11:])
    assert not any(r.valid for r in frozen[11:])


def test_a_live_camera_that_freezes_halfway_through_a_creep_is_unknown_from_the_first_repeat():
    # 1 px a frame (about 0.4 km/h on the benchmark's camera), then the last frame held.
    moving = list(clip(lambda i: (1.0 * i, 0.0), frames=20, size=SIZE))
    results = run(moving[:12] + [moving[11]] * 8)
    assert results[11].state is MotionState.MOVING
    assert all(r.reason is UnknownReason.FROZEN for r in results[12:])


@pytest.mark.parametrize("ring", [2, 3, 4, 8])
@pytest.mark.parametrize("profile", ["default", "paper"])
def test_a_hung_capture_cycling_through_its_ring_of_buffers_is_frozen(ring, profile):
    # A creep at 1 px a frame; from frame 12 the capture hands out its last `ring` buffers
    # over and over. No frame equals the one just before it, and a ring of 2 or 4 starts
    # and ends the five-frame window on the same buffer: without the ring compare it read
    # standing (2 and 4 buffers: vibration / static on every frame from 16 on).
    moving = list(clip(lambda i: (1.0 * i, 0.0), frames=40, size=SIZE))
    buffers = moving[12 - ring : 12]
    frames = moving[:12] + [buffers[k % ring] for k in range(28)]
    results = run(frames, profile=profile)
    assert results[11].state is MotionState.MOVING
    assert all(r.reason is UnknownReason.FROZEN for r in results[12:])
    assert not any(r.valid for r in results[12:])


def test_a_ring_longer_than_repeat_frames_is_not_caught_and_one_within_it_is():
    # The bound is the configuration's: a ring of 8 needs repeat_frames >= 8.
    moving = list(clip(lambda i: (1.0 * i, 0.0), frames=40, size=SIZE))
    frames = moving[:12] + [moving[4 + k % 8] for k in range(28)]
    for repeat, caught in ((7, False), (8, True)):
        cfg = load_profile("default")
        cfg = dataclasses.replace(cfg, health=dataclasses.replace(cfg.health, repeat_frames=repeat))
        det = ZeroSpeedDetector(cfg)
        results = [det.process(f, i * PERIOD) for i, f in enumerate(frames)]
        frozen = [r.reason is UnknownReason.FROZEN for r in results[12:]]
        assert all(frozen) if caught else not any(frozen)


def test_a_hung_buffer_encoded_again_at_a_quality_that_cycles_is_frozen():
    # An MJPEG camera creeping at 1 px a frame whose sensor hangs at frame 10 while its
    # encoder keeps compressing that raw buffer, the rate control stepping the quality 84,
    # 85, 86: a step changes about a third of the ROI's pixels, so no frame equals the one
    # before, but each quality's pixels come back three frames on.
    moving = list(clip(lambda i: (1.0 * i, 0.0), frames=30, size=SIZE))
    frames = [_jpeg(f, 85) for f in moving[:11]]
    frames += [_jpeg(moving[10], 84 + k % 3) for k in range(19)]
    results = run(frames)
    assert results[10].state is MotionState.MOVING
    assert all(r.reason is UnknownReason.FROZEN for r in results[14:])
    assert not any(r.valid and r.state.standing for r in results[11:])


def test_one_duplicated_frame_is_one_unknown_frame_and_the_window_carries_on():
    moving = list(clip(lambda i: (1.0 * i, 0.0), frames=16, size=SIZE))
    frames = [*moving[:10], moving[9], *moving[10:]]
    results = run(frames, [i * PERIOD for i in range(len(frames))])
    assert results[10].reason is UnknownReason.FROZEN
    # No warm-up after it: the next fresh frame is two periods on, within the gap allowed.
    assert all(r.state is MotionState.MOVING for r in results[11:])


def test_two_dropped_frames_restart_the_window_and_one_does_not():
    frames = list(clip(lambda i: (0.0, 0.0), frames=24, size=SIZE))
    one = [i * PERIOD for i in range(12)] + [(i + 1) * PERIOD for i in range(12, 24)]
    results = run(frames, one)
    assert all(r.valid for r in results[WINDOW - 1 :])
    two = [i * PERIOD for i in range(12)] + [(i + 2) * PERIOD for i in range(12, 24)]
    results = run(frames, two)
    assert results[12].reason is UnknownReason.FRAME_GAP
    assert [r.reason for r in results[13:16]] == [UnknownReason.WARMUP] * 3
    assert results[16].state is MotionState.STATIC


def test_a_frame_time_that_goes_backwards_restarts_the_window():
    frames = list(clip(lambda i: (0.0, 0.0), frames=20, size=SIZE))
    times = [i * PERIOD for i in range(20)]
    times[10] = times[9] - PERIOD // 2
    results = run(frames, times)
    assert results[10].reason is UnknownReason.TIME_BACKWARDS
    assert [r.reason for r in results[11:14]] == [UnknownReason.WARMUP] * 3
    assert results[14].state is MotionState.STATIC


def test_a_change_of_resolution_restarts_the_window():
    small = list(clip(lambda i: (0.0, 0.0), frames=10, size=SIZE))
    large = list(clip(lambda i: (0.0, 0.0), frames=10, size=(704, 576), seed=5))
    results = run(small + large)
    assert results[10].reason is UnknownReason.RESOLUTION_CHANGE
    assert [r.reason for r in results[11:14]] == [UnknownReason.WARMUP] * 3
    assert results[14].state is MotionState.STATIC


@pytest.mark.parametrize(
    ("fill", "reason"), [(0, UnknownReason.BLACK), (255, UnknownReason.SATURATED)]
)
def test_black_or_saturated_frames_in_a_drive_are_unknown_and_stay_out_of_the_window(fill, reason):
    moving = list(clip(lambda i: (1.0 * i, 0.0), frames=20, size=SIZE))
    frames = [*moving[:10], np.full_like(moving[0], fill), *moving[11:]]
    results = run(frames)
    assert results[10].reason is reason
    assert all(r.state is MotionState.MOVING for r in results[11:])


# --- a JPEG recording --------------------------------------------------------------------------


def _jpeg(img, quality):
    ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, quality])
    assert ok
    return cv2.imdecode(buf, cv2.IMREAD_COLOR)


@pytest.mark.parametrize("quality", [85, 35])
def test_jpeg_still_scene_is_static_and_a_frozen_camera_in_jpeg_is_unknown(live_still, quality):
    frames = [_jpeg(f, quality) for f in live_still]
    still = run(frames)
    assert all(r.valid and r.state.standing for r in still[WINDOW - 1 :])
    # The recorder encodes the same hung buffer each time: the same bytes, the same pixels.
    frozen = run(frames[:11] + [_jpeg(live_still[10], quality) for _ in range(19)])
    assert all(r.reason is UnknownReason.FROZEN for r in frozen[11:])


def test_a_frozen_camera_with_a_live_clock_burned_in_is_still_frozen():
    rec = generate("static", seed=0, seconds=1.2, size=SIZE, confounders=["osd"])
    base = rec.scene.render(0.0, rec.shake.offset_at(0.0, 0.0))
    frames = []
    for i in range(len(rec)):
        img = cv2.cvtColor(base, cv2.COLOR_GRAY2BGR)
        rec.confounders.osd(img, i / 25.0, i)  # the DVR keeps stamping the time
        frames.append(_jpeg(cv2.convertScaleAbs(img), 85))
    results = run(frames)
    assert all(r.reason is UnknownReason.FROZEN for r in results[1:])


# --- an imported video (H.264 through ffmpeg, import, replay) -----------------------------------


def _encode(frames: list[np.ndarray], path: Path, crf: int) -> None:
    frames = [cv2.cvtColor(f, cv2.COLOR_GRAY2BGR) if f.ndim == 2 else f for f in frames]
    h, w = frames[0].shape[:2]
    write_h264(frames, path, size=(w, h), fps=25.0, crf=crf)


def _import_and_replay(video: Path, tmp: Path) -> list[dict[str, object]]:
    runner = CliRunner()
    rec = tmp / (video.stem + ".mcap")
    out = runner.invoke(main, ["import", str(video), "-o", str(rec)])
    assert out.exit_code == 0, out.output
    jsonl = tmp / (video.stem + ".jsonl")
    out = runner.invoke(main, ["replay", str(rec), "--jsonl", str(jsonl)])
    assert out.exit_code == 0, out.output
    return [json.loads(line) for line in jsonl.read_text().splitlines()]


def test_imported_one_frame_looped_is_unknown_not_static(live_still, tmp_path):
    # The reproduction: ffmpeg -loop 1 of one picture read static 96, unknown 4.
    png = tmp_path / "one.png"
    cv2.imwrite(str(png), live_still[0])
    video = tmp_path / "loop.mp4"
    subprocess.run(
        [FFMPEG, "-loglevel", "error", "-y", "-loop", "1", "-i", str(png), "-t", "2",
         "-r", "25", "-c:v", "libx264", "-pix_fmt", "yuv420p", str(video)],
        check=True,
    )  # fmt: skip
    results = _import_and_replay(video, tmp_path)
    assert len(results) == 50
    assert not any(r["valid"] for r in results)
    # x264 touches up a few frames of the loop: each is one fresh frame after a long
    # freeze, so it restarts the window and never fills it.
    reasons = [r["reason"] for r in results]
    assert set(reasons) <= {"warmup", "frozen", "frame_gap"}
    assert reasons.count("frozen") >= 40


def test_imported_drive_that_freezes_halfway_is_unknown_within_a_frame(tmp_path):
    moving = list(clip(lambda i: (1.0 * i, 0.0), frames=25, size=SIZE))
    video = tmp_path / "half.mp4"
    _encode(moving + [moving[-1]] * 25, video, crf=23)
    results = _import_and_replay(video, tmp_path)
    assert results[24]["state"] == "moving"
    assert all(r["reason"] == "frozen" for r in results[25:])


def test_imported_still_scene_is_never_moving_and_reads_frozen_once_the_encoder_repeats(
    tmp_path,
):
    # A still scene in H.264: x264 stops coding the sensor noise after about a second and
    # repeats the picture exactly, which cannot be told from a frozen camera (unknown).
    frames = [f.image for f in generate("static", seed=1, seconds=2.4, size=SIZE).frames()]
    video = tmp_path / "still.mp4"
    _encode(frames, video, crf=23)
    results = _import_and_replay(video, tmp_path)
    states = [r["state"] for r in results]
    assert "moving" not in states
    # While x264 still codes the noise the scene reads standing, as from a live camera.
    assert set(states[WINDOW - 1 : 15]) <= {"static", "vibration"}
    assert {r["reason"] for r in results if not r["valid"]} <= {"warmup", "frozen", "frame_gap"}


def test_the_thumb_pre_check_never_hides_a_repeat_the_whole_compare_finds():
    # Random ROIs (any offset), masks (some keeping no pixel on the 4-px grid) and frames
    # that differ from the one before in a few pixels, some of them all on the grid: the
    # health check says frozen exactly when the whole ROI differs in frozen_share or less.
    rng = np.random.default_rng(7)
    for trial in range(300):
        h, w = int(rng.integers(24, 80)), int(rng.integers(24, 80))
        y0, x0 = int(rng.integers(0, 9)), int(rng.integers(0, 9))
        roi = Roi(x0, y0, int(rng.integers(x0 + 8, w + 1)), int(rng.integers(y0 + 8, h + 1)))
        prev = rng.integers(0, 256, (h, w), dtype=np.uint8)
        cur = prev.copy()
        rh, rw = roi.y1 - roi.y0, roi.x1 - roi.x0
        mask = None
        if trial % 3 == 0:
            mask = np.zeros((rh, rw), np.uint8)
            mask[(4 - roi.y0 % 4) % 4 + 1 :: 4, :] = 255  # rows off the grid only
        elif trial % 3 == 1:
            mask = np.where(rng.random((rh, rw)) < 0.5, 255, 0).astype(np.uint8)
        on_grid = trial % 2 == 0
        ys, xs = np.mgrid[roi.y0 : roi.y1, roi.x0 : roi.x1]
        cells = (ys % 4 == 0) & (xs % 4 == 0) if on_grid else np.ones_like(ys, bool)
        ys, xs = ys[cells], xs[cells]
        pick = rng.choice(len(ys), size=min(len(ys), int(rng.integers(0, 6))), replace=False)
        cur[ys[pick], xs[pick]] ^= 0x80
        health = CameraHealth(HealthConfig())
        health.check(prev, roi, 0, mask)
        verdict = health.check(cur, roi, 40_000_000, mask)
        crop_a, crop_b = (
            prev[roi.y0 : roi.y1, roi.x0 : roi.x1],
            cur[roi.y0 : roi.y1, roi.x0 : roi.x1],
        )
        whole = changed_share(crop_a, crop_b, mask) <= HealthConfig().frozen_share
        if frame_fault(crop_b, mask=mask) is UnknownReason.NONE:
            assert (verdict.reason is UnknownReason.FROZEN) is whole, trial
