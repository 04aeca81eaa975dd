"""Displacement statistics over the window (paper section 3.4) and our shake measure."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = [
    "WindowStats",
    "displacement_stats",
    "excursion",
    "global_motion",
    "never_moved",
    "onset_excess",
    "parallax_spread",
    "return_gap",
    "reverses",
    "shake_rms",
    "steady_motion",
]

F64Array = npt.NDArray[np.float64]

_MAD_TO_SIGMA = 1.4826  # MAD of a normal distribution times this is its standard deviation


@dataclass(frozen=True, slots=True)
class WindowStats:
    """Group displacement over the window: n trajectories, their mean and spread in px."""

    n: int
    mean_displacement: float
    sigma_x: float
    sigma_y: float
    sigma: float


def displacement_stats(
    disp: F64Array, *, method: str = "paper", combine: str = "max"
) -> WindowStats:
    """Statistics of the n x 2 start-to-end displacements of the full-window trajectories.

    ``paper``: the mean Euclidean displacement and the population (1/m) standard deviations
    of the x and y displacements (paper equations for sigma_x, sigma_y). ``robust``: the
    median displacement and 1.4826 x the median absolute deviation, so that a few outlying
    trajectories (a pedestrian RANSAC let through) do not inflate the spread. ``combine``
    joins sigma_x and sigma_y: ``max`` or ``norm``.
    """
    n = int(disp.shape[0])
    if n == 0:
        return WindowStats(0, 0.0, 0.0, 0.0, 0.0)
    lengths = np.hypot(disp[:, 0], disp[:, 1])
    if method == "robust":
        mean = float(np.median(lengths))
        med = np.median(disp, axis=0)
        spread = _MAD_TO_SIGMA * np.median(np.abs(disp - med), axis=0)
        sx, sy = float(spread[0]), float(spread[1])
    else:
        mean = float(lengths.mean())
        sx, sy = (float(v) for v in disp.std(axis=0))  # ddof=0: population, as the paper
    sigma = max(sx, sy) if combine == "max" else math.hypot(sx, sy)
    return WindowStats(n, mean, sx, sy, sigma)


def global_motion(prev: F64Array, cur: F64Array, stuck: float = 0.0) -> tuple[float, float]:
    """The frame-to-frame motion shared by the inliers: the median of their displacements.

    With ``stuck`` > 0 (px), inliers that moved less than ``stuck`` are left out while they
    are no more than half of them. Features stuck to the image (the block pattern of heavy
    compression, burned-in text, the truck's own body) stay put while the road creeps by
    under a pixel a frame; RANSAC keeps them, as they fit the road's motion within its
    threshold, and they pull the median toward 0. When most inliers are still, the image
    is still, and the median of them all says so.
    """
    if prev.shape[0] == 0:
        return (0.0, 0.0)
    disp = cur - prev
    if stuck > 0.0:
        moved = np.hypot(disp[:, 0], disp[:, 1]) >= stuck
        if 2 * int(moved.sum()) >= disp.shape[0]:
            disp = disp[moved]
    d = np.median(disp, axis=0)
    return (float(d[0]), float(d[1]))


def never_moved(
    paths: F64Array | Sequence[F64Array] | Sequence[Sequence[tuple[float, float]]], stuck: float
) -> npt.NDArray[np.bool_]:
    """For each trajectory (k x 2 positions, oldest first): it stayed within ``stuck`` px.

    A feature stuck to the image (burned-in text, the truck's body, a compression block)
    stays within its localisation noise of where it began, frame after frame; one on the
    road goes where the image goes, be it away (a drive) or to and fro (a cab shake).
    ``stuck`` is that noise's allowance (the detector passes twice ``decision.stuck_px``).
    """
    # Full-window trajectories all have the window's length (the detector hands them over
    # as one n x k x 2 array): one array operation.
    if isinstance(paths, np.ndarray) or (
        paths and len(paths[0]) and all(len(p) == len(paths[0]) for p in paths)
    ):
        a = np.asarray(paths, np.float64)
        if a.size == 0:
            return np.ones(a.shape[0], np.bool_)
        d = a - a[:, :1, :]
        return np.asarray((np.hypot(d[..., 0], d[..., 1]) < stuck).all(axis=1), np.bool_)
    out = np.zeros(len(paths), np.bool_)
    for i, path in enumerate(paths):
        p = np.asarray(path, np.float64)
        d = p - p[0] if len(p) else p
        out[i] = bool((np.hypot(d[:, 0], d[:, 1]) < stuck).all()) if len(p) else True
    return out


def parallax_spread(
    paths: F64Array | Sequence[F64Array] | Sequence[Sequence[tuple[float, float]]],
) -> float:
    """The spread of the trajectories' displacements that their start positions explain, px.

    Each full trajectory's start-to-end displacement is fitted (least squares) as an affine
    function of where it started; the RMS of the fitted field about its mean is the part
    of the spread that is parallax or expansion (near things move more, the image grows
    about where the camera goes), not localisation noise or a rigid shake. Fewer than 10
    trajectories: 0.
    """
    if not isinstance(paths, np.ndarray) and any(len(p) != len(paths[0]) for p in paths):
        return 0.0
    a = np.asarray(paths, np.float64)
    if a.ndim != 3 or a.shape[0] < 10 or a.shape[1] < 2:
        return 0.0
    start = a[:, 0, :]
    disp = a[:, -1, :] - start
    x = np.column_stack([start - start.mean(axis=0), np.ones(len(start))])
    coef, *_ = np.linalg.lstsq(x, disp, rcond=None)
    fitted = x[:, :2] @ coef[:2]  # the position-dependent part; the constant is the mean
    return float(np.sqrt((fitted**2).sum(axis=1).mean()))


def excursion(motions: Sequence[tuple[float, float]]) -> float:
    """How far the image got from where it was before these frame-to-frame motions, px."""
    if not motions:
        return 0.0
    p = np.cumsum(np.array(motions, np.float64), axis=0)
    return float(np.hypot(p[:, 0], p[:, 1]).max())


def path_extent(motions: Sequence[tuple[float, float]]) -> float:
    """The largest distance between two points of the image's path through ``motions``, px.

    The path starts where the image was before the first motion. A trajectory that moves
    with the image lies no further from its start at the window's end than two points of
    that path do from each other, give or take the tracker's noise.
    """
    if not motions:
        return 0.0
    p = np.vstack([np.zeros((1, 2)), np.cumsum(np.array(motions, np.float64), axis=0)])
    d = p[:, None, :] - p[None, :, :]
    return float(np.hypot(d[..., 0], d[..., 1]).max())


def shake_rms(motions: list[tuple[float, float]]) -> float:
    """RMS of the frame-to-frame global motions about their mean, in px.

    A rigid cab shake moves every feature together and back again: the spread across
    trajectories misses it, but the frame-to-frame motion oscillates. Standing still gives
    about 0; a steady drive gives a constant motion and so about 0 too.
    """
    if len(motions) < 2:
        return 0.0
    m = np.array(motions, np.float64)
    dev = m - m.mean(axis=0)
    return float(math.sqrt(float((dev**2).sum(axis=1).mean())))


def onset_excess(positions: Sequence[tuple[float, float]]) -> tuple[float, float, float]:
    """The latest frame-to-frame motion and how far it carried the image past its history.

    ``positions``: the image's position (the global motions summed, px), oldest first, the
    newest last. Returns, in px: the length of the latest motion; the excess, how much
    further the newest position lies along that motion than any earlier position did; and
    the envelope, the extent of the earlier positions along it. A cab shake swings back
    and forth inside the envelope it has already drawn, so its excess stays small beside
    the envelope; a truck pulling away leaves it at once, even out of a strong shake, a
    frame or more before the window's start-to-end mean says so. All 0 with fewer than
    two positions or no latest motion.
    """
    if len(positions) < 2:
        return (0.0, 0.0, 0.0)
    p = np.array(positions, np.float64)
    motion = p[-1] - p[-2]
    length = float(math.hypot(motion[0], motion[1]))
    if length == 0.0:
        return (0.0, 0.0, 0.0)
    along = p @ (motion / length)
    before = along[:-1]
    return (length, float(along[-1] - before.max()), float(before.max() - before.min()))


def reverses(motions: Sequence[tuple[float, float]]) -> bool:
    """Whether one of the frame-to-frame motions points against their sum (a swing back).

    A truck pulling away or driving moves the image one way; a cab shake swings it back
    and forth. False for no motions or a zero sum.
    """
    if not motions:
        return False
    m = np.array(motions, np.float64)
    total = m.sum(axis=0)
    if not total.any():
        return False
    return bool(((m @ total) < 0.0).any())


def return_gap(
    positions: Sequence[tuple[float, float]],
    motions: Sequence[tuple[float, float]],
    recent: int,
) -> float:
    """How far past where it was ``recent`` or more frames ago the image now lies, in px.

    ``positions``: the image's position (global motions summed, px), oldest first, newest
    last; ``motions``: the window's frame-to-frame global motions. Along the window's net
    motion (their sum), returns the newest position minus the furthest of the positions
    before the last ``recent`` ones (negative when the image is behind where it was). A cab
    shake keeps coming back, so its gap stays about 0 however far the window's ends lie
    apart; a truck moving at v px per frame is ``recent`` x v past where it was, less the
    shake's swing. 0 without a net motion or with too short a history.
    """
    if len(positions) <= recent or not motions:
        return 0.0
    total = np.array(motions, np.float64).sum(axis=0)
    size = float(math.hypot(total[0], total[1]))
    if size == 0.0:
        return 0.0
    along = np.array(positions, np.float64) @ (total / size)
    return float(along[-1] - along[:-recent].max())


def steady_motion(motions: Sequence[tuple[float, float]], per_interval: float) -> float:
    """The image's motion over the window when it moved steadily one way, else 0, in px.

    Steady: every frame-to-frame global motion is longer than ``per_interval`` and within
    60 degrees of their sum. The length of the sum is then how far the image moved. This
    needs no trajectory to last the whole window, so it still sees a truck creeping
    through a picture (heavy JPEG, say) where features live a frame or two; noise and
    shake point every which way and give 0.
    """
    if not motions:
        return 0.0
    m = np.array(motions, np.float64)
    total = m.sum(axis=0)
    size = float(math.hypot(total[0], total[1]))
    lengths = np.hypot(m[:, 0], m[:, 1])
    if size == 0.0 or not bool((lengths > per_interval).all()):
        return 0.0
    cosines = (m @ total) / (lengths * size)
    return size if bool((cosines > 0.5).all()) else 0.0
