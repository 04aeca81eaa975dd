"""The background against independent movers (ours): which motion is the truck's.

RANSAC keeps the one motion model with the most support (paper section 3.2). A standing
truck with a car passing close by its camera can see more features on the car than on a
low-texture road: the car's steady one-way motion then wins RANSAC, becomes the global
motion and the trajectories, and reads as the truck moving (the mean, onset and steady
rules all fire). The background of a standing truck does not go anywhere, and it lies all
over the image, while a mover is one region.

So, when the dominant motion moves, the pairs it rejected are searched for a second
motion, a translation (a cab shake moves the background rigidly): the densest cluster of
their displacements. It is the **background** only when all of this holds, and then it
replaces the dominant motion for the frame:

- it is supported by at least ``MIN_SHARE`` of the tracked pairs and by at least the
  trajectories that may decide standing (``min_tracks``);
- its points lie all over the ROI: in at least ``MIN_CELLS`` of the 16 cells of a 4 x 4
  grid, and the dominant motion's in at most ``MAX_MOVER_CELLS``. The parts of a moving
  truck that stand still in the image do not: a hood or a visor is a band (4-8 cells), a
  forward camera's far field the upper half (8);
- it has been found in each of the window's frame intervals, and the image it carries
  has gone nowhere over them: its translations summed are within the mean threshold.

Until all of that has held for a whole window, the dominant motion decides, whichever it
is: a rule here only turns a mover's "moving" into standing on a full window of evidence.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from zsd_replay.detector.result import Roi

__all__ = [
    "GRID",
    "MAX_MOVER_CELLS",
    "MIN_CELLS",
    "MIN_SHARE",
    "cell_index",
    "kept_background",
    "occupied_cells",
    "translation_cluster",
]

F32Array = npt.NDArray[np.float32]
F64Array = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

GRID = 4  # cells per side of the grid the spread over the ROI is counted on
MIN_CELLS = 9  # the background: more than half of the ROI's cells
MAX_MOVER_CELLS = 12  # the mover: not the whole ROI (a road creeping under the truck spans 16)
MIN_SHARE = 0.1  # of the tracked pairs (a low-texture road has few beside a textured car)
_CELL_POINTS = 2  # points that make a cell occupied (one stray point does not)


def _median(x: F64Array) -> F64Array:
    """``np.median(x, axis=0)`` of an n x 2 array, the same values at a third of the cost.

    The same bits, but for the sign of a zero (-0.0 where numpy gives 0.0), which no
    caller can see: the displacements are compared by magnitude only.

    ``np.median`` is Python around a partition; on the few hundred pairs of a frame its
    overhead is most of it (25 us against 7 on 300 pairs, one core).
    """
    n = x.shape[0]
    k = n // 2
    if n % 2:
        return np.asarray(np.partition(x, k, axis=0)[k], np.float64)
    part = np.partition(x, (k - 1, k), axis=0)
    return np.asarray((part[k - 1] + part[k]) / 2.0, np.float64)


def translation_cluster(disp: F64Array, radius: float, *, rounds: int = 3) -> BoolArray:
    """The pairs whose displacement (n x 2, px) lies within ``radius`` of their densest mode.

    Started at the median displacement and re-centred on the members' median ``rounds``
    times (a mean shift with a flat kernel): cheap, deterministic, and enough for the one
    translation a rigid background has.
    """
    n = disp.shape[0]
    if n == 0:
        return np.zeros(0, bool)
    centre = _median(disp)
    members = np.zeros(n, bool)
    for _ in range(rounds):
        d = disp - centre
        members = (d[:, 0] ** 2 + d[:, 1] ** 2) <= radius * radius
        if not members.any():
            break
        centre = _median(disp[members])
    return members


def cell_index(
    points: F32Array | F64Array, roi: Roi, grid: int = GRID
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """The column and row of each of ``points`` (n x 2, frame px) on the grid over ``roi``.

    ``grid`` x ``grid`` cells (``GRID`` unless told); points outside the ROI count in its
    outer cells.
    """
    w, h = max(1, roi.x1 - roi.x0), max(1, roi.y1 - roi.y0)
    cx = np.clip(((points[:, 0] - roi.x0) * grid / w).astype(np.int64), 0, grid - 1)
    cy = np.clip(((points[:, 1] - roi.y0) * grid / h).astype(np.int64), 0, grid - 1)
    return cx, cy


def occupied_cells(points: F32Array | F64Array, roi: Roi) -> int:
    """How many cells of a ``GRID`` x ``GRID`` grid over ``roi`` hold ``_CELL_POINTS`` points."""
    if points.shape[0] == 0:
        return 0
    cx, cy = cell_index(points, roi)
    counts = np.bincount(cy * GRID + cx, minlength=GRID * GRID)
    return int(np.count_nonzero(counts >= _CELL_POINTS))


def kept_background(
    was: BoolArray | None,
    prev_idx: npt.NDArray[np.integer[Any]],
    now: BoolArray,
    keep: float,
    least: int,
) -> bool:
    """Whether a background kept its points from the frame before to this one.

    ``was``: over the frame before's features, which were the background; ``prev_idx``:
    each pair's feature in that frame; ``now``: which pairs are the background in this
    one. True when at least ``least`` pairs were the background and at least ``keep`` of
    them still are. A car entering a standing truck's view hides some of the background's
    points and brings points of its own, so the background keeps the rest; when the truck
    pulls away the road takes the background's points along and what stays still (a hood,
    a visor, the far field) is only part of them. Without the frame before's flags: False.
    """
    if was is None or prev_idx.shape[0] == 0 or int(prev_idx.max()) >= was.shape[0]:
        return False
    before = was[prev_idx]
    k = int(before.sum())
    return k >= least and int((before & now).sum()) >= keep * k
