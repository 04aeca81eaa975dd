"""The still background against independent movers (``detector/background.py``)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tests.framegen import clip, quantize, shifted, texture
from zsd_replay.config import load_profile
from zsd_replay.detector import MotionState, ZeroSpeedDetector
from zsd_replay.detector.background import (
    _median,
    occupied_cells,
    translation_cluster,
)
from zsd_replay.detector.result import Roi

W, H = 352, 288
PERIOD = 40_000_000


def _cfg(background: bool):
    # The parallax rule off: where the car's and the road's trajectories mix (the frames
    # the car enters) it says moving on two frames more, the safe side, but not this rule.
    cfg = load_profile("default")
    return dataclasses.replace(
        cfg,
        matching=dataclasses.replace(cfg.matching, background=background),
        decision=dataclasses.replace(cfg.decision, parallax_px=0.0),
    )


def _run(cfg, frames):
    det = ZeroSpeedDetector(cfg)
    return [det.process(f, i * PERIOD) for i, f in enumerate(frames)]


def _traffic(v: float = 4.0, frames: int = 40):
    """A standing truck's camera over a low-texture road (grey levels within +-13); a
    textured car, 125 x 175 px (a third of the ROI), drives through at ``v`` px a frame."""
    rng = np.random.default_rng(0)
    road = 128 + (texture(H, W, seed=1) - 128) * 0.1
    car = texture(125, 175, seed=5)
    for i in range(frames):
        img = road.copy()
        x = round(-115 + v * i)
        x0, x1 = max(0, x), min(W, x + 175)
        if x1 > x0:
            img[75:200, x0:x1] = car[:, x0 - x : x1 - x]
        yield quantize(img, rng, 1.0)


def test_a_car_filling_a_third_of_a_standing_truck_s_view_is_not_the_truck_moving():
    """Without the rule the car's features win RANSAC once it is well in view and its
    steady motion reads as the truck moving (24 of the last 24 frames); with it, after a
    window of the background found still and all over the ROI, the truck stands."""
    off = _run(_cfg(False), list(_traffic()))
    on = _run(_cfg(True), list(_traffic()))
    assert sum(r.state is MotionState.MOVING for r in off[16:]) >= 22
    assert sum(r.state is MotionState.MOVING for r in on[16:]) <= 3
    assert all(r.state is not MotionState.MOVING for r in on[-10:])
    # the frames before the background has held a window are the mover's (safe side)
    assert [r.state for r in on[:16]] == [r.state for r in off[:16]]


def _dots(i, img):
    # a still pattern all over the image: heavy JPEG's blocks, a DVR's grid
    for y in range(20, H, 40):
        for x in range(20, W, 40):
            img[y : y + 6, x : x + 6] = 250 if (x // 40 + y // 40) % 2 else 5


def _hood(i, img):
    img[220:, :] = texture(68, W, seed=3)


@pytest.mark.parametrize("overlay", [_dots, _hood], ids=["still-pattern", "hood"])
@pytest.mark.parametrize("v", [0.6, 4.0])
def test_a_moving_road_under_still_parts_of_the_image_stays_moving(overlay, v):
    """What stands still in a moving truck's image (a pattern all over it, a hood) is
    never taken for the background: the road spans the ROI, no mover does."""
    frames = list(clip(lambda i: (v * i, 0.2 * i), frames=24, overlay=overlay))
    on, off = _run(_cfg(True), frames), _run(_cfg(False), frames)
    assert [r.state for r in on] == [r.state for r in off]
    assert {r.state for r in on[4:]} == {MotionState.MOVING}


def test_translation_cluster_finds_the_densest_motion():
    rng = np.random.default_rng(1)
    still = rng.normal(0.0, 0.05, (60, 2))
    car = rng.normal(0.0, 0.05, (40, 2)) + np.array([6.0, 0.0])
    members = translation_cluster(np.concatenate([still, car]), 1.0)
    assert members[:60].all() and not members[60:].any()


@pytest.mark.parametrize("n", [1, 2, 3, 4, 7, 50, 51, 300])
def test_the_median_is_numpys_bit_for_bit(n):
    """The background's results go into the digest: its faster median must be numpy's
    (equal values; a zero's sign may differ, which no caller sees)."""
    rng = np.random.default_rng(n)
    for _ in range(50):
        x = np.round(rng.normal(0.0, 3.0, (n, 2)), int(rng.integers(0, 4)))  # ties too
        assert np.array_equal(_median(x), np.median(x, axis=0))


def test_occupied_cells_counts_cells_with_two_points():
    roi = Roi(0, 0, 400, 400)
    pts = np.array([[10, 10], [20, 20], [150, 10], [390, 390], [395, 395]], np.float32)
    assert occupied_cells(pts, roi) == 2


def _keep_cfg(keep: float):
    cfg = _cfg(True)
    return dataclasses.replace(
        cfg, matching=dataclasses.replace(cfg.matching, background_keep=keep)
    )


def _launch_with_traffic(launch: int | None, v_car: float = 4.0, frames: int = 44):
    """A low-texture road (grey levels within +-26) under a standing truck, the textured car
    driving through at ``v_car`` px a frame; from frame ``launch`` on the truck pulls away
    (the road moves at 0.05 px/frame^2 more each frame, a gentle launch), or never."""
    rng = np.random.default_rng(0)
    margin = 120
    road = 128 + (texture(H + 2 * margin, W + 2 * margin, seed=1) - 128) * 0.2
    car = texture(125, 175, seed=5)
    for i in range(frames):
        t = 0 if launch is None or i < launch else i - launch
        img = shifted(road, 0.025 * t * t, 0.0, (W, H), margin)
        x = round(-115 + v_car * i)
        x0, x1 = max(0, x), min(W, x + 175)
        if x1 > x0:
            img[75:200, x0:x1] = car[:, x0 - x : x1 - x]
        yield quantize(img, rng, 1.0)


def test_a_background_that_kept_its_points_carries_its_window_over_to_the_mover():
    """With background_keep the frames the still background was itself the dominant
    motion count toward its window, so the car's first frames over RANSAC are no longer
    read as the truck moving; the frames before the car are unchanged."""
    frames = list(_launch_with_traffic(None))
    off, on = _run(_keep_cfg(0.0), frames), _run(_keep_cfg(0.8), frames)
    moving = [i for i, r in enumerate(off) if r.state is MotionState.MOVING]
    assert moving, "the car must read as the truck moving without the rule"
    # the car comes into view at frame 29: before it, the same frames
    assert [r.state for r in on[:29]] == [r.state for r in off[:29]]
    assert sum(r.state is MotionState.MOVING for r in on) < len(moving)


@pytest.mark.parametrize("launch", [14, 20, 28])
def test_a_launch_with_traffic_in_view_reads_moving_as_early_as_before(launch):
    """When the truck pulls away the road takes the background's points along: no
    background that kept its points, so the rule adds nothing and the launch reads as it
    did (moving from the same frame on, never standing once it moved)."""
    frames = list(_launch_with_traffic(launch))
    off, on = _run(_keep_cfg(0.0), frames), _run(_keep_cfg(0.8), frames)
    first = [i for i, r in enumerate(off) if i >= launch and r.state is MotionState.MOVING]
    assert first
    first_on = [i for i, r in enumerate(on) if i >= launch and r.state is MotionState.MOVING]
    assert first_on and first_on[0] <= first[0]
    late = range(first[0] + 4, len(frames))
    assert not any(on[i].state.standing for i in late if not off[i].state.standing)
