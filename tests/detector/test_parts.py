"""The truck's own parts (detector/parts.py): a still border around a moving view."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from tests.framegen import clip, texture
from zsd_replay.config import load_profile
from zsd_replay.detector import MotionState, ZeroSpeedDetector
from zsd_replay.detector.parts import (
    PointChains,
    bands,
    moving_block,
    moving_strips,
    scene_behind_parts,
    scene_spans,
)
from zsd_replay.detector.result import Roi

ROI = Roi(0, 0, 400, 400)


def _grid(rows: range, cols: range, step: int = 20) -> np.ndarray:
    return np.array([(x, y) for y in rows for x in cols if True], np.float32).reshape(
        -1, 2
    ) * np.float32(step)


def test_point_chains_follow_points_through_their_indices() -> None:
    chains = PointChains(3)
    chains.update(np.array([[0, 0], [10, 10]], np.float32), np.zeros(0, np.int32),
                  np.zeros(0, np.int32))  # fmt: skip
    # point 1 moves to index 0, point 0 is lost, a new point is born at index 1
    chains.update(np.array([[12, 10], [50, 50]], np.float32), np.array([1], np.int32),
                  np.array([0], np.int32))  # fmt: skip
    assert np.isnan(chains.displacement()).all()  # neither tracked over the whole window
    chains.update(np.array([[14, 10]], np.float32), np.array([0], np.int32),
                  np.array([0], np.int32))  # fmt: skip
    assert chains.displacement().tolist() == [[4.0, 0.0]]


def test_the_bands_are_the_middle_rows_and_the_middle_columns_of_a_4_by_4_grid() -> None:
    pts = np.array([[50, 50], [150, 150], [250, 250], [350, 150], [150, 350], [-5, 410]],
                   np.float32)  # fmt: skip
    rows, cols = bands(pts, ROI)
    assert rows.tolist() == [False, True, True, True, False, False]
    assert cols.tolist() == [False, True, True, False, True, False]


def _case(inner_still: int, inlier_median: float = 0.0) -> bool:
    """Parts on the top and bottom rows (still, RANSAC's), the middle rows moving 3 px over
    the window from edge to edge except ``inner_still`` of their 160 points (the first, row
    by row), which stayed put."""
    border = np.concatenate([_grid(range(0, 5), range(0, 20)), _grid(range(15, 20), range(0, 20))])
    middle = _grid(range(6, 14), range(0, 20))  # 160 points across the middle rows
    points = np.concatenate([border, middle]).astype(np.float32)
    n_b = border.shape[0]
    window = np.zeros((points.shape[0], 2))
    window[n_b:, 0] = 3.0
    window[n_b : n_b + inner_still, 0] = 0.05
    disp = np.zeros((points.shape[0], 2))
    disp[:n_b, 0] = inlier_median
    disp[n_b:, 0] = 0.6
    inlier = np.zeros(points.shape[0], bool)
    inlier[:n_b] = True
    view = scene_behind_parts(disp, inlier, points, window, ROI, still_px=0.2,
                              jitter_px=0.4, min_points=10)  # fmt: skip
    return view is not None


def test_a_still_border_around_a_moving_middle_is_the_truck_s_parts() -> None:
    assert _case(inner_still=0)
    assert _case(inner_still=30)  # the far field about where the truck heads: 19 %


def test_a_middle_that_keeps_still_points_is_a_standing_truck_s_background() -> None:
    assert not _case(inner_still=100)  # a crowd in front of a still background: 62 %
    assert not _case(inner_still=62)  # a car a third of the view wide beside it: 39 %


def test_a_mover_in_the_middle_of_a_still_view_is_not_the_view_between_parts() -> None:
    """The middle rows move only across their inner 40 % (a vehicle two fifths as wide as
    the ROI; the background beside it has no points tracked long enough): not edge to
    edge, no parts."""
    border = np.concatenate([_grid(range(0, 5), range(0, 20)), _grid(range(15, 20), range(0, 20))])
    mover = _grid(range(6, 14), range(6, 14))
    points = np.concatenate([border, mover]).astype(np.float32)
    n_b = border.shape[0]
    window = np.zeros((points.shape[0], 2))
    window[n_b:, 0] = 3.0
    disp = np.zeros((points.shape[0], 2))
    disp[n_b:, 0] = 0.6
    inlier = np.zeros(points.shape[0], bool)
    inlier[:n_b] = True
    assert not scene_behind_parts(disp, inlier, points, window, ROI, still_px=0.2,
                                  jitter_px=0.4, min_points=10)  # fmt: skip


def _two_cars() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The middle rows (120-280 px) of a still view hold no background points (a blank
    wall, the sky): two cars fill them, one over the left 45 % of the ROI moving 0.6 px a
    frame to the right, one over the right 45 % moving 0.6 px to the left; the top and
    bottom rows are still background. Points, window and frame displacements, RANSAC's
    inliers (the background), and which points are on the left car."""
    points = _grid(range(0, 20), range(0, 20))
    row = (points[:, 1] / 20).astype(int)
    col = (points[:, 0] / 20).astype(int)
    middle = (row >= 6) & (row < 14)
    left, right = middle & (col < 9), middle & (col >= 11)
    keep = ~middle | left | right
    points, left, right = points[keep], left[keep], right[keep]
    window = np.zeros((points.shape[0], 2))
    window[left, 0], window[right, 0] = 3.0, -3.0
    disp = window / 5.0
    return points, window, disp, ~(left | right), left


def test_two_cars_that_fill_a_band_together_are_no_view_one_motion_spans() -> None:
    """Between them the two cars move from edge to edge across the middle rows, so the
    band stands as the view between parts; but one motion fitted to the scene follows
    one car, over 0.4 of the ROI: no scene moving past the truck."""
    points, window, disp, inlier, left = _two_cars()
    view = scene_behind_parts(disp, inlier, points, window, ROI, still_px=0.2,
                              jitter_px=0.4, min_points=10)  # fmt: skip
    assert view is not None
    assert not scene_spans(view, points, left, ROI)
    assert scene_spans(view, points, ~inlier, ROI)  # one motion over both: the view


def test_one_motion_over_a_block_against_the_edges_spans_it() -> None:
    """Beside a pillar and above a hood: the view's own motion over the whole block spans
    it; a motion over its top right quarter only (a car by the camera) does not."""
    points, moved, window, disp, inlier = _corner()
    view = scene_behind_parts(disp, inlier, points, window, ROI, still_px=0.2,
                              jitter_px=0.4, min_points=10)  # fmt: skip
    assert view is not None and view.across is None
    assert scene_spans(view, points, moved, ROI)
    quarter = moved & (points[:, 0] >= 240) & (points[:, 1] < 160)
    assert quarter.sum() >= 10
    assert not scene_spans(view, points, quarter, ROI)


def test_a_ransac_motion_that_moves_is_left_alone() -> None:
    assert not _case(inner_still=0, inlier_median=0.5)


def test_no_still_border_no_parts() -> None:
    """RANSAC's still motion on a far field in the middle, nothing still at the border (a
    mask took the parts out): the rule leaves it."""
    middle = _grid(range(6, 14), range(6, 14))
    edge = _grid(range(0, 3), range(0, 20))  # the near field at the top, moving fast
    points = np.concatenate([middle, edge]).astype(np.float32)
    n_m = middle.shape[0]
    window = np.full((points.shape[0], 2), 6.0)
    window[: n_m // 4] = 0.05  # a quarter of the middle is the far field about the heading
    disp = np.full((points.shape[0], 2), 1.2)
    disp[:n_m] = 0.01
    inlier = np.zeros(points.shape[0], bool)
    inlier[:n_m] = True
    assert not scene_behind_parts(disp, inlier, points, window, ROI, still_px=0.2,
                                  jitter_px=0.4, min_points=10)  # fmt: skip


def _spill(visor_rows: int, moving_rows: range) -> tuple[bool, np.ndarray, np.ndarray]:
    """A visor over the top ``visor_rows`` of 20 point rows (a row is 20 px of the 400 px ROI,
    the grid's rows 100 px), a hood over the bottom five, the rows ``moving_rows`` of the
    view between them moving 3 px over the window, the rest of it still."""
    points = _grid(range(0, 20), range(0, 20))
    row = (points[:, 1] / 20).astype(int)
    parts = (row < visor_rows) | (row >= 15)
    window = np.zeros((points.shape[0], 2))
    went = ~parts & np.isin(row, list(moving_rows))
    window[went, 0] = 3.0
    disp = np.where(went[:, None], 0.6, 0.0) * np.array([1.0, 0.0])
    inlier = ~went
    full = np.ones(points.shape[0], bool)
    stayed = ~went
    found = scene_behind_parts(disp, inlier, points, window, ROI, still_px=0.2,
                               jitter_px=0.4, min_points=10)  # fmt: skip
    rows_band, _ = moving_strips(points, full, stayed, ROI)
    return found is not None, rows_band, row


def test_a_visor_that_reaches_into_the_middle_rows_still_frames_a_moving_view() -> None:
    """The visor ends at 160 px, 60 px into the grid's second row: the middle rows are 30 %
    still (60 of 200 points), over the quarter the grid's bands allow. The eighths of the
    ROI from 150 px down to the hood moved: three of them, a band."""
    found, band, row = _spill(8, range(8, 15))
    assert found
    assert set(row[band].tolist()) == set(range(8, 15))  # the strips at 150-300 px
    middle = (row >= 5) & (row < 15)
    assert (row[middle] < 8).sum() / middle.sum() == pytest.approx(0.3)


def test_a_row_of_traffic_in_front_of_a_still_background_is_no_band() -> None:
    """A car crossing the view edge to edge in two eighths of the ROI (rows 200-300 px),
    the background above, below and beside still: no strip band, no middle band."""
    found, band, _ = _spill(5, range(10, 15))
    assert not band.any()
    assert not found


def test_a_vehicle_half_as_wide_as_the_roi_is_no_band() -> None:
    """Rows 160-300 px: the left half moves (a vehicle), the right half is background seen
    for one frame only (just uncovered), so each strip's tracked points all moved; but they
    spread over half the ROI, not edge to edge. The same rows moving across the whole width
    are a band."""
    points = _grid(range(0, 20), range(0, 20))
    row = (points[:, 1] / 20).astype(int)
    col = (points[:, 0] / 20).astype(int)
    middle = (row >= 8) & (row < 15)
    vehicle = middle & (col < 10)
    tracked = ~(middle & (col >= 10))
    rows_band, _ = moving_strips(points, tracked, ~vehicle, ROI)
    assert not rows_band.any()
    rows_band, _ = moving_strips(points, np.ones(points.shape[0], bool), ~middle, ROI)
    assert rows_band[middle].all() and not rows_band[~middle].any()


def test_point_chains_say_how_far_each_point_went_since_it_was_first_tracked() -> None:
    chains = PointChains(4)
    none = np.zeros(0, np.int32)
    chains.update(np.array([[0, 0]], np.float32), none, none)
    chains.update(np.array([[1, 0], [50, 50]], np.float32), np.array([0], np.int32),
                  np.array([0], np.int32))  # fmt: skip
    chains.update(np.array([[52, 50], [3, 0]], np.float32), np.array([1, 0], np.int32),
                  np.array([0, 1], np.int32))  # fmt: skip
    since, age = chains.since_first()
    assert since.tolist() == [[2.0, 0.0], [3.0, 0.0]]
    assert age.tolist() == [2, 3]


def _drive(speed: float, paint: Callable[[int, np.ndarray], None]) -> list[MotionState]:
    """`default`'s states after warm-up for 24 frames of a textured scene moving ``speed``
    px a frame under the still parts ``paint`` draws."""
    det = ZeroSpeedDetector(load_profile("default"))
    scene = clip(lambda i: (speed * i, 0.0), overlay=paint, frames=24, seed=3)
    return [det.process(f, i * 40_000_000).state for i, f in enumerate(scene)][4:]


def _behind_parts(speed: float) -> list[MotionState]:
    """The scene behind a still visor (the top 92 rows of 288) and a still hood (the bottom
    75): the parts hold most of the features, spill a little into the middle rows of the
    ROI's grid and, with the rows above and below it, spread over more than half its cells,
    as a still background would."""
    visor, hood = texture(92, 352, seed=11), texture(75, 352, seed=12)

    def paint(_: int, img: np.ndarray) -> None:
        img[:92] = visor
        img[-75:] = hood

    return _drive(speed, paint)


def test_the_background_rule_does_not_give_back_the_stillness_of_the_truck_s_parts() -> None:
    """The parts rule fits the scene's motion; the background rule, which finds still
    points spread over the ROI for a whole window, must not take the parts for a still
    world behind a passing car (it did: 14 of 20 frames static)."""
    states = _behind_parts(4.0)
    assert MotionState.STATIC not in states and MotionState.VIBRATION not in states, states
    assert states.count(MotionState.MOVING) >= 15, states


def test_a_standing_truck_behind_its_parts_is_static() -> None:
    assert set(_behind_parts(0.0)) == {MotionState.STATIC}


def _corner(view_still: float = 0.0, visor: bool = False) -> tuple[np.ndarray, ...]:
    """An A-pillar down the left (x <= 40 px, 6 points a row) and a hood along the bottom
    (y >= 360 px, 40 points a row), still and RANSAC's; the view beside and above them
    (x from 60 px, y below 360 px, a 20 px grid) moved 3 px over the window, all
    but a ``view_still`` share of its points spread all over it (3 in 10 for 0.3, say),
    which stayed put. With ``visor``, a visor along the top too (y <= 30 px, 40 points a
    row) and the view below it from 60 px."""
    pillar = np.array([(x, y) for y in range(0, 360, 20) for x in range(0, 41, 8)], np.float32)
    if visor:
        top = np.array([(x, y) for y in (0, 10, 20, 30) for x in range(50, 400, 10)], np.float32)
        pillar = np.concatenate([pillar, top])
    hood = np.array([(x, y) for y in (360, 370, 380, 390) for x in range(0, 400, 10)], np.float32)
    scene = np.array(
        [(x, y) for y in range(60 if visor else 0, 360, 20) for x in range(60, 400, 20)],
        np.float32,
    )
    points = np.concatenate([pillar, hood, scene])
    parts = pillar.shape[0] + hood.shape[0]
    moved = np.zeros(points.shape[0], bool)
    moved[parts:] = np.arange(scene.shape[0]) % 10 >= round(10 * view_still)
    window = np.where(moved[:, None], [3.0, 0.0], [0.0, 0.0])
    disp = np.where(np.arange(points.shape[0])[:, None] >= parts, [0.6, 0.0], [0.0, 0.0])
    inlier = np.arange(points.shape[0]) < parts
    return points, moved, window, disp, inlier


@pytest.mark.parametrize("visor", [False, True], ids=["pillar_hood", "visor_pillar_hood"])
def test_parts_on_two_or_three_sides_leave_the_view_moving_in_a_block_against_an_edge(
    visor: bool,
) -> None:
    """Every row holds the pillar's still points (26 %) and every column the hood's (31 %):
    no band is a quarter still or less. Only a block shows the view moving: beside the
    pillar and above the hood (7 of 8 strips each way, the top right corner), or, with a
    visor too, against the right edge only (6 of 8 strips tall, 7 wide), which no corner
    block is."""
    points, moved, window, disp, inlier = _corner(visor=visor)
    tracked = np.ones(points.shape[0], bool)
    rows_band, cols_band = moving_strips(points, tracked, ~moved, ROI)
    assert not rows_band.any() and not cols_band.any()
    assert (moving_block(points, tracked, ~moved, ROI)[0] == moved).all()
    assert scene_behind_parts(disp, inlier, points, window, ROI, still_px=0.2,
                              jitter_px=0.4, min_points=10)  # fmt: skip


def test_a_mover_in_the_middle_of_a_still_view_is_no_block_against_an_edge() -> None:
    """A vehicle 0.4 of the ROI each way in its middle, the still view all round it: every
    block against an edge that holds it is more than a quarter still."""
    points = _grid(range(0, 20), range(0, 20))
    middle = (np.abs(points - 200.0) <= 80.0).all(axis=1)
    assert not moving_block(points, np.ones(points.shape[0], bool), ~middle, ROI)[0].any()


def test_a_corner_that_keeps_still_points_is_a_standing_truck_s_background() -> None:
    points, moved, window, disp, inlier = _corner(view_still=0.3)
    assert not moving_block(points, np.ones(points.shape[0], bool), ~moved, ROI)[0].any()
    assert not scene_behind_parts(disp, inlier, points, window, ROI, still_px=0.2,
                                  jitter_px=0.4, min_points=10)  # fmt: skip


def _vehicle_in_corner(size: int) -> np.ndarray:
    """A vehicle ``size`` px square in the bottom left of a still view: which points lie on
    the block moving_block finds (the view a 20 px grid, tracked all over)."""
    points = _grid(range(0, 20), range(0, 20))
    vehicle = (points[:, 0] < size) & (points[:, 1] >= 400 - size)
    return moving_block(points, np.ones(points.shape[0], bool), ~vehicle, ROI)[0]


def test_a_vehicle_in_a_corner_is_no_view_unless_it_fills_the_corner() -> None:
    """A vehicle 0.45 of the ROI wide and tall (5th-95th percentile of its points: 0.4)
    fills no corner block of 5/8 or more; one 0.65 of the ROI each way fills 6/8 of it by
    0.78, and is taken for the view beside parts: its motion decides, and the brake goes
    through."""
    assert not _vehicle_in_corner(180).any()
    assert _vehicle_in_corner(260).any()


def _behind_pillar_and_hood(speed: float) -> list[MotionState]:
    """The scene beside a still pillar (the left 120 columns of 352) and above a still hood
    (the bottom 100 rows of 288): about 27 % and 29 % of the ROI, so that every row and
    every column of it holds still points."""
    pillar, hood = texture(288, 120, seed=11), texture(100, 352, seed=12)

    def paint(_: int, img: np.ndarray) -> None:
        img[:, :120] = pillar
        img[-100:] = hood

    return _drive(speed, paint)


def test_a_drive_beside_a_pillar_and_above_a_hood_is_not_standing() -> None:
    # measured: 17 moving, 3 unknown (every one of 20 static without the block search)
    states = _behind_pillar_and_hood(6.0)
    assert MotionState.STATIC not in states and MotionState.VIBRATION not in states, states
    assert states.count(MotionState.MOVING) >= 15, states


def test_a_standing_truck_beside_a_pillar_and_above_a_hood_is_static() -> None:
    assert set(_behind_pillar_and_hood(0.0)) == {MotionState.STATIC}
