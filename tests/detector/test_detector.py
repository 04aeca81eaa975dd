"""The whole detector on short generated clips and on the real dashcam clip."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from tests.framegen import clip, quantize, texture
from zsd_replay.config import (
    PROFILES,
    DetectorConfig,
    RoiConfig,
    RoiProfile,
    RoiRule,
    load_profile,
)
from zsd_replay.detector import MotionState, UnknownReason, VehicleSignals, ZeroSpeedDetector
from zsd_replay.results import summarize
from zsd_replay.sources.video import VideoSource
from zsd_replay.synth import ClipSpec, generate_clip

DASHCAM = Path(__file__).parents[1] / "data" / "dashcam_highway_1280x720.mp4"
WINDOW = 5


def run(frames, profile="paper", config=None, signals=None, overlay=False):
    det = ZeroSpeedDetector(config or load_profile(profile), overlay=overlay)
    return [
        det.process(f, i * 40_000_000, signals(i) if signals else None)
        for i, f in enumerate(frames)
    ]


def states_after_warmup(results):
    return {r.state for r in results[WINDOW - 1 :]}


@pytest.mark.parametrize("profile", PROFILES)
def test_still_texture_with_noise_is_static(profile):
    results = run(clip(lambda i: (0.0, 0.0), noise=1.5), profile)
    assert states_after_warmup(results) == {MotionState.STATIC}
    assert all(r.full_tracks >= 100 for r in results[WINDOW - 1 :])


@pytest.mark.parametrize("profile", PROFILES)
def test_coherent_motion_of_3px_per_frame_is_moving(profile):
    results = run(clip(lambda i: (3.0 * i, 0.0)), profile)
    assert states_after_warmup(results) == {MotionState.MOVING}
    for r in results[WINDOW - 1 :]:
        assert r.mean_displacement_px == pytest.approx(3.0 * (WINDOW - 1), abs=0.3)


@pytest.mark.parametrize("profile", PROFILES)
def test_a_large_object_crossing_a_still_background_is_not_moving(profile):
    car = texture(130, 160, seed=42)

    def paint(i, img):
        x = 10 + 12 * i  # 12 px per frame; 160 px, a third of the ROI wide
        w = min(160, img.shape[1] - x)
        img[120:250, x : x + w] = car[:, :w]

    results = run(clip(lambda i: (0.0, 0.0), overlay=paint, frames=16), profile)
    after = states_after_warmup(results)
    assert MotionState.MOVING not in after
    assert MotionState.STATIC in after


@pytest.mark.parametrize(
    ("value", "reason"),
    [(0, UnknownReason.BLACK), (128, UnknownReason.BAD_FRAME), (255, UnknownReason.SATURATED)],
)
def test_a_black_or_blank_clip_is_unknown(value, reason):
    frames = [np.full((288, 352, 3), value, np.uint8) for _ in range(10)]
    results = run(frames)
    assert {r.state for r in results} == {MotionState.UNKNOWN}
    assert {r.reason for r in results} == {reason}
    assert not any(r.valid for r in results)


def test_unknown_while_the_window_fills():
    results = run(clip(lambda i: (0.0, 0.0), frames=8))
    assert [r.reason for r in results[: WINDOW - 1]] == [UnknownReason.WARMUP] * (WINDOW - 1)
    assert results[WINDOW - 1].state is MotionState.STATIC
    assert [r.frame for r in results] == list(range(8))


def test_too_few_tracks_is_unknown():
    cfg = load_profile("paper")
    cfg = dataclasses.replace(cfg, decision=dataclasses.replace(cfg.decision, min_tracks=10_000))
    results = run(clip(lambda i: (0.0, 0.0), frames=7), config=cfg)
    assert results[-1].reason is UnknownReason.FEW_TRACKS


@pytest.mark.parametrize("profile", PROFILES)
def test_real_dashcam_clip_is_moving_after_the_window_fills(profile):
    cfg = load_profile(profile)
    video = VideoSource(str(DASHCAM))
    det = ZeroSpeedDetector(cfg)
    results = [det.process(f.image, f.log_time) for f in video.frames()]
    assert len(results) == 38
    after = [r.state for r in results[WINDOW - 1 :]]
    assert after.count(MotionState.MOVING) >= 0.9 * len(after)
    assert MotionState.STATIC not in after and MotionState.VIBRATION not in after
    assert results[-1].roi_px.as_list() == [192, 36, 1101, 648]


def test_dynamic_roi_switch_is_visible_in_the_result():
    base = load_profile("paper")
    roi = RoiConfig(
        default_profile="default",
        profiles={"default": RoiProfile(), "low_speed": RoiProfile(top=0.3, bottom=0.9)},
        rules=(RoiRule(profile="low_speed", speed_max_kmh=5.0),),
    )
    cfg = dataclasses.replace(base, roi=roi)
    speeds = [20.0, 20.0, 20.0, 3.0, 3.0, 3.0]
    results = run(
        clip(lambda i: (0.0, 0.0), frames=6),
        config=cfg,
        signals=lambda i: VehicleSignals(speed_kmh=speeds[i]),
    )
    assert [r.roi_profile for r in results] == ["default"] * 3 + ["low_speed"] * 3
    assert [r.roi_switched for r in results] == [False, False, False, True, False, False]
    assert results[3].roi_px.y0 == round(0.3 * 288)


def test_results_are_identical_with_one_or_many_opencv_threads():
    frames = list(clip(lambda i: (1.3 * i, 0.4 * i), frames=9))
    before = cv2.getNumThreads()
    try:
        cv2.setNumThreads(1)
        one = summarize(run(frames, "default"))
        cv2.setNumThreads(4)
        many = summarize(run(frames, "default"))
    finally:
        cv2.setNumThreads(before)
    assert one.digest == many.digest
    assert one.frames == 9


def test_overlay_carries_keypoints_inliers_and_tracks():
    results = run(clip(lambda i: (1.0 * i, 0.0), frames=6), overlay=True)
    last = results[-1]
    assert last.overlay is not None
    assert last.overlay.keypoints.shape == (last.keypoints, 2)
    assert last.overlay.inlier.sum() == last.inliers
    assert len(last.overlay.track_points) == len(last.overlay.track_ids) > 0
    assert max(len(p) for p in last.overlay.track_points) == WINDOW


def test_default_config_object_runs_without_a_file():
    results = run(clip(lambda i: (0.0, 0.0), frames=6), config=DetectorConfig())
    assert results[-1].state is MotionState.STATIC


def _cab_shake(i: int) -> tuple[float, float]:
    """A rigid cab shake: 12 Hz and 15 Hz at 25 fps, under a pixel."""
    return (0.6 * np.sin(2 * np.pi * 12 * i / 25), 0.4 * np.cos(2 * np.pi * 15 * i / 25))


def test_rigid_cab_shake_is_vibration_for_default_but_static_for_the_paper():
    """Every feature moves together: the paper's spread cannot see it, our shake measure can."""
    frames = list(clip(_cab_shake, frames=14))
    paper = run(frames, "paper")
    default = run(frames, "default")
    assert states_after_warmup(paper) == {MotionState.STATIC}
    assert states_after_warmup(default) == {MotionState.VIBRATION}
    assert min(r.shake_px for r in default[WINDOW:]) > 0.2
    assert max(r.sigma_px for r in paper[WINDOW:]) < 0.23


def test_thresholds_follow_the_frame_rate_in_default():
    """The same speed filmed at 50 fps moves half as far per window: still moving."""
    cfg = load_profile("default")
    # 0.175 px per frame at 50 fps = 0.35 px per frame at 25 fps; at 352 px wide the
    # threshold is 2.05 / 2 = 1.025 px per 25-fps window, 0.51 px per 50-fps window
    frames = list(clip(lambda i: (0.175 * i, 0.0), frames=12))
    det = ZeroSpeedDetector(cfg)
    at50 = [det.process(f, i * 20_000_000) for i, f in enumerate(frames)]
    assert states_after_warmup(at50) == {MotionState.MOVING}
    off = dataclasses.replace(cfg, decision=dataclasses.replace(cfg.decision, reference_fps=0.0))
    det = ZeroSpeedDetector(off)
    unscaled = [det.process(f, i * 20_000_000) for i, f in enumerate(frames)]
    assert MotionState.MOVING not in states_after_warmup(unscaled)


def test_pulling_away_is_moving_on_the_first_frame_that_moves_for_default():
    """Standing 9 frames, then 0.4 px per frame: the window's mean is 0.4 px on the first
    moving frame and 0.8 px on the second, below its threshold (1.025 px at 352 px wide);
    the onset rule (0.13 px per interval, 0.13 px past the envelope) says moving at once;
    without it, not moving."""
    start = 9
    frames = list(clip(lambda i: (0.4 * max(0, i - start + 1), 0.0), frames=13))
    cfg = load_profile("default")
    default = run(frames, config=cfg)
    assert [r.state for r in default[WINDOW - 1 : start]] == [MotionState.STATIC] * (
        start - WINDOW + 1
    )
    assert {r.state for r in default[start:]} == {MotionState.MOVING}
    assert default[start].mean_displacement_px < 1.025 / 2
    assert default[start].last_motion_px == pytest.approx(0.4, abs=0.05)
    assert default[start].onset_excess_px == pytest.approx(0.4, abs=0.05)
    off = dataclasses.replace(cfg, decision=dataclasses.replace(cfg.decision, onset_history=0))
    without = run(frames, config=off)
    assert MotionState.MOVING not in {r.state for r in without[start : start + 2]}
    assert run(frames, "paper")[start].state is not MotionState.MOVING


@pytest.mark.parametrize(
    ("motion", "steady", "expected"),
    [
        (lambda i: (3.0 * i, 0.0), True, MotionState.MOVING),
        (lambda i: (3.0 * i, 0.0), False, MotionState.UNKNOWN),
        (lambda i: (0.0, 0.0), True, MotionState.UNKNOWN),
        (_cab_shake, True, MotionState.UNKNOWN),
    ],
)
def test_steady_global_motion_is_moving_without_full_trajectories(motion, steady, expected):
    """No window has the 100,000 full trajectories asked for: only a steady one-way motion
    of the whole image (3 px per frame) may still be called, and only moving."""
    cfg = load_profile("default")
    few = dataclasses.replace(
        cfg,
        decision=dataclasses.replace(
            cfg.decision, min_tracks=100_000, steady_without_tracks=steady
        ),
    )
    results = run(clip(motion, frames=10), config=few)
    assert states_after_warmup(results) == {expected}
    if expected is MotionState.MOVING:
        assert min(r.window_motion_px for r in results[WINDOW - 1 :]) > 11.0
    else:
        assert {r.reason for r in results[WINDOW - 1 :]} == {UnknownReason.FEW_TRACKS}


def _strong_shake(i: int) -> tuple[float, float]:
    """A rigid cab shake at the top of the range: 0.8 px at 352 px wide (1.6 px at 704)."""
    return (0.8 * np.sin(2 * np.pi * 10 * i / 25), 0.25 * np.cos(2 * np.pi * 13 * i / 25))


RETURN_HISTORY = 16  # default.toml: frames of position the return rule looks back over


def test_a_strong_shake_that_keeps_coming_back_is_vibration_not_moving_for_default():
    """The window's ends lie up to 1.4 px apart, over the mean threshold (1.025 px at 352
    px wide): without the return rule, moving every few frames; with it, once the
    position history is full, vibration throughout."""
    frames = list(clip(_strong_shake, frames=40))
    cfg = load_profile("default")
    default = run(frames, config=cfg)
    full = default[RETURN_HISTORY:]
    assert {r.state for r in full} == {MotionState.VIBRATION}
    assert any(r.returned and r.mean_displacement_px > 1.025 for r in full)
    off = dataclasses.replace(cfg, decision=dataclasses.replace(cfg.decision, return_history=0))
    without = run(frames, config=off)
    assert MotionState.MOVING in {r.state for r in without[RETURN_HISTORY:]}
    assert not any(r.returned for r in without)


def _zoom_under_shake(frames: int, zoom: float, shake: float, size=(352, 288)):
    """A forward view: the image grows ``zoom`` a frame about its centre (the truck heads
    there) while a pitch shake moves it ``shake`` px up and down, frame by frame."""
    w, h = size
    m = 200
    tex = texture(h + 2 * m, w + 2 * m, seed=0)
    rng = np.random.default_rng(1)
    cx, cy = w / 2 + m, h / 2 + m
    for i in range(frames):
        s = (1.0 + zoom) ** i
        dy = shake if i % 2 else -shake
        warp = np.array([[s, 0, (1 - s) * cx - m], [0, s, (1 - s) * cy - m + dy]], np.float32)
        yield quantize(cv2.warpAffine(tex, warp, (w, h), flags=cv2.INTER_CUBIC), rng, 1.0)


def test_a_forward_view_under_a_shake_is_no_shake_come_back():
    """The image's translation swings back and forth, but the trajectories spread out from
    the centre 3.4 px over the window, beyond anything the image's own path spans: they
    did not follow the shake, and the return rule must not take the window for one (it did
    on 11 of 26 frames). Moving throughout, with the parallax rule off too."""
    frames = list(_zoom_under_shake(30, 0.01, 1.5))
    cfg = load_profile("default")
    results = run(frames, config=cfg)
    assert not any(r.returned for r in results)
    flat = dataclasses.replace(cfg, decision=dataclasses.replace(cfg.decision, parallax_px=0.0))
    assert states_after_warmup(run(frames, config=flat)) == {MotionState.MOVING}
    # the same shake without the zoom: vibration, as before
    still = list(_zoom_under_shake(30, 0.0, 1.5))
    assert states_after_warmup(run(still, config=cfg)) == {MotionState.VIBRATION}


@pytest.mark.parametrize("drift", [0.3, 0.4])
def test_the_return_rule_leaves_a_truck_creeping_under_that_shake_alone(drift):
    """0.3 and 0.4 px per frame at 352 px wide (0.6 and 0.8 px at 704, 0.22 and 0.3 km/h
    on the benchmark's camera) under the same shake: the image is 2.4 px or more past
    where it was 8 frames ago, and the rule changes no state."""
    frames = list(clip(lambda i: (_strong_shake(i)[0] + drift * i, _strong_shake(i)[1]), frames=40))
    cfg = load_profile("default")
    default = run(frames, config=cfg)
    assert not any(r.returned for r in default)
    assert MotionState.MOVING in {r.state for r in default[RETURN_HISTORY:]}
    off = dataclasses.replace(cfg, decision=dataclasses.replace(cfg.decision, return_history=0))
    assert [r.state for r in run(frames, config=off)] == [r.state for r in default]


def test_a_truck_pulling_away_from_the_first_frame_is_moving_once_the_window_fills():
    """0.04 i^2 px: the window's ends are 0.64 px apart at frame 4, under the mean
    threshold (1.025 px at 352 px wide), and the 8-frame history is not yet full; the
    window's motions all go one way, so the onset rule already runs and says moving. A
    shake at the start (the test above) reverses and waits for the full history."""
    frames = list(clip(lambda i: (0.04 * i * i, 0.0), frames=8))
    default = run(frames, "default")
    assert default[WINDOW - 1].mean_displacement_px < 1.025
    assert [r.state for r in default[WINDOW - 1 :]] == [MotionState.MOVING] * 4
    assert MotionState.MOVING not in {r.state for r in run(frames, "paper")[WINDOW - 1 : 6]}


def _jpeg(frames, quality):
    for f in frames:
        ok, buf = cv2.imencode(".jpg", f, [cv2.IMWRITE_JPEG_QUALITY, quality])
        assert ok
        yield cv2.imdecode(buf, cv2.IMREAD_GRAYSCALE)


def test_features_stuck_to_a_heavily_compressed_image_leave_a_pull_away_its_motion():
    """JPEG at quality 20 stamps its 8 x 8 block pattern on every frame: SIFT finds
    features on it that stay put while the texture creeps away at 0.3 px per frame (0.6
    px at 704 wide), and RANSAC keeps them, as they fit within its threshold. Leaving the
    ones that moved less than stuck_px (0.1 px at 352 wide) out of the global motion
    brings it near the truth and keeps the onset rule itself (its hold off here) saying
    moving on the second moving frame; with every inlier, the median is a third of the
    truth and the state drops. On SIFT's path: Lucas-Kanade, tracking each point's own
    patch, is not held back by the block pattern, with or without the rule."""
    start = 9
    frames = list(_jpeg(clip(lambda i: (0.3 * max(0, i - start + 1), 0.0), frames=14), 20))
    profile = load_profile("default")
    cfg = dataclasses.replace(
        profile,
        decision=dataclasses.replace(profile.decision, onset_hold=0),
        flow=dataclasses.replace(profile.flow, method="sift"),
    )
    default = run(frames, config=cfg)
    off = dataclasses.replace(cfg, decision=dataclasses.replace(cfg.decision, stuck_px=0.0))
    without = run(frames, config=off)
    assert [r.state for r in default[WINDOW - 1 : start]] == [MotionState.STATIC] * (
        start - WINDOW + 1
    )
    assert [r.state for r in default[start : start + 2]] == [MotionState.MOVING] * 2
    assert without[start + 1].state is not MotionState.MOVING
    measured = np.mean([r.last_motion_px for r in default[start : start + 3]])
    dragged = np.mean([r.last_motion_px for r in without[start : start + 3]])
    assert measured > 0.18
    assert dragged < 0.13


def _launch(after):
    """Standing for 9 frames, 0.5 px on frame 9, then ``after(i)`` px from frame 10 on."""
    return lambda i: (0.0 if i < 9 else 0.5 if i == 9 else after(i), 0.0)


ONSET_HOLD = 4  # default.toml


def test_a_launch_the_onset_rule_saw_holds_while_the_image_stays_past_its_envelope():
    """0.5 px on frame 9 sets the onset rule off (bar 0.13 px at 352 px wide). A truck that
    pauses after it (0.45 px on frame 10) is still moving, held; without the hold it reads
    standing. A swing straight back (0 px on frame 10, a shake) ends the hold at once, and
    a truck that stops dead is held for at most onset_hold frames."""
    cfg = load_profile("default")
    off = dataclasses.replace(cfg, decision=dataclasses.replace(cfg.decision, onset_hold=0))
    pause = list(clip(_launch(lambda i: 0.45 if i == 10 else 0.45 * (i - 9)), frames=13))
    held = run(pause, config=cfg)
    assert [r.state for r in held[WINDOW - 1 : 9]] == [MotionState.STATIC] * (9 - WINDOW + 1)
    assert held[9].state is MotionState.MOVING and not held[9].onset_held
    assert held[10].state is MotionState.MOVING and held[10].onset_held
    assert run(pause, config=off)[10].state is not MotionState.MOVING
    swing = run(list(clip(_launch(lambda i: 0.0), frames=13)), config=cfg)
    assert swing[10].state is not MotionState.MOVING
    assert not any(r.onset_held for r in swing)
    dead = run(list(clip(_launch(lambda i: 0.5), frames=17)), config=cfg)
    assert [r.onset_held for r in dead[10:15]] == [True] * ONSET_HOLD + [False]
    assert dead[15].state is MotionState.STATIC


def test_a_creep_under_heavy_jpeg_stays_moving_on_its_steady_global_motion():
    """The benchmark's creep (seed 3) under quality-20 JPEG, 0.37-0.55 km/h: few
    trajectories last the window and their mean falls under the threshold now and then,
    so the mean rule alone calls those frames vibration while the image keeps moving
    steadily one way. With the steady rule they are moving, and it turns nothing else.
    That is SIFT's path, with the trajectory rules that came after it as they were
    (min_tracks 4, every trajectory, no spread bound); Lucas-Kanade's trajectories last
    the window and read no frame standing on their own."""
    spec = ClipSpec("creep", 3, 4.0, (704, 576), 25.0, ("jpeg",))
    frames = [f.image for f in generate_clip(spec).frames(20, 60)]
    lk = load_profile("default")
    off_lk = dataclasses.replace(lk, decision=dataclasses.replace(lk.decision, steady_moving=False))
    assert not any(r.state.standing for r in run(frames, config=off_lk)[WINDOW - 1 :])
    cfg = dataclasses.replace(
        lk,
        flow=dataclasses.replace(lk.flow, method="sift"),
        decision=dataclasses.replace(
            lk.decision, min_tracks=4, stuck_tracks=False, spread_max_px=0.0, parallax_px=0.0
        ),
    )
    off = dataclasses.replace(cfg, decision=dataclasses.replace(cfg.decision, steady_moving=False))
    with_rule = [r.state for r in run(frames, config=cfg)][WINDOW - 1 :]
    without = [r.state for r in run(frames, config=off)][WINDOW - 1 :]
    turned = [a for a, b in zip(with_rule, without, strict=True) if a != b]
    assert len(turned) >= 2
    assert {(a, b) for a, b in zip(with_rule, without, strict=True) if a != b} == {
        (MotionState.MOVING, MotionState.VIBRATION)
    }


def _mean_rule_only(cfg, **changes):
    """``cfg`` with the rules on the global motion off: the trajectories' mean decides."""
    d = dataclasses.replace(
        cfg.decision,
        steady_moving=False,
        steady_without_tracks=False,
        onset_history=0,
        onset_hold=0,
        return_history=0,
        **{"parallax_px": 0.0, **changes},
    )
    return dataclasses.replace(cfg, decision=d)


def test_features_stuck_to_the_image_do_not_outvote_a_moving_road_in_the_trajectories():
    """A textured patch burned into a third of the ROI (a hood, a visor, a DVR panel)
    stays put while the road moves 0.4 px a frame at 352 px wide (0.3 km/h on the
    benchmark's camera; 1.6 px over the window, over the 1.03 px the threshold scales
    to): RANSAC keeps the patch's features (within its 1 px), and with them the
    trajectories' mean is 0.9 px: vibration, unsafe. With the stuck ones left out it is
    moving."""
    patch = texture(130, 150, seed=7)

    def paint(i, img):
        img[40:170, 60:210] = patch  # 150 x 130 of the 249 x 245 ROI at 352 x 288

    frames = list(clip(lambda i: (0.4 * i, 0.0), frames=12, overlay=paint))
    cfg = load_profile("default")
    without = run(frames, config=_mean_rule_only(cfg, stuck_tracks=False))
    with_rule = run(frames, config=_mean_rule_only(cfg, stuck_tracks=True))
    assert all(r.state.standing for r in without[WINDOW - 1 :])
    assert {r.state for r in with_rule[WINDOW - 1 :]} == {MotionState.MOVING}
    assert all(
        a.full_tracks < b.full_tracks
        for a, b in zip(with_rule[WINDOW - 1 :], without[WINDOW - 1 :], strict=True)
    )


def test_stuck_tracks_leave_a_still_or_shaking_scene_alone():
    still = list(clip(lambda i: (0.0, 0.0), noise=1.5))
    shake = list(clip(lambda i: (0.4 * math.sin(2.1 * i), 0.3 * math.cos(1.7 * i))))
    cfg = load_profile("default")
    on = dataclasses.replace(cfg, decision=dataclasses.replace(cfg.decision, stuck_tracks=True))
    off = dataclasses.replace(cfg, decision=dataclasses.replace(cfg.decision, stuck_tracks=False))
    for frames in (still, shake):
        a, b = run(frames, config=on), run(frames, config=off)
        assert [r.state for r in a] == [r.state for r in b]
        assert all(r.state.standing for r in a[WINDOW - 1 :])


@pytest.mark.parametrize(("spread_state", "state"), [("moving", "moving"), ("unknown", "unknown")])
def test_a_spread_far_beyond_any_cab_shake_is_not_standing(spread_state, state):
    """A forward camera's divergent flow: the image zooms 0.2 % a frame, features near
    the edge move 0.35 px a frame out, those at the centre none. The trajectories' mean
    (0.7 px) stays under the 1.03 px the threshold scales to at 352 px wide and their
    spread is 0.55 px, which reads vibration. With the spread bound at 0.45 px here (the
    strongest cab shake of the benchmark spreads 0.42 px at most) it is not standing."""
    tex = texture(288 + 128, 352 + 128, seed=3)
    frames = []
    rng = np.random.default_rng(4)
    for i in range(12):
        z = 1.0 + 0.002 * i
        m = cv2.getRotationMatrix2D((176 + 64, 144 + 64), 0.0, z)
        m[:, 2] -= 64
        img = cv2.warpAffine(tex, m, (352, 288), flags=cv2.INTER_CUBIC)
        frames.append(np.clip(img + rng.normal(0, 1.0, img.shape), 0, 255).astype(np.uint8))
    cfg = _mean_rule_only(load_profile("default"), spread_max_px=0.45, spread_state=spread_state)
    off = _mean_rule_only(load_profile("default"), spread_max_px=0.0)
    plain = run(frames, config=off)[WINDOW - 1 :]
    assert all(r.state is MotionState.VIBRATION and r.sigma_px > 0.45 for r in plain)
    ruled = run(frames, config=cfg)[WINDOW - 1 :]
    for a, b in zip(plain, ruled, strict=True):
        if a.state.standing and a.sigma_px > 0.45:
            assert b.state.value == state
            assert b.reason is (UnknownReason.SPREAD if state == "unknown" else UnknownReason.NONE)
        else:
            assert b.state is a.state


@pytest.mark.parametrize("shape", [(490, 500), (1, 1), (3, 7), (720, 1280)])
def test_the_mean_grey_level_is_numpys_to_the_bit(shape: tuple[int, int]) -> None:
    from zsd_replay.detector.detector import _mean_level

    rng = np.random.default_rng(shape[0])
    frame = rng.integers(0, 256, (shape[0] + 10, shape[1] + 10), dtype=np.uint8)
    crop = frame[5 : 5 + shape[0], 3 : 3 + shape[1]]  # a view, as the detector's ROI is
    assert _mean_level(crop) == float(crop.mean())
    bright = np.full(shape, 255, np.uint8)
    assert _mean_level(bright) == float(bright.mean()) == 255.0
