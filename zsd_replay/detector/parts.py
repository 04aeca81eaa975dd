"""The truck's own parts (ours): a still border around a moving view is no still background.

A sun visor, a hood, mirror arms stand still in the image while the truck drives. When
they hold most of the tracked features, RANSAC (paper section 3.2) keeps their stillness
as the global motion and rejects the scene's pairs: the trajectories are the truck's
parts and the scene's are never built, so a drive reads as standing. Measured on the real
lanes clip (50 km/h) with a visor, a hood and burned-in text laid over it
(``synth/overlay.py``): the points that stayed put over the window lie on the top and bottom
rows of a 4 x 4 grid over the ROI; in the rows between, the view moves from edge to edge
but for the far field about where the truck heads.

The parts frame the view along two opposite edges (visor and hood: the middle rows
between them; two mirror arms or pillars: the middle columns). Where a part ends need not
be on the grid's lines: a visor that reaches a third of the way into the second row puts
still points among the middle rows' own, which are then more than a quarter still though
the view between the parts moves. So the band is also looked for on eighths of the ROI
(:func:`moving_strips`): the strips, rows or columns, whose own points moved (no more than
``STILL_SHARE`` still, counting every point tracked two frames or more), when at least
``MIN_STRIPS`` of them do and their moving points spread over ``EDGE_TO_EDGE`` of the ROI
across them: 3/8 of the ROI moving from edge to edge is the view between parts. A vehicle
crossing a still scene is not: where it passes, the background beside it was hidden a
moment ago and is seen for a frame or two only (so the strips count those points too), and
its own points spread over half the ROI or so, not edge to edge. A standing truck keeps
still points in such a band: the road, kerbs and buildings beside, above and behind
whatever passes (a car a third of the view wide leaves 35-50 % of a band's points still).
So when RANSAC's motion is still and, of the points tracked over the whole window in a
middle band (every tracked point, not only RANSAC's), no more than ``STILL_SHARE`` (25 %)
stayed within the stuck jitter of where the window began, while the points that stayed
lie outside it, the still motion is the truck's, not the world's: RANSAC is run again on
the pairs it rejected, and their motion (the scene's) is the frame's. The test is over the
window, not one frame: at 50 km/h the middle of a forward view is far field that moves
0.1-0.6 px a frame, too near still for one frame to tell. The rule only ever turns a still
image into the scene's motion: a standing truck whose band is all movers reads their
motion and lets the brake through.

An A-pillar down one side and a hood along the bottom frame the view along two adjacent
edges instead (a visor too: three edges): every row holds the pillar's still points and
every column the hood's, and no band is a quarter still or less. So, when no band frames
the view, a block against an edge of the ROI is looked for (:func:`moving_block`): the
view reaches the edges no part covers. At least 5/8 of the ROI each way, a quarter still
at most, its moving points reaching edge to edge one way or filling the block both ways.
A block against no edge is a mover in the middle of a still view, never parts. A vehicle
that fills such a block beside a standing truck (0.44 of the ROI each way or more, right
by the camera) is taken for the view: its motion decides and the brake goes through.

A band can also move from edge to edge because two or three cars fill it together, over a
still scene with few features of its own there (the sky, a blank wall): each car's points
moved and none stayed. The view is one scene moving past the truck, and the motion the
caller fits to the pairs RANSAC rejected (one homography: the road's plane, the far field
by the horizon) follows it over most of the view; cars each go their own way, and one
motion follows one car over its own width. So the fit's points must span ``SCENE_SPAN`` of
the view (:func:`scene_spans`), or the still motion stands. This check alone moves a frame
toward standing; it was chosen on the moving overlays (the fit spans 0.63 of the view at
the 5th percentile, 0.86 at the median) against the still camera over traffic (0.44 at the
median), and checked on overlays and traffic drawn after (README, "Evaluation").
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from zsd_replay.detector.background import GRID, cell_index
from zsd_replay.detector.result import Roi

__all__ = [
    "BLOCK_STRIPS",
    "EDGE_TO_EDGE",
    "MIN_STRIPS",
    "REJECTED_SHARE",
    "SCENE_SPAN",
    "STILL_SHARE",
    "STRIPS",
    "PointChains",
    "View",
    "bands",
    "moving_block",
    "moving_strips",
    "scene_behind_parts",
    "scene_spans",
]

F32Array = npt.NDArray[np.float32]
F64Array = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
I32Array = npt.NDArray[np.int32]

STILL_SHARE = 0.25  # of a middle band's points tracked over the window, the still ones at most
REJECTED_SHARE = 0.1  # of the pairs, RANSAC must have rejected at least this many (the scene)
STRIPS = 8  # rows (and columns) of the ROI the band is also looked for on
MIN_STRIPS = 3  # of them, the moving ones that make a band: 3/8 of the ROI
_STRIP_POINTS = 3  # points tracked over the window a strip needs to say it moved
# How far across the ROI the moving points of a strip band must spread (5th to 95th
# percentile): the view between parts moves edge to edge (the real lanes clip behind a
# visor and a hood: 0.75-0.88 in 95 % of its frames), where a vehicle two thirds as wide as
# the ROI crossing a still scene spreads its points over 0.44-0.54.
EDGE_TO_EDGE = 0.7
# A pillar (or a mirror arm) down one side and a hood (or a visor) along another leave the
# view a block against the edges no part covers, at least BLOCK_STRIPS of the STRIPS each
# way: each part at most 3/8 of the ROI across.
BLOCK_STRIPS = 5
# Of the view the parts frame (a band across, a block each way), how far one motion fitted
# to the scene must reach, 5th to 95th percentile: the view is one scene moving past the
# camera, whose image motion one homography follows (the road's plane, the far field by
# the horizon) over most of it; over the moving overlays of the shared clips the fit's
# points span 0.63 of the band at the 5th percentile. Cars crossing a still scene each go
# their own way, and one's motion reaches over its own width only: a band that is moving
# from edge to edge because two or three cars fill it together is no view (the traffic
# stand-in: 0.44 at the median).
SCENE_SPAN = 0.5


class PointChains:
    """Where each tracked point was over the last ``window`` frames (NaN: not tracked then)."""

    def __init__(self, window: int) -> None:
        self.window = window
        self.reset()

    def reset(self) -> None:
        """Forget every chain."""
        self._chains: F64Array = np.zeros((0, self.window, 2), np.float64)

    def update(self, points: F32Array, prev_idx: I32Array, cur_idx: I32Array) -> None:
        """Take the frame's ``points``; ``prev_idx[i]`` of the last frame became ``cur_idx[i]``."""
        n = points.shape[0]
        new = np.full((n, self.window, 2), np.nan, np.float64)
        new[:, -1, :] = points
        if prev_idx.shape[0] and self._chains.shape[0]:
            new[cur_idx, :-1, :] = self._chains[prev_idx, 1:, :]
        self._chains = new

    def displacement(self) -> F64Array:
        """Each point's displacement over the window (n x 2; NaN where not tracked so long)."""
        return np.asarray(self._chains[:, -1, :] - self._chains[:, 0, :], np.float64)

    def since_first(self) -> tuple[F64Array, npt.NDArray[np.int64]]:
        """Each point's displacement since it was first tracked in the window, and its age.

        The age is in how many of the window's frames it was tracked (1: born this frame,
        displacement 0).
        """
        seen = np.isfinite(self._chains[:, :, 0])
        age = seen.sum(axis=1).astype(np.int64)
        first = np.argmax(seen, axis=1)
        rows = np.arange(self._chains.shape[0])
        start = self._chains[rows, first, :]
        return np.asarray(self._chains[:, -1, :] - start, np.float64), age


def bands(points: F32Array | F64Array, roi: Roi) -> tuple[BoolArray, BoolArray]:
    """Which ``points`` lie in the middle rows, and which in the middle columns, of the grid.

    The grid is ``GRID`` x ``GRID`` over ``roi`` (``background.cell_index``); the middle rows
    are all but the top and bottom one (between a visor and a hood), the middle columns
    all but the outer two (between two mirror arms or pillars).
    """
    cx, cy = cell_index(points, roi)
    rows = (cy >= 1) & (cy <= GRID - 2)
    cols = (cx >= 1) & (cx <= GRID - 2)
    return np.asarray(rows, np.bool_), np.asarray(cols, np.bool_)


Positions = F32Array | F64Array


def _across(points: Positions, roi: Roi) -> tuple[tuple[Positions, int], ...]:
    """Each point's position across a row band (x), then across a column band (y).

    Each with the ROI's extent that way, px.
    """
    return (points[:, 0], max(1, roi.x1 - roi.x0)), (points[:, 1], max(1, roi.y1 - roi.y0))


def _spread(position: Positions) -> float:
    """How far ``position`` spreads, 5th to 95th percentile (0 with fewer than 3 points)."""
    if position.shape[0] < _STRIP_POINTS:
        return 0.0
    low, high = np.percentile(position, [5.0, 95.0])
    return float(high - low)


def _edge_to_edge(position: Positions, moving: BoolArray, size: int, least: int) -> bool:
    """Whether the ``moving`` points spread over ``EDGE_TO_EDGE`` of ``size`` at ``position``.

    5th to 95th percentile; False with fewer than ``least`` moving points.
    """
    went = position[moving]
    return went.shape[0] >= least and _spread(went) >= EDGE_TO_EDGE * size


class View(NamedTuple):
    """The moving view the truck's parts frame: which points lie in it, and its extent.

    ``across``: the points' positions across a band (x for rows, y for columns) and ``size``
    the ROI's extent that way, px; for a block, ``across`` is None and ``extent`` its width
    and height, px.
    """

    inside: BoolArray
    across: Positions | None
    size: int
    extent: tuple[float, float]


def scene_spans(view: View, points: Positions, fitted: BoolArray, roi: Roi) -> bool:
    """Whether the ``fitted`` points (one motion fitted to the scene) span ``view``.

    Across a band, ``SCENE_SPAN`` of the ROI; over a block, as its own moving points had to
    reach (:func:`_reaches`) but by ``SCENE_SPAN``: of the ROI one way, or of the block both
    ways. 5th to 95th percentile, at least ``_STRIP_POINTS`` points.
    """
    inside = view.inside & fitted
    if int(inside.sum()) < _STRIP_POINTS:
        return False
    if view.across is not None:
        return _spread(view.across[inside]) >= SCENE_SPAN * view.size
    width, height = max(1, roi.x1 - roi.x0), max(1, roi.y1 - roi.y0)
    spread = (_spread(points[inside, 0]), _spread(points[inside, 1]))
    return _reaches(spread, (width, height), view.extent, SCENE_SPAN)


def moving_strips(
    points: F32Array | F64Array, tracked: BoolArray, stayed: BoolArray, roi: Roi
) -> tuple[BoolArray, BoolArray]:
    """Which ``points`` lie in a moving row strip, and which in a moving column strip.

    The strips are ``STRIPS`` rows and ``STRIPS`` columns over ``roi``; one moved when it
    holds ``_STRIP_POINTS`` ``tracked`` points and no more than ``STILL_SHARE`` of them
    ``stayed``. Fewer than ``MIN_STRIPS`` moving strips make no band (all False), nor do
    strips whose moving points spread over less than ``EDGE_TO_EDGE`` of the ROI across
    them (5th to 95th percentile: a vehicle crossing, not the view).
    """
    cx, cy = cell_index(points, roi, STRIPS)
    none = np.zeros(points.shape[0], np.bool_)
    out: list[BoolArray] = []
    for axis, (position, size) in zip((cy, cx), _across(points, roi), strict=True):
        n = np.bincount(axis[tracked], minlength=STRIPS)
        still = np.bincount(axis[tracked & stayed], minlength=STRIPS)
        moved = (n >= _STRIP_POINTS) & (still <= STILL_SHARE * n)
        band = np.asarray(moved[axis], np.bool_)
        spread = _edge_to_edge(position, band & tracked & ~stayed, size, _STRIP_POINTS)
        out.append(band if int(moved.sum()) >= MIN_STRIPS and spread else none)
    return out[0], out[1]


def _edge_blocks() -> npt.NDArray[np.intp]:
    """The blocks on the strips against an edge of the ROI: (row from, to, column from, to).

    Largest first, then the topmost, then the leftmost.
    """
    out: list[tuple[int, int, int, int, int]] = []
    for rows in range(BLOCK_STRIPS, STRIPS):
        for r0 in range(STRIPS - rows + 1):
            for cols in range(BLOCK_STRIPS, STRIPS):
                for c0 in range(STRIPS - cols + 1):
                    r1, c1 = r0 + rows, c0 + cols
                    if r0 == 0 or c0 == 0 or r1 == STRIPS or c1 == STRIPS:
                        out.append((-rows * cols, r0, r1, c0, c1))
    out.sort()
    return np.array([block[1:] for block in out], np.intp).reshape(-1, 4)


_BLOCKS = _edge_blocks()


def _block_sums(
    counts: npt.NDArray[np.int64], blocks: npt.NDArray[np.intp]
) -> npt.NDArray[np.int64]:
    """The sum of ``counts`` (STRIPS x STRIPS) over each of ``blocks``, by an integral image."""
    total = np.zeros((STRIPS + 1, STRIPS + 1), np.int64)
    total[1:, 1:] = counts.cumsum(axis=0).cumsum(axis=1)
    r0, r1, c0, c1 = blocks.T
    return np.asarray(total[r1, c1] - total[r0, c1] - total[r1, c0] + total[r0, c0], np.int64)


def _reaches(
    spread: tuple[float, float],
    roi: tuple[float, float],
    block: tuple[float, float],
    share: float = EDGE_TO_EDGE,
) -> bool:
    """Whether a block's moving points, spread (x, y) px, reach edge to edge.

    ``share`` of the ROI (``roi``: width, height) one way, or of the ``block`` both ways.
    """
    (x, y), (w, h), (bw, bh) = spread, roi, block
    return x >= share * w or y >= share * h or (x >= share * bw and y >= share * bh)


def moving_block(
    points: Positions, tracked: BoolArray, stayed: BoolArray, roi: Roi
) -> tuple[BoolArray, tuple[float, float]]:
    """Which ``points`` lie in a moving block against an edge of the ROI, and its size.

    All False and (0, 0) when none moved; else the block's width and height, px. The
    blocks are ``BLOCK_STRIPS`` to ``STRIPS - 1`` of the ``STRIPS`` rows and columns over
    ``roi`` each way, each against one edge of the ROI or more: the view above a hood and
    beside a pillar, say, or below a visor too. One moved when it holds ``_STRIP_POINTS``
    ``tracked`` points, no more than ``STILL_SHARE`` of them ``stayed``, and its moving
    points reach from edge to edge one way (``EDGE_TO_EDGE`` of the ROI, as a band's must:
    a forward view's features lie along the horizon) or fill the block both ways
    (``EDGE_TO_EDGE`` of its width and of its height: a view textured all over). The
    largest block that moved; at equal sizes the topmost, then the leftmost.
    """
    cx, cy = cell_index(points, roi, STRIPS)
    cells = cy * STRIPS + cx
    cells_n = STRIPS * STRIPS
    n = np.bincount(cells[tracked], minlength=cells_n).reshape(STRIPS, STRIPS)
    still = np.bincount(cells[tracked & stayed], minlength=cells_n).reshape(STRIPS, STRIPS)
    moving = tracked & ~stayed
    width, height = max(1, roi.x1 - roi.x0), max(1, roi.y1 - roi.y0)
    k = _block_sums(n, _BLOCKS)
    moved = (k >= _STRIP_POINTS) & (_block_sums(still, _BLOCKS) <= STILL_SHARE * k)
    for r0, r1, c0, c1 in _BLOCKS[moved].tolist():
        block = (cy >= r0) & (cy < r1) & (cx >= c0) & (cx < c1)
        inside = block & moving
        xs, ys = points[inside, 0], points[inside, 1]
        if xs.shape[0] < _STRIP_POINTS:
            continue
        extent = (width * (c1 - c0) / STRIPS, height * (r1 - r0) / STRIPS)
        # The whole extent first: no percentile spread exceeds it, and it costs far less.
        if _reaches((float(np.ptp(xs)), float(np.ptp(ys))), (width, height), extent) and _reaches(
            (_spread(xs), _spread(ys)), (width, height), extent
        ):
            return np.asarray(block, np.bool_), extent
    return np.zeros(points.shape[0], np.bool_), (0.0, 0.0)


def scene_behind_parts(
    disp: F64Array,
    inlier: BoolArray,
    points: F32Array,
    window_disp: F64Array,
    roi: Roi,
    *,
    still_px: float,
    jitter_px: float,
    min_points: int,
    since: F64Array | None = None,
    age: npt.NDArray[np.int64] | None = None,
) -> View | None:
    """The view that moves, when RANSAC's still motion is the truck's parts framing it.

    ``disp``: this frame's tracked pairs' displacements (n x 2, px) and ``inlier``
    RANSAC's verdict on them; ``points``: this frame's points and ``window_disp`` their
    displacements over the window (NaN: not tracked so long). A view (else None) when the inliers'
    median displacement is under ``still_px``, RANSAC rejected ``REJECTED_SHARE`` of the
    pairs and at least ``min_points``, and for one of the bands (the moving strips,
    :func:`moving_strips`, or the middle rows or columns, :func:`bands`) or, failing
    those, a moving block against an edge (:func:`moving_block`):
    points that stayed within ``jitter_px`` of where the window began lie outside it (half
    as many as RANSAC's inliers, and ``min_points``), at least ``min_points`` points tracked
    over the window lie in it, and no more than ``STILL_SHARE`` of those stayed. Whether
    the scene's own motion spans that view is for the caller to check (:func:`scene_spans`).
    """
    n = disp.shape[0]
    rejected = int((~inlier).sum())
    if not inlier.any() or rejected < max(min_points, REJECTED_SHARE * n):
        return None
    lengths = np.hypot(disp[:, 0], disp[:, 1])
    if float(np.median(lengths[inlier])) >= still_px:
        return None
    full = np.isfinite(window_disp[:, 0])
    went = np.where(full, np.hypot(window_disp[:, 0], window_disp[:, 1]), np.inf)
    stayed = went < jitter_px
    need = max(min_points, 0.5 * int(inlier.sum()))
    # A strip says it moved on every point tracked two frames or more (``since``: each
    # point's displacement since it was first tracked in the window, over ``age`` frames):
    # a mover crossing a still scene hides the background behind it and uncovers it again,
    # so in the mover's rows the background beside it is seen for a frame or two only, and
    # still; only the mover's own points last the window there.
    if since is not None and age is not None:
        seen = age >= 2
        kept = seen & (np.hypot(since[:, 0], since[:, 1]) < jitter_px)
    else:
        seen, kept = full, stayed
    strip_rows, strip_cols = moving_strips(points, seen, kept, roi)
    grid_rows, grid_cols = bands(points, roi)
    across = _across(points, roi)

    def candidates() -> Iterator[View]:
        for band, (position, size) in zip(
            (strip_rows, strip_cols, grid_rows, grid_cols), (*across, *across), strict=True
        ):
            yield View(band, position, size, (0.0, 0.0))
        # Last, when no band framed the view: the view against the edges no part covers,
        # beside a pillar and above a hood, say.
        block, extent = moving_block(points, seen, kept, roi)
        yield View(block, None, 0, extent)

    for view in candidates():
        band = view.inside
        # The parts frame the view along two opposite edges: the band between them moves
        # from edge to edge, and what RANSAC's still motion stands on lies outside it
        # (half as many points as its inliers at least: without them, a mask already took
        # the parts out or a far field holds RANSAC). A car passing a standing truck fills
        # part of a band only: the background beside or above it stays put, or was hidden
        # a moment ago and is seen again (counted with ``seen`` and ``kept``).
        n_band = int((full & band).sum())
        if n_band < min_points or int((stayed & ~band).sum()) < need:
            continue
        n_seen = int((seen & band).sum())
        if int((kept & band).sum()) > STILL_SHARE * n_seen:
            continue
        # A block's spread was checked by moving_block: here only its count (size 0).
        position = view.across if view.across is not None else points[:, 0]
        if _edge_to_edge(position, band & seen & ~kept, view.size, min_points):
            return view
    return None
