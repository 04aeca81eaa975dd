"""The vehicle's mask (``RoiProfile.mask``): config, digest, detection and health."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tests.framegen import clip, texture
from zsd_replay.config import (
    RoiProfile,
    config_digest,
    config_from_table,
    config_to_toml,
    load_profile,
    parse_config,
    profile_path,
    read_toml,
)
from zsd_replay.detector import MotionState, ZeroSpeedDetector
from zsd_replay.detector.health import CameraHealth, changed_share
from zsd_replay.detector.result import Roi, UnknownReason
from zsd_replay.detector.roi import mask_pixels
from zsd_replay.errors import ConfigError

PERIOD = 40_000_000
# A patch fixed to the image over the left part of the 352 x 288 frame's ROI.
PATCH = (slice(60, 200), slice(60, 170))
PATCH_RECT = (60 / 352, 60 / 288, 170 / 352, 200 / 288)


def _masked(cfg, rects):
    profiles = {
        name: dataclasses.replace(p, mask=tuple(rects)) for name, p in cfg.roi.profiles.items()
    }
    return dataclasses.replace(cfg, roi=dataclasses.replace(cfg.roi, profiles=profiles))


def _run(frames, cfg, overlay=False):
    det = ZeroSpeedDetector(cfg, overlay=overlay)
    return [det.process(f, i * PERIOD) for i, f in enumerate(frames)]


def test_an_empty_mask_leaves_every_digest_and_the_attached_config_as_they_were():
    for name in ("default", "paper"):
        cfg = load_profile(name)
        assert all(p.mask == () for p in cfg.roi.profiles.values())
        assert "mask" not in config_to_toml(cfg)
        masked = _masked(cfg, [(0.0, 0.9, 1.0, 1.0)])
        assert config_digest(masked) != config_digest(cfg)
        # what a recording attaches reads back to the same mask
        assert parse_config(config_to_toml(masked)) == masked


def test_the_paper_s_digest_is_the_one_its_expected_outputs_were_made_with():
    # recordings/*.paper.expected.tsv were written before masks existed
    from pathlib import Path

    tsv = Path(__file__).parents[2] / "recordings" / "stop_and_go.paper.expected.tsv"
    header = next(line for line in tsv.read_text().splitlines() if "config_digest" in line)
    assert header.split(": ")[1] == config_digest(load_profile("paper"))


@pytest.mark.parametrize(
    ("mask", "words"),
    [
        ([[0.5, 0.1, 0.4, 0.2]], "left < right"),
        ([[0.1, 0.5, 0.4, 0.2]], "top < bottom"),
        ([[0.1, 0.1, 1.5, 0.2]], "must be in [0, 1]"),
        ([[0.1, 0.1, 0.2]], "array of 4 values"),
    ],
)
def test_a_bad_mask_rectangle_is_refused_naming_the_key(mask, words):
    table = read_toml(profile_path("default"))
    table["roi"]["profiles"]["default"]["mask"] = mask
    with pytest.raises(ConfigError, match=r"roi\.profiles\.default\.mask") as err:
        config_from_table(table)
    assert words in str(err.value)


def test_mask_pixels_cover_every_pixel_a_rectangle_touches():
    prof = RoiProfile(top=0.0, bottom=1.0, left=0.0, right=1.0, mask=((0.105, 0.5, 0.2, 1.0),))
    keep = mask_pixels(prof, 100, 10)
    assert keep is not None and keep.shape == (10, 100)
    assert (keep[5:, 10:20] == 0).all() and (keep[:5] == 255).all()
    assert (keep[:, :10] == 255).all() and (keep[:, 20:] == 255).all()
    assert mask_pixels(RoiProfile(), 100, 10) is None


def _patch_paint(patch):
    def paint(i, img):
        img[PATCH] = patch

    return paint


@pytest.mark.parametrize("profile", ["default", "paper"])
def test_no_feature_is_found_or_kept_on_the_mask(profile):
    patch = texture(140, 110, seed=7)
    frames = list(clip(lambda i: (0.6 * i, 0.0), frames=10, overlay=_patch_paint(patch)))
    cfg = load_profile(profile)
    plain = _run(frames, cfg, overlay=True)
    masked = _run(frames, _masked(cfg, [PATCH_RECT]), overlay=True)

    def on_patch(points):
        x, y = np.rint(points[:, 0]), np.rint(points[:, 1])  # the pixel a point lies in
        return (x >= 60) & (x < 170) & (y >= 60) & (y < 200)

    assert any(on_patch(r.overlay.keypoints).sum() > 10 for r in plain)
    assert all(not on_patch(r.overlay.keypoints).any() for r in masked)
    assert all(r.keypoints > 30 for r in masked[1:])


def test_a_masked_stuck_patch_no_longer_holds_a_creeping_road_standing():
    """The stuck-feature rule off (the paper's pipeline): a patch fixed to the image over
    a third of the ROI keeps the trajectories' mean under the threshold while the road
    creeps by; masked, the road alone decides, and it moves."""
    patch = texture(140, 110, seed=7)
    frames = list(clip(lambda i: (0.7 * i, 0.0), frames=14, overlay=_patch_paint(patch)))
    cfg = load_profile("paper")
    plain = _run(frames, cfg)
    masked = _run(frames, _masked(cfg, [PATCH_RECT]))
    assert any(r.state.standing for r in plain[5:])
    assert {r.state for r in masked[5:]} == {MotionState.MOVING}


def test_health_statistics_leave_the_mask_out():
    """A frozen capture with a DVR clock burned in: the clock's pixels change, the
    scene's do not. Over the whole ROI the change is above an exact repeat's 0; with the
    clock masked it is exactly 0, so a tolerance is no longer what catches the freeze."""
    rng = np.random.default_rng(3)
    scene = rng.integers(0, 255, (288, 352), dtype=np.uint8)
    a, b = scene.copy(), scene.copy()
    b[250:270, 20:120] = rng.integers(0, 255, (20, 100), dtype=np.uint8)  # the clock ticks
    roi = Roi(0, 0, 352, 288)
    prof = RoiProfile(top=0.0, bottom=1.0, left=0.0, right=1.0, mask=((0.0, 0.85, 0.4, 1.0),))
    keep = mask_pixels(prof, 352, 288)
    assert changed_share(a, b) > 0.0
    assert changed_share(a, b, keep) == 0.0
    health = CameraHealth()
    assert health.check(a, roi, 0, keep).reason is UnknownReason.NONE
    assert health.check(b, roi, PERIOD, keep).reason is UnknownReason.FROZEN


def test_a_black_scene_beside_a_bright_masked_hood_is_black():
    frame = np.full((288, 352), 10, np.uint8)
    frame[200:, :] = 200  # a sunlit hood, a fifth of the ROI
    roi = Roi(0, 0, 352, 288)
    prof = RoiProfile(top=0.0, bottom=1.0, left=0.0, right=1.0, mask=((0.0, 200 / 288, 1, 1),))
    assert CameraHealth().check(frame, roi, 0).reason is not UnknownReason.BLACK
    keep = mask_pixels(prof, 352, 288)
    assert CameraHealth().check(frame, roi, 0, keep).reason is UnknownReason.BLACK


def test_an_roi_masked_whole_is_unknown():
    frames = list(clip(lambda i: (0.0, 0.0), frames=6))
    results = _run(frames, _masked(load_profile("default"), [(0.0, 0.0, 1.0, 1.0)]))
    assert all(r.state is MotionState.UNKNOWN for r in results)
