"""The truck's own parts (detector/parts.py): a still border around a moving view."""

from __future__ import annotations

import numpy as np

from zsd_replay.detector.parts import PointChains, bands, scene_behind_parts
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
    the window except ``inner_still`` of their 64 points, which stayed put."""
    border = np.concatenate([_grid(range(0, 5), range(0, 20)), _grid(range(15, 20), range(0, 20))])
    middle = _grid(range(6, 14), range(6, 14))  # 64 points in the inner cells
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
    return scene_behind_parts(disp, inlier, points, window, ROI, still_px=0.2,
                              jitter_px=0.4, min_points=10)  # fmt: skip


def test_a_still_border_around_a_moving_middle_is_the_truck_s_parts() -> None:
    assert _case(inner_still=0)
    assert _case(inner_still=12)  # the far field about where the truck heads: 19 %


def test_a_middle_that_keeps_still_points_is_a_standing_truck_s_background() -> None:
    assert not _case(inner_still=40)  # a crowd in front of a still background: 62 %
    assert not _case(inner_still=25)  # a car a third of the view wide beside it: 39 %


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
