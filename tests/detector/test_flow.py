"""The Lucas-Kanade path: corners, tracking, the tracker's bookkeeping, and determinism."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import pytest

from tests.framegen import clip, shifted_pair, texture
from zsd_replay.config import FlowConfig, load_profile
from zsd_replay.detector import MotionState, ZeroSpeedDetector
from zsd_replay.detector.flow import (
    PointTracker,
    detect_corners,
    to_frame,
    track_with_allowance,
)
from zsd_replay.results import summarize

SIZE = (352, 288)


@pytest.fixture(scope="module")
def tex() -> np.ndarray:
    return texture(SIZE[1] + 160, SIZE[0] + 160, seed=3)


def _pair(tex: np.ndarray, dx: float, dy: float, noise: float = 0.5):
    return shifted_pair(tex, dx, dy, SIZE, noise=noise)


# Half-pixel shifts are exact in the generated frames; other fractions carry the cubic
# warp's own phase error (a few hundredths), as in the SIFT stage's test.
@pytest.mark.parametrize(
    ("dx", "dy", "tol"),
    [
        (0.0, 0.0, 0.01),
        (0.5, -0.5, 0.01),
        (0.37, -0.21, 0.05),
        (4.6, 2.3, 0.05),
        (-23.0, 11.5, 0.05),
    ],
)
def test_a_known_shift_is_tracked_to_a_few_hundredths_of_a_pixel(tex, dx, dy, tol):
    a, b = _pair(tex, dx, dy)
    pts = detect_corners(a, np.zeros((0, 2), np.float32), max_corners=300)
    nxt, ok, _ = track_with_allowance(a, b, pts, win_px=13, levels=3, fb_max_px=0.05)
    assert ok.sum() > 150
    d = nxt[ok] - pts[ok]
    np.testing.assert_allclose(np.median(d, axis=0), [dx, dy], atol=tol)
    # Each point, not just their median: the spread and shake thresholds are 0.1-0.3 px.
    assert np.percentile(np.hypot(*(d - [dx, dy]).T), 95) < 0.1


def test_a_patch_that_changes_under_a_point_fails_the_backward_check(tex):
    a, b = _pair(tex, 1.0, 0.0)
    b = b.copy()
    b[100:180, 100:180] = np.random.default_rng(1).integers(0, 255, (80, 80), dtype=np.uint8)
    pts = detect_corners(a, np.zeros((0, 2), np.float32), max_corners=300)
    _, ok, _ = track_with_allowance(a, b, pts, fb_max_px=0.05)
    inside = (pts[:, 0] > 110) & (pts[:, 0] < 170) & (pts[:, 1] > 110) & (pts[:, 1] < 170)
    assert inside.sum() >= 5
    assert not ok[inside].any()
    assert ok[~inside].mean() > 0.9


def test_new_corners_keep_their_distance_from_the_points_already_tracked(tex):
    a, _ = _pair(tex, 0.0, 0.0)
    existing = np.array([[100.0, 100.0], [200.0, 150.0]], np.float32)
    new = detect_corners(a, existing, max_corners=500, min_distance_px=7.0)
    assert new.shape[0] > 100
    dist = np.hypot(*(new[:, None, :] - existing[None, :, :]).transpose(2, 0, 1))
    assert dist.min() >= 6.5


def test_the_tracker_lists_tracked_points_first_and_pairs_them_in_order(tex):
    a, b = _pair(tex, 1.5, 0.5)
    tracker = PointTracker(max_points=200, redetect_below=150)
    first, prev_idx, cur_idx = tracker.step(a, "roi")
    assert first.shape[0] == 200 and prev_idx.shape[0] == 0
    second, prev_idx, cur_idx = tracker.step(b, "roi")
    assert prev_idx.shape[0] > 150
    np.testing.assert_array_equal(cur_idx, np.arange(prev_idx.shape[0]))
    moved = second[cur_idx] - first[prev_idx]
    np.testing.assert_allclose(np.median(moved, axis=0), [1.5, 0.5], atol=0.02)


def test_another_roi_starts_the_tracker_over(tex):
    a, b = _pair(tex, 1.0, 0.0)
    tracker = PointTracker()
    tracker.step(a, "roi-a")
    points, prev_idx, _ = tracker.step(b, "roi-b")
    assert prev_idx.shape[0] == 0 and points.shape[0] > 0


def test_work_positions_map_to_frame_pixels_like_the_sift_stage():
    pts = np.array([[0.0, 0.0], [175.5, 10.0]], np.float32)
    got = to_frame(pts, offset=(106, 28), scale=0.5)
    np.testing.assert_allclose(got, [[106.5, 28.5], [106 + 351.5, 28 + 20.5]])


def _lk(**changes):
    cfg = load_profile("default")
    return dataclasses.replace(cfg, flow=dataclasses.replace(cfg.flow, method="lk", **changes))


def _run(frames, cfg):
    det = ZeroSpeedDetector(cfg)
    return [det.process(f, i * 40_000_000) for i, f in enumerate(frames)]


def test_lucas_kanade_path_reads_still_and_moving_texture():
    still = _run(clip(lambda i: (0.0, 0.0), noise=1.5), _lk())
    moving = _run(clip(lambda i: (1.5 * i, -0.5 * i)), _lk())
    assert {r.state for r in still[4:]} == {MotionState.STATIC}
    assert {r.state for r in moving[4:]} == {MotionState.MOVING}
    # Every point is tracked from frame to frame, never re-found by a descriptor.
    assert all(r.keypoints <= _lk().flow.max_points for r in moving)
    for r in moving[4:]:
        assert r.mean_displacement_px == pytest.approx(np.hypot(6.0, 2.0), abs=0.1)


def test_lucas_kanade_path_is_identical_with_one_or_two_opencv_threads():
    frames = list(clip(lambda i: (0.9 * i, 0.2 * np.sin(i)), frames=24, noise=1.5))
    cfg = _lk(redetect_every=3)
    before = cv2.getNumThreads()
    try:
        cv2.setNumThreads(1)
        one = summarize(_run(frames, cfg))
        cv2.setNumThreads(2)
        two = summarize(_run(frames, cfg))
        cv2.setNumThreads(4)
        four = summarize(_run(frames, cfg))
    finally:
        cv2.setNumThreads(before)
    assert one.digest == two.digest == four.digest
    assert one.frames == 24


def test_flow_off_stays_out_of_the_config_digest():
    """Adding the stage left every earlier digest, and so every expected output, as it was."""
    from zsd_replay.config import config_digest

    paper = load_profile("paper")
    assert paper.flow == FlowConfig()
    lk = dataclasses.replace(paper, flow=FlowConfig(method="lk"))
    assert config_digest(lk) != config_digest(paper)
    expected = "1195c89b713033dd1558bea8ded55bfe1eacdca8f82e9a75943fd493085c74af"
    assert config_digest(paper) == expected  # as in recordings/*.paper.expected.tsv
