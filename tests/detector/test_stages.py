"""Each detector stage on generated frames with known motion."""

from __future__ import annotations

import numpy as np
import pytest

from tests.factories import make_result
from tests.framegen import quantize, shifted, shifted_pair, texture
from zsd_replay.config import RoiConfig, RoiProfile, RoiRule, load_profile
from zsd_replay.detector.decision import (
    Decision,
    Evidence,
    Onset,
    came_back,
    classify,
    decide,
    explain,
    frame_thresholds,
)
from zsd_replay.detector.enhance import adaptive_clip, apply_clahe, grey_std, to_gray
from zsd_replay.detector.features import ThresholdAdapter, detect_sift
from zsd_replay.detector.matching import knn_ratio_match, match_frames
from zsd_replay.detector.result import MotionState, UnknownReason, VehicleSignals
from zsd_replay.detector.roi import roi_pixels, select_profile
from zsd_replay.detector.statistics import (
    displacement_stats,
    global_motion,
    onset_excess,
    path_extent,
    return_gap,
    reverses,
    shake_rms,
    steady_motion,
)
from zsd_replay.detector.tracks import TrackManager

SIZE = (352, 288)


@pytest.fixture(scope="module")
def tex() -> np.ndarray:
    return texture(SIZE[1] + 160, SIZE[0] + 160, seed=3)


def _pair(tex: np.ndarray, dx: float, dy: float, noise: float = 0.5):
    return shifted_pair(tex, dx, dy, SIZE, noise=noise)


# --- enhance ------------------------------------------------------------------------------


def test_to_gray_accepts_gray_bgr_bgra():
    bgr = np.zeros((4, 5, 3), np.uint8)
    bgr[..., 2] = 255  # red
    assert to_gray(bgr).shape == (4, 5)
    assert int(to_gray(bgr)[0, 0]) == 76  # ITU-R 601 weight of red
    assert to_gray(np.dstack([bgr, np.zeros((4, 5), np.uint8)])).shape == (4, 5)
    assert to_gray(np.full((4, 5), 9, np.uint8))[0, 0] == 9
    with pytest.raises(ValueError, match="shape"):
        to_gray(np.zeros((4, 5, 2), np.uint8))


def test_grey_std_is_numpys_standard_deviation_on_crops_of_any_shape(tex):
    rng = np.random.default_rng(5)
    img = quantize(tex, rng, 3.0)
    for y0, x0, y1, x1 in [(0, 0, 288, 352), (17, 33, 200, 301), (5, 5, 6, 9), (3, 3, 3, 9)]:
        crop = img[y0:y1, x0:x1]
        expected = float(crop.std()) if crop.size else 0.0
        assert grey_std(crop) == pytest.approx(expected, rel=1e-12, abs=1e-12)


def test_adaptive_clip_raises_for_flat_and_lowers_for_contrasty_images(tex):
    flat = (tex * 0.1 + 100).astype(np.uint8)
    contrasty = tex.astype(np.uint8)
    low = adaptive_clip(contrasty, base_clip=2.0, target_std=48.0, clip_min=1.0, clip_max=6.0)
    high = adaptive_clip(flat, base_clip=2.0, target_std=48.0, clip_min=1.0, clip_max=6.0)
    assert 1.0 <= low < high <= 6.0
    assert adaptive_clip(flat, base_clip=2.0, adaptive=False) == 2.0
    assert adaptive_clip(np.zeros((8, 8), np.uint8), clip_max=6.0) == 6.0


def test_clahe_spreads_a_low_contrast_histogram(tex):
    flat = (tex * 0.1 + 100).astype(np.uint8)
    assert apply_clahe(flat, clip=4.0).std() > 2 * flat.std()


# --- roi ----------------------------------------------------------------------------------


def test_paper_roi_on_704x576():
    roi = roi_pixels(RoiProfile(top=0.05, bottom=0.90, left=0.15, right=0.86), 704, 576)
    assert roi.as_list() == [106, 29, 605, 518]


def test_dynamic_roi_rules_pick_by_speed_band():
    cfg = RoiConfig(
        default_profile="wide",
        profiles={"wide": RoiProfile(), "near": RoiProfile(top=0.3)},
        rules=(RoiRule(profile="near", speed_min_kmh=0.0, speed_max_kmh=5.0),),
    )
    assert select_profile(cfg, None) == "wide"
    assert select_profile(cfg, VehicleSignals(speed_kmh=None)) == "wide"
    assert select_profile(cfg, VehicleSignals(speed_kmh=0.0)) == "near"
    assert select_profile(cfg, VehicleSignals(speed_kmh=4.99)) == "near"
    assert select_profile(cfg, VehicleSignals(speed_kmh=5.0)) == "wide"


# --- features -----------------------------------------------------------------------------


def test_sift_respects_the_feature_cap_and_offset(tex):
    img = tex[:288, :352].astype(np.uint8)
    f = detect_sift(img, max_features=200)
    g = detect_sift(img, max_features=200, offset=(10, 20))
    assert 0 < len(f) <= 201  # OpenCV keeps ties at the cut
    np.testing.assert_allclose(g.points - f.points, np.tile([10.0, 20.0], (len(f), 1)), atol=1e-4)
    assert f.descriptors.shape == (len(f), 128)


def test_sift_scale_maps_back_to_frame_pixels(tex):
    img = tex[:288, :352].astype(np.uint8)
    half = img[::2, ::2].copy()
    f = detect_sift(half, scale=0.5)
    assert f.points[:, 0].max() > 176  # beyond the half-size image: mapped back


def test_threshold_adapter_relaxes_on_few_features_and_restores_on_many():
    a = ThresholdAdapter(
        contrast_threshold=0.04,
        edge_threshold=15.0,
        max_features=1000,
        target_min=300,
        relax_factor=0.5,
        max_relax=2,
    )
    assert a.thresholds == (0.04, 15.0)
    a.update(100)
    assert a.thresholds == pytest.approx((0.02, 30.0))
    a.update(100)
    a.update(100)  # capped at max_relax
    assert a.level == 2
    a.update(500)  # inside the band: stays
    assert a.level == 2
    a.update(1000)
    assert a.level == 1
    off = ThresholdAdapter(enabled=False)
    off.update(0)
    assert off.level == 0


def test_relaxed_thresholds_find_more_features_on_a_flat_image(tex):
    flat = (tex[:288, :352] * 0.2 + 120).astype(np.uint8)
    strict = detect_sift(flat, contrast_threshold=0.04)
    relaxed = detect_sift(flat, contrast_threshold=0.04 * 0.7**3, edge_threshold=15.0 / 0.7**3)
    assert len(relaxed) > len(strict) + 20


# --- matching -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("dx", "dy", "tol"),
    [(0.0, 0.0, 0.03), (0.4, -0.3, 0.05), (5.0, 2.5, 0.05), (-12.0, 7.0, 0.08)],
)
def test_known_shift_is_recovered(tex, dx, dy, tol):
    a, b = _pair(tex, dx, dy)
    fa, fb = detect_sift(a), detect_sift(b)
    m = match_frames(fa.points, fa.descriptors, fb.points, fb.descriptors)
    assert m.valid and m.inliers > 100
    d = fb.points[m.cur_idx[m.inlier]] - fa.points[m.prev_idx[m.inlier]]
    np.testing.assert_allclose(np.median(d, axis=0), [dx, dy], atol=tol)


def test_ratio_matching_is_one_to_one(tex):
    a, b = _pair(tex, 1.0, 0.0)
    fa, fb = detect_sift(a), detect_sift(b)
    p, c = knn_ratio_match(fa.descriptors, fb.descriptors)
    assert len(np.unique(c)) == len(c)
    assert len(p) > 100


def test_ransac_keeps_the_background_and_rejects_a_moving_blob(tex):
    rng = np.random.default_rng(1)
    blob_tex = texture(120, 120, seed=99)
    frames = []
    for bx in (60.0, 72.0):  # blob moves 12 px right, background still
        img = shifted(tex, 0.0, 0.0, SIZE, 80).copy()
        x = int(bx)
        img[100:180, x : x + 80] = blob_tex[:80, :80]
        frames.append(quantize(img, rng, 0.5))
    fa, fb = detect_sift(frames[0]), detect_sift(frames[1])
    m = match_frames(fa.points, fa.descriptors, fb.points, fb.descriptors)
    pts = fb.points[m.cur_idx]
    in_blob = (pts[:, 0] > 76) & (pts[:, 0] < 148) & (pts[:, 1] > 104) & (pts[:, 1] < 176)
    assert in_blob.sum() >= 10  # the blob's features did match across frames...
    assert m.inlier[in_blob].sum() <= 1  # ...and RANSAC threw them out
    assert m.inlier[~in_blob].mean() > 0.9


# --- tracks -------------------------------------------------------------------------------


def _pts(*xy):
    return np.array(xy, np.float32).reshape(-1, 2)


def _idx(*i):
    return np.array(i, np.int32)


def test_tracks_are_created_extended_and_fill_the_window():
    tm = TrackManager(window=3, max_missed=2, gate_px=1.0)
    tm.update(_pts(0, 0, 10, 10), _pts(1, 0, 11, 10), _idx(0, 1), _idx(0, 1))
    assert [t.id for t in tm.tracks] == [0, 1]
    assert not tm.full_window()
    tm.update(_pts(1, 0, 11, 10), _pts(2, 0, 12, 10), _idx(0, 1), _idx(0, 1))
    assert len(tm.full_window()) == 2
    np.testing.assert_allclose(tm.displacements(), [[2, 0], [2, 0]])
    tm.update(_pts(2, 0, 12, 10), _pts(3, 0, 13, 10), _idx(0, 1), _idx(0, 1))
    np.testing.assert_allclose(tm.displacements(), [[2, 0], [2, 0]])  # oldest dropped


def test_a_track_is_dropped_after_two_missed_frames():
    tm = TrackManager(window=5, max_missed=2, gate_px=1.0)
    tm.update(_pts(0, 0), _pts(0, 0), _idx(0), _idx(0))
    tm.miss_all()
    assert len(tm.tracks) == 1 and tm.tracks[0].missed == 1
    tm.miss_all()
    assert tm.tracks == []


def test_a_track_missed_once_is_picked_up_within_the_gate():
    tm = TrackManager(window=5, max_missed=2, gate_px=1.0)
    tm.update(_pts(5, 5), _pts(5, 5), _idx(0), _idx(0))
    tm.miss_all()
    tm.update(_pts(5.6, 5.0), _pts(5.6, 5.0), _idx(0), _idx(0))  # 0.6 px from its end
    assert [t.id for t in tm.tracks] == [0]
    assert tm.tracks[0].missed == 0 and len(tm.tracks[0].points) == 3


def test_a_match_outside_the_gate_starts_a_new_track():
    tm = TrackManager(window=5, max_missed=2, gate_px=1.0)
    tm.update(_pts(5, 5), _pts(5, 5), _idx(0), _idx(0))
    tm.miss_all()
    tm.update(_pts(6.5, 5.0), _pts(6.5, 5.0), _idx(0), _idx(0))  # 1.5 px away
    # track 0 missed its second frame and is gone; the match started track 1
    assert [t.id for t in tm.tracks] == [1]
    assert len(tm.tracks[0].points) == 2


def test_predict_missed_carries_the_end_point_by_the_last_motion():
    shift = np.array([[1, 0, 3.0], [0, 1, 0], [0, 0, 1]], np.float64)
    plain = TrackManager(gate_px=1.0)
    pred = TrackManager(gate_px=1.0, predict_missed=True)
    for tm in (plain, pred):
        tm.update(_pts(0, 0), _pts(0, 0), _idx(0), _idx(0), shift)
        tm.miss_all()
        tm._last_model = shift  # the motion seen between the frames around the miss
        tm.update(_pts(3, 0), _pts(6, 0), _idx(0), _idx(0), shift)
    assert [t.id for t in pred.tracks] == [0] and len(pred.tracks[0].points) == 3
    assert [t.id for t in plain.tracks] == [1]  # the end point 3 px away is outside the gate


# --- statistics and decision --------------------------------------------------------------


def test_paper_statistics_are_mean_length_and_population_sigma():
    disp = np.array([[3.0, 4.0], [0.0, 0.0], [6.0, 8.0]])
    s = displacement_stats(disp)
    assert s.n == 3
    assert s.mean_displacement == pytest.approx(5.0)
    assert s.sigma_x == pytest.approx(np.std([3, 0, 6]))
    assert s.sigma_y == pytest.approx(np.std([4, 0, 8]))
    assert s.sigma == pytest.approx(max(s.sigma_x, s.sigma_y))
    norm = displacement_stats(disp, combine="norm")
    assert norm.sigma == pytest.approx(np.hypot(s.sigma_x, s.sigma_y))


def test_robust_statistics_ignore_a_few_outlying_tracks():
    rng = np.random.default_rng(0)
    disp = rng.normal(0.0, 0.05, (100, 2))
    disp[:5] = [8.0, 0.0]  # a pedestrian's tracks
    paper = displacement_stats(disp)
    robust = displacement_stats(disp, method="robust")
    assert paper.sigma > 1.0
    assert robust.sigma < 0.1
    assert robust.mean_displacement < 0.15


def _inliers(rng, stuck: int, moving: int, move=(-0.5, 0.0), spread=0.15):
    """Displacements of ``stuck`` features that stay put and ``moving`` ones that follow
    ``move`` with a spread (perspective, localisation), as (prev, cur) point arrays."""
    prev = rng.uniform(0.0, 300.0, (stuck + moving, 2))
    d = np.concatenate(
        [rng.normal(0.0, 0.02, (stuck, 2)), np.array(move) + rng.normal(0.0, spread, (moving, 2))]
    )
    return prev, prev + d


def test_global_motion_leaves_out_features_stuck_to_the_image_unless_most_are():
    rng = np.random.default_rng(11)
    # 45 % stuck: the median of all is dragged a third of the way to 0; without them, the
    # road's motion.
    prev, cur = _inliers(rng, 45, 55)
    dx_all, _ = global_motion(prev, cur)
    dx, dy = global_motion(prev, cur, 0.2)
    assert dx_all > -0.4
    assert (dx, dy) == (pytest.approx(-0.5, abs=0.05), pytest.approx(0.0, abs=0.05))
    # Most inliers still: the image is still, whatever a minority does.
    prev, cur = _inliers(rng, 60, 40)
    assert np.hypot(*global_motion(prev, cur, 0.2)) < 0.05
    # Noise alone (night): leaving out the smallest motions does not make a motion.
    prev, cur = _inliers(rng, 0, 400, move=(0.0, 0.0), spread=0.3)
    assert np.hypot(*global_motion(prev, cur, 0.2)) < 0.06
    # Everything moving together (a shake, a drive): the same as the median of all.
    prev, cur = _inliers(rng, 0, 200, move=(0.6, 0.3), spread=0.05)
    assert global_motion(prev, cur, 0.2) == global_motion(prev, cur)
    assert global_motion(prev[:0], cur[:0], 0.2) == (0.0, 0.0)


def test_standing_is_static_or_vibration_only():
    assert [s for s in MotionState if s.standing] == [MotionState.STATIC, MotionState.VIBRATION]


def test_shake_rms_sees_oscillation_not_steady_motion():
    assert shake_rms([(3.0, 0.0)] * 4) == pytest.approx(0.0)
    assert shake_rms([(0.5, 0.0), (-0.5, 0.0), (0.5, 0.0), (-0.5, 0.0)]) == pytest.approx(0.5)
    assert shake_rms([(1.0, 0.0)]) == 0.0


@pytest.mark.parametrize(
    ("mean", "sigma", "expected"),
    [
        (2.05, 0.23, MotionState.STATIC),  # both on the boundary: <= goes to the lower class
        (2.05, 0.2301, MotionState.VIBRATION),
        (2.0501, 0.0, MotionState.MOVING),
        (2.0501, 5.0, MotionState.MOVING),  # moving wins whatever the spread
        (0.0, 0.0, MotionState.STATIC),
        (0.0, 0.23, MotionState.STATIC),
        (1.0, 0.24, MotionState.VIBRATION),
    ],
)
def test_decision_matrix_on_its_boundaries(mean, sigma, expected):
    assert classify(mean, sigma, mean_threshold=2.05, sigma_threshold=0.23) is expected


def test_shake_term_makes_vibration_only_when_enabled():
    assert classify(0.1, 0.05, shake=0.5, shake_threshold=0.0) is MotionState.STATIC
    assert classify(0.1, 0.05, shake=0.5, shake_threshold=0.3) is MotionState.VIBRATION
    assert classify(0.1, 0.05, shake=0.3, shake_threshold=0.3) is MotionState.STATIC


def _positions(motions):
    return [tuple(p) for p in np.cumsum([(0.0, 0.0), *motions], axis=0)]


def test_onset_excess_is_how_far_the_latest_motion_leaves_the_envelope():
    assert onset_excess([]) == (0.0, 0.0, 0.0)
    assert onset_excess([(1.0, 1.0)]) == (0.0, 0.0, 0.0)
    assert onset_excess([(1.0, 1.0), (1.0, 1.0)]) == (0.0, 0.0, 0.0)  # no motion at all
    # standing, then 1 px: the whole motion is past the envelope
    last, excess, envelope = onset_excess(
        _positions([(0.01, 0.0), (-0.01, 0.0), (0.0, 0.0), (1.0, 0.0)])
    )
    assert (last, excess, envelope) == pytest.approx((1.0, 0.99, 0.01))
    # a shake of +-0.5 px: swinging back across the envelope it drew leaves nothing past it
    shake = [(0.5, 0.0), (-1.0, 0.0), (1.0, 0.0), (-1.0, 0.0), (1.0, 0.0)]
    assert onset_excess(_positions(shake)) == pytest.approx((1.0, 0.0, 1.0))
    # pulling away out of that shake: 1.2 px from its far side is 1.2 px past the envelope,
    # from its near side 0.2 px
    assert onset_excess(_positions([*shake, (1.2, 0.0)]))[1] == pytest.approx(1.2)
    assert onset_excess(_positions([*shake[:-1], (1.2, 0.0)]))[1] == pytest.approx(0.2)
    # measured along the latest motion
    _, excess, envelope = onset_excess(_positions([(0.0, 0.3), (0.0, -0.3), (0.8, 0.0)]))
    assert (excess, envelope) == pytest.approx((0.8, 0.0))


@pytest.mark.parametrize(
    ("onset", "excess_threshold", "expected"),
    [
        ((1.0, 1.0, 0.0), 0.0, MotionState.STATIC),  # rule off: the paper's matrix
        ((1.0, 1.0, 0.0), 0.25, MotionState.MOVING),  # pulling away
        ((1.0, 0.25, 0.0), 0.25, MotionState.STATIC),  # on the margin: not past it
        ((1.0, 0.26, 0.0), 0.25, MotionState.MOVING),
        ((0.5, 0.5, 0.0), 0.25, MotionState.STATIC),  # on the per-interval threshold
        ((0.51, 0.5, 0.0), 0.25, MotionState.MOVING),
        ((1.0, 0.5, 1.0), 0.25, MotionState.MOVING),  # out of a 1 px shake by half of it
        ((1.0, 0.4, 1.0), 0.25, MotionState.STATIC),  # a shake growing by 40 %
    ],
)
def test_onset_rule_on_its_boundaries(onset, excess_threshold, expected):
    got = classify(
        0.5,
        0.05,
        mean_threshold=2.05,
        onset=onset,
        onset_threshold=0.5,
        onset_excess=excess_threshold,
        onset_envelope_share=0.4,
    )
    assert got is expected


def test_return_gap_is_how_far_past_its_older_positions_the_image_now_lies():
    shake = [(1.5, 0.0), (-1.5, 0.0)] * 6  # +-0.75 px about a fixed point
    # too short a history, or no net motion: nothing to say
    assert return_gap(_positions(shake[:3]), shake[:3], 8) == 0.0
    assert return_gap(_positions(shake), shake[-4:], 8) == 0.0  # sums to 0
    assert not reverses(shake[-4:])
    # a shake whose window ends 1.3 px apart, yet 0.2 px short of where it has swung before
    swing = [*shake, (0.8, 0.0), (0.8, 0.0), (-0.6, 0.0), (0.3, 0.0)]
    assert return_gap(_positions(swing), swing[-4:], 8) == pytest.approx(-0.2)
    assert reverses(swing[-4:])
    # a steady 0.8 px per frame is 8 x 0.8 px past where it was 8 frames ago: no reversal
    steady = [(0.8, 0.0)] * 16
    assert return_gap(_positions(steady), steady[-4:], 8) == pytest.approx(6.4)
    assert not reverses(steady[-4:])
    # the same motion under that shake: still 7 px past
    both = [(0.8 + dx, dy) for dx, dy in swing]
    assert return_gap(_positions(both), both[-4:], 8) == pytest.approx(7.0)
    # measured along the window's net motion: sideways travel before it does not count
    turn = [(0.0, 0.8)] * 12 + [(1.0, 0.0), (-0.5, 0.0), (1.0, 0.0), (-0.5, 0.0)]
    assert return_gap(_positions(turn), turn[-4:], 8) == pytest.approx(1.0)
    assert reverses(turn[-4:])


@pytest.mark.parametrize(
    ("mean", "returned", "onset", "expected"),
    [
        (3.0, False, (0.0, 0.0, 0.0), MotionState.MOVING),
        (3.0, True, (0.0, 0.0, 0.0), MotionState.VIBRATION),  # a shake come back
        (3.0, True, (1.0, 1.0, 0.0), MotionState.MOVING),  # the onset rule still counts
    ],
)
def test_a_returned_window_withholds_only_the_mean_rule(mean, returned, onset, expected):
    got = classify(
        mean,
        0.5,
        mean_threshold=2.05,
        sigma_threshold=0.3,
        onset=onset,
        onset_threshold=0.5,
        onset_excess=0.25,
        returned=returned,
    )
    assert got is expected


@pytest.mark.parametrize(
    ("mean", "gap", "reverses", "expected"),
    [
        (2.4, 0.1, True, True),  # a shake come back
        (2.4, -1.0, True, True),  # short of where it has been
        (2.0, 0.1, True, False),  # the mean rule would not say moving anyway
        (2.4, 0.1, False, False),  # a steady motion never comes back
        (2.4, 0.256, True, True),  # on the margin (2.05 / 4 / 2 at 704 px)
        (2.4, 0.26, True, False),  # further on than the shake has been
    ],
)
def test_came_back_on_its_boundaries(mean, gap, reverses, expected):
    th = frame_thresholds(load_profile("default").decision, 5, 704, [0, 40_000_000])
    assert came_back(th, mean, gap, reverses) is expected
    paper = frame_thresholds(load_profile("paper").decision, 5, 704, [0, 40_000_000])
    assert came_back(paper, mean, gap, reverses) is False


@pytest.mark.parametrize(
    ("extent", "expected"),
    [
        (2.4, True),  # every trajectory went where the image went
        (2.2, True),  # within the margin (0.256 px at 704 px) beyond it
        (2.1, False),  # 0.3 px beyond: the trajectories did not follow the image
        (0.8, False),  # a forward view's far field under a shake, the road moving 2.4 px
    ],
)
def test_came_back_only_when_the_trajectories_moved_with_the_image(extent, expected):
    th = frame_thresholds(load_profile("default").decision, 5, 704, [0, 40_000_000])
    assert came_back(th, 2.4, 0.1, True, extent) is expected


def test_path_extent_is_the_widest_span_of_the_image_s_path():
    assert path_extent([]) == 0.0
    assert path_extent([(1.0, 0.0), (-2.0, 0.0), (1.0, 0.0)]) == pytest.approx(2.0)  # 1 .. -1
    assert path_extent([(0.5, 0.0)] * 4) == pytest.approx(2.0)  # one way: start to end
    assert path_extent([(3.0, 4.0), (-3.0, -4.0)]) == pytest.approx(5.0)  # out and back


def test_thresholds_scale_motion_with_width_and_rate_but_not_the_spread():
    d = load_profile("default").decision
    at25 = [i * 40_000_000 for i in range(5)]
    th = frame_thresholds(d, 5, 352, at25)
    assert th.mean == pytest.approx(2.05 / 2)
    assert th.per_interval == pytest.approx(2.05 / 2 / 4)
    assert th.onset == pytest.approx(0.5 * th.per_interval)
    assert th.shake == pytest.approx(0.12 / 2)
    assert th.stuck == pytest.approx(0.2 / 2)
    assert th.sigma == pytest.approx(0.30)  # the localisation noise floor: not scaled
    assert th.onset_excess == pytest.approx(0.5 * th.per_interval)
    assert th.return_margin == pytest.approx(0.5 * th.per_interval)
    at50 = frame_thresholds(d, 5, 352, [i * 20_000_000 for i in range(5)])
    assert at50.mean == pytest.approx(th.mean / 2)
    assert at50.onset == pytest.approx(th.onset / 2)
    paper = frame_thresholds(load_profile("paper").decision, 5, 352, at25)
    assert (paper.mean, paper.sigma, paper.shake, paper.onset_excess) == (2.05, 0.23, 0.0, 0.0)
    assert paper.stuck == 0.0
    assert paper.return_margin is None


def test_explain_names_the_rule_that_decided():
    th = frame_thresholds(load_profile("default").decision, 5, 704, [0, 40_000_000])
    onset = make_result(
        MotionState.MOVING,
        mean_displacement_px=0.9,
        last_motion_px=1.0,
        onset_excess_px=0.8,
        onset_envelope_px=1.5,
    )
    assert explain(onset, th) == (
        "moving: onset, 1.00 px per frame > 0.26, 0.80 px past the envelope > max(0.26, 0.4 x 1.50)"
    )
    assert explain(make_result(MotionState.MOVING, mean_displacement_px=3.0), th).startswith(
        "moving: mean displacement 3.00 px > 2.05"
    )
    shaking = make_result(MotionState.VIBRATION, sigma_px=0.1, shake_px=0.2)
    assert explain(shaking, th).endswith("shake 0.200 px > 0.120")
    still = make_result(MotionState.STATIC, sigma_px=0.1, shake_px=0.05)
    assert explain(still, th).endswith("shake 0.050 px <= 0.120")
    steady = make_result(
        MotionState.MOVING, mean_displacement_px=0.0, full_tracks=2, window_motion_px=9.0
    )
    assert explain(steady, th) == (
        "moving: 2 full tracks < 10, but the image moved steadily 9.00 px over the window > 2.05"
    )
    back = make_result(
        MotionState.VIBRATION, mean_displacement_px=2.4, returned=True, return_gap_px=0.1
    )
    assert explain(back, th).startswith(
        "vibration: mean 2.40 px > 2.05, but the window's motions reverse and the image is "
        "back, 0.10 px past where it was <= 0.26"
    )
    creeping = make_result(
        MotionState.MOVING,
        mean_displacement_px=1.5,
        last_motion_px=0.7,
        onset_excess_px=0.7,
        onset_envelope_px=5.0,
        window_motion_px=3.1,
    )
    assert explain(creeping, th) == (
        "moving: the image moved steadily 3.10 px over the window > 2.05, whatever the "
        "trajectories' mean"
    )
    held = make_result(MotionState.MOVING, mean_displacement_px=0.9, onset_held=True)
    assert explain(held, th) == (
        "moving: held from the onset rule's launch, the image still past the edge of the "
        "envelope it left"
    )
    assert explain(make_result(MotionState.UNKNOWN), th) == "unknown (few_tracks)"


def test_steady_motion_needs_every_interval_to_move_one_way():
    assert steady_motion([], 0.5) == 0.0
    assert steady_motion([(1.0, 0.0)] * 4, 0.5) == pytest.approx(4.0)
    assert steady_motion([(0.6, 0.0), (0.6, 0.3), (0.6, -0.3), (0.7, 0.0)], 0.5) == pytest.approx(
        2.5
    )
    assert steady_motion([(1.0, 0.0), (1.0, 0.0), (0.4, 0.0), (1.0, 0.0)], 0.5) == 0.0  # a pause
    assert steady_motion([(1.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 0.0)], 0.5) == 0.0  # 76 deg
    assert steady_motion([(1.0, 0.0), (-1.0, 0.0)] * 2, 0.5) == 0.0  # a shake


def test_reverses_is_a_motion_against_the_sum():
    assert not reverses([])
    assert not reverses([(1.0, 0.0), (-1.0, 0.0)])  # no sum, no direction
    assert not reverses([(0.2, 0.0), (0.5, 0.3), (0.9, -0.2)])
    assert reverses([(1.0, 0.0), (-0.1, 0.0), (1.0, 0.0)])
    assert not reverses([(1.0, 0.0), (0.0, 1.0)])  # at right angles: not against


# --- the final decision: one function from named evidence ---------------------------------------


def _default_th():
    return frame_thresholds(load_profile("default").decision, 5, 704, [0, 40_000_000])


def test_decide_a_held_launch_turns_standing_into_moving_and_says_so():
    th = _default_th()
    still = Evidence(mean=0.1, sigma=0.05)
    assert decide(still, th).state is MotionState.STATIC
    held = decide(Evidence(mean=0.1, sigma=0.05, launch_holds=True), th)
    assert (held.state, held.held) == (MotionState.MOVING, True)
    # A launch holding over a window the matrix already calls moving is not "held".
    moving = decide(Evidence(mean=3.0, sigma=0.05, launch_holds=True), th)
    assert (moving.state, moving.held) == (MotionState.MOVING, False)


def test_decide_steady_motion_is_moving_only_where_the_profile_says_so():
    steady = Evidence(mean=0.5, sigma=0.05, steady=True)
    assert decide(steady, _default_th()).state is MotionState.MOVING
    paper = frame_thresholds(load_profile("paper").decision, 5, 704, [0, 40_000_000])
    assert decide(steady, paper).state is MotionState.STATIC


def test_decide_a_problem_is_unknown_unless_steady_motion_without_tracks():
    th = _default_th()
    few = Evidence(mean=0.0, sigma=0.0, problem=UnknownReason.FEW_TRACKS)
    assert decide(few, th) == Decision(MotionState.UNKNOWN, UnknownReason.FEW_TRACKS)
    few_steady = Evidence(mean=0.0, sigma=0.0, steady=True, problem=UnknownReason.FEW_TRACKS)
    assert decide(few_steady, th) == Decision(MotionState.MOVING, UnknownReason.NONE)
    # Any other problem stays unknown, however steady the image moves.
    dark = Evidence(mean=9.0, sigma=0.0, steady=True, problem=UnknownReason.BAD_FRAME)
    assert decide(dark, th).state is MotionState.UNKNOWN


def test_decide_onset_fires_from_the_evidence():
    th = _default_th()
    onset = Onset(last=1.0, excess=1.0, envelope=0.5)
    assert decide(Evidence(mean=0.1, sigma=0.05, onset=onset), th).state is MotionState.MOVING
