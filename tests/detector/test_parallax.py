"""A spread that is parallax, not shake (``decision.parallax_px``)."""

from __future__ import annotations

import dataclasses
import math

import cv2
import numpy as np

from tests.framegen import clip, texture
from zsd_replay.config import load_profile
from zsd_replay.detector import MotionState, ZeroSpeedDetector
from zsd_replay.detector.statistics import never_moved, parallax_spread

PERIOD = 40_000_000
WINDOW = 5


def _run(cfg, frames):
    det = ZeroSpeedDetector(cfg)
    return [det.process(f, i * PERIOD) for i, f in enumerate(frames)]


def _cfg(parallax_px: float):
    cfg = load_profile("default")
    return dataclasses.replace(
        cfg, decision=dataclasses.replace(cfg.decision, parallax_px=parallax_px)
    )


def _creeping_forward(rate: float = 0.002, frames: int = 14):
    """A forward camera creeping: the image grows about its centre by ``rate`` a frame."""
    tex = texture(288 + 128, 352 + 128, seed=3)
    rng = np.random.default_rng(4)
    for i in range(frames):
        m = cv2.getRotationMatrix2D((176 + 64, 144 + 64), 0.0, 1.0 + rate * i)
        m[:, 2] -= 64
        img = cv2.warpAffine(tex, m, (352, 288), flags=cv2.INTER_CUBIC)
        yield np.clip(img + rng.normal(0, 1.0, img.shape), 0, 255).astype(np.uint8)


def test_a_creeping_forward_camera_s_expansion_is_moving_not_vibration():
    """Features near the ROI's edge move 0.35 px a frame outward, those at the centre
    none: the trajectories' mean (0.7 px) is under the 1.03 px the threshold scales to
    at 352 px wide, their spread (0.55 px) under the 1 px bound, so it read vibration.
    The spread is all where the features are: parallax, a travelling camera."""
    frames = list(_creeping_forward())
    off = _run(_cfg(0.0), frames)[WINDOW - 1 :]
    on = _run(_cfg(0.65), frames)[WINDOW - 1 :]
    assert all(r.state.standing for r in off)
    assert {r.state for r in on} == {MotionState.MOVING}


def test_a_rigid_cab_shake_has_no_parallax_and_stays_standing():
    shake = list(clip(lambda i: (1.2 * math.sin(2.1 * i), 0.8 * math.cos(1.7 * i)), frames=20))
    still = list(clip(lambda i: (0.0, 0.0), frames=12, noise=1.5))
    for frames in (shake, still):
        on, off = _run(_cfg(0.65), frames), _run(_cfg(0.0), frames)
        assert [r.state for r in on] == [r.state for r in off]


def test_parallax_spread_is_the_position_dependent_part_of_the_displacements():
    rng = np.random.default_rng(0)
    start = rng.uniform(0, 300, (50, 2))
    noise = rng.normal(0, 0.3, (50, 2))
    shake = np.stack([start, start + np.array([1.0, -0.5]) + noise], axis=1)
    zoom = np.stack([start, start + 0.01 * (start - 150.0)], axis=1)
    assert parallax_spread(list(shake)) < 0.15  # noise and a translation: none
    expected = 0.01 * math.sqrt(((start - start.mean(axis=0)) ** 2).sum(axis=1).mean())
    assert math.isclose(parallax_spread(list(zoom)), expected, rel_tol=1e-9)
    assert parallax_spread(list(zoom[:9])) == 0.0  # too few to say


def test_explain_names_the_parallax_rule():
    from zsd_replay.detector import explain

    on = _run(_cfg(0.65), list(_creeping_forward()))[WINDOW - 1 :]
    assert all("parallax" in explain(r) for r in on)


def test_the_rules_read_an_array_of_trajectories_as_they_read_a_list() -> None:
    # The detector hands its full trajectories over as one n x window x 2 array; a list of
    # paths must give the same answer, bit for bit.
    rng = np.random.default_rng(3)
    still = rng.normal(0.0, 0.05, (12, 5, 2)) + rng.uniform(0, 300, (12, 1, 2))
    moving = still + np.linspace(0.0, 3.0, 5)[None, :, None] * rng.uniform(0.5, 2.0, (12, 1, 1))
    for paths in (still, moving, np.concatenate([still, moving])):
        as_list = [list(map(tuple, p)) for p in paths]
        assert np.array_equal(never_moved(paths, 0.4), never_moved(as_list, 0.4))
        assert parallax_spread(paths) == parallax_spread(as_list)
    assert never_moved(still, 0.4).all() and not never_moved(moving, 0.4).any()
    empty = np.zeros((0, 5, 2))
    assert never_moved(empty, 0.4).shape == (0,)
    assert parallax_spread(empty) == 0.0
