"""A change of light against a mover's brightness (ours): where in the ROI the level jumped.

The default profile makes a window ``unknown`` when the ROI's mean brightness jumps by more
than ``decision.light_jump`` between frames: features and their matches do not survive a
sudden change of light. But a change of light (the sun from behind a cloud, a tunnel,
headlamps or street lights switching) changes the brightness all over the ROI, each part
by about the same factor, while a bright or dark car entering a standing truck's view
changes only the region it covers: on the simulator's world set a car filling a third of
a side camera's view moved the ROI's mean by more than 30 levels, and the standing frames
after it read ``unknown: light_change`` (65 of 2796 standing frames in traffic scenes).

So the jump counts as a change of light only when it is spread over the ROI: on a
``GRID`` x ``GRID`` grid of cell means, at least a share of the cells moved the same way
as the mean, each by more than ``CELL_SHARE`` of ``light_jump``. A gain of 0.5 on a cell
at grey level 30 moves it 15 levels, over the 7.5 that counts at ``light_jump`` 30; a cab
shake of 1.5 px moves a cell's mean by at most a couple of levels (a strong edge across
it), and a car covers the 5-8 cells of its own region, not 12.
"""

from __future__ import annotations

import cv2
import numpy as np
import numpy.typing as npt

from zsd_replay.detector.background import GRID  # the grid the background's spread is counted on

__all__ = ["CELL_SHARE", "GRID", "cell_levels", "light_changed"]

F64Array = npt.NDArray[np.float64]

CELL_SHARE = 0.25  # of light_jump: how far a cell's mean must move to count as changed


def cell_levels(image: npt.NDArray[np.uint8]) -> F64Array:
    """The mean grey level of each cell of a ``GRID`` x ``GRID`` grid over ``image``.

    The image is cut to a multiple of ``GRID`` (at most 3 rows and columns at its edges
    left out), so that ``cv2.resize`` with ``INTER_AREA`` takes its integer-factor path:
    the cells' exact means, about 35 us on the 352 px work image where any other size
    costs 260 us.
    """
    h, w = image.shape[0] // GRID * GRID, image.shape[1] // GRID * GRID
    if h == 0 or w == 0:
        return np.full((GRID, GRID), float(image.mean()) if image.size else 0.0)
    small = cv2.resize(image[:h, :w], (GRID, GRID), interpolation=cv2.INTER_AREA)
    return np.asarray(small, np.float64)


def light_changed(
    before: F64Array | None, after: F64Array, jump: float, light_jump: float, share: float
) -> bool:
    """Whether a jump of the ROI's mean level by ``jump`` is a change of light.

    ``before``, ``after``: the cell levels (:func:`cell_levels`) of the frames the jump is
    between. True when at least ``share`` of the cells moved the way the mean did by more
    than ``CELL_SHARE`` of ``light_jump``. Without the cells of the frame before, or with
    ``share`` 0, the mean's jump alone decides (the safe side: ``unknown``).
    """
    if share <= 0.0 or before is None or before.shape != after.shape:
        return True
    moved = (after - before) * (1.0 if jump >= 0.0 else -1.0)
    changed = int(np.count_nonzero(moved > CELL_SHARE * light_jump))
    return changed >= share * after.size
