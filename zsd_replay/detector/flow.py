"""Pyramidal Lucas-Kanade tracking between frames, seeded with Shi-Tomasi corners (ours).

The paper detects SIFT on every frame and matches it by KNN (sections 3.1-3.2). Extending a
trajectory needs only where each point went, which pyramidal Lucas-Kanade measures to a
few hundredths of a pixel at a fraction of SIFT's cost; corners are detected anew only to
replace the points lost. Everything here works in the pixels of the work image (the ROI,
shrunk); the detector maps positions to full-frame pixels.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

__all__ = [
    "PointTracker",
    "detect_corners",
    "fb_allowance",
    "normalise",
    "to_frame",
    "track_with_allowance",
]

F32Array = npt.NDArray[np.float32]
I32Array = npt.NDArray[np.int32]
U8Array = npt.NDArray[np.uint8]
BoolArray = npt.NDArray[np.bool_]

# At most 30 iterations or a step under 0.01 px: OpenCV's usual stop, below the 0.1 px
# that the spread and shake thresholds (0.30 px, 0.12 px) need resolved.
_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 30, 0.01)


def detect_corners(
    image: U8Array,
    existing: F32Array,
    *,
    max_corners: int,
    quality: float = 0.01,
    min_distance_px: float = 7.0,
    block_px: int = 5,
    keep: U8Array | None = None,
) -> F32Array:
    """Shi-Tomasi corners of ``image`` at least ``min_distance_px`` from ``existing`` points.

    Only where ``keep`` (the image's size) is non-zero, when given: the vehicle's mask.
    Returned strongest first, ties by position, so that the order never depends on how
    OpenCV's threads interleaved.
    """
    if max_corners <= 0:
        return np.zeros((0, 2), np.float32)
    mask = np.full(image.shape, 255, np.uint8) if keep is None else keep.copy()
    radius = max(1, round(min_distance_px))
    for x, y in np.rint(existing).astype(np.int32):
        cv2.circle(mask, (int(x), int(y)), radius, 0, -1)
    found = cv2.goodFeaturesToTrack(
        image,
        maxCorners=max_corners,
        qualityLevel=quality,
        minDistance=min_distance_px,
        mask=mask,
        blockSize=block_px,
    )
    if found is None:
        return np.zeros((0, 2), np.float32)
    # goodFeaturesToTrack already sorts by corner strength; its corners sit on whole pixels.
    return np.ascontiguousarray(found.reshape(-1, 2), dtype=np.float32)


# The lower quartile of a Rayleigh distribution is 0.7585 times its scale: the miss of a
# backward track whose error is image noise (a 2-D Gaussian) is Rayleigh distributed.
_RAYLEIGH_Q25 = float(np.sqrt(-2.0 * np.log(0.75)))

# Fewer converged points than this give no reliable quartile: the fixed allowance holds.
_MIN_NOISE_POINTS = 20


def fb_allowance(
    fb: npt.NDArray[np.floating[Any]],
    *,
    fb_max_px: float,
    noise_factor: float = 0.0,
    noisy_max_px: float = 0.0,
) -> float:
    """How far a backward track may land from its start in this frame, in work pixels.

    ``fb`` holds the misses of the points that converged both ways. On a noisy image
    (night gain, rain) every point misses by the noise's share of Lucas-Kanade's error, a
    Rayleigh distribution whose scale the lower quartile measures: failures (occlusions, a
    rain streak across the point, repeated texture) miss by pixels and move the lower
    quartile little while most points track (a quarter failed: it is the tracked points'
    third, 0.90 scales instead of 0.76). A point is then kept within ``noise_factor``
    scales (1.5: two thirds of the noise-only misses), never below ``fb_max_px`` (still
    texture) and never above ``noisy_max_px`` (what tracking error a trajectory may
    carry). A lower quartile beyond ``noisy_max_px`` measures failures, not noise: the
    fixed ``fb_max_px`` then. ``noise_factor = 0`` keeps the fixed ``fb_max_px``.
    """
    if noise_factor <= 0.0 or fb.shape[0] < _MIN_NOISE_POINTS:
        return fb_max_px
    # The order statistic, not np.percentile: the same quartile at a twentieth of the cost.
    k = fb.shape[0] // 4
    quartile = float(np.partition(fb, k)[k])
    if quartile > noisy_max_px:
        # Three quarters of the points failed (a vehicle passing close fills the view):
        # the quartile measures the failures, not the noise.
        return fb_max_px
    scale = quartile / _RAYLEIGH_Q25
    return min(max(fb_max_px, noise_factor * scale), max(fb_max_px, noisy_max_px))


def track_with_allowance(
    prev: U8Array,
    cur: U8Array,
    points: F32Array,
    *,
    win_px: int = 13,
    levels: int = 3,
    fb_max_px: float = 0.5,
    fb_noise_factor: float = 0.0,
    fb_noisy_max_px: float = 0.0,
) -> tuple[F32Array, BoolArray, float]:
    """Where each of ``points`` in ``prev`` lies in ``cur``, whether to trust it, the allowance.

    The allowance is the backward check's this frame (px).

    A point is kept when Lucas-Kanade converged both ways, the backward track lands within
    the frame's allowance of where it started (occlusions, repeated texture and the
    image's edge fail this; :func:`fb_allowance`: ``fb_max_px``, raised with the image's
    noise up to ``fb_noisy_max_px`` when ``fb_noise_factor`` is set), and it stays inside
    the image.
    """
    n = points.shape[0]
    if n == 0:
        return np.zeros((0, 2), np.float32), np.zeros(0, bool), fb_max_px
    p0 = points.reshape(-1, 1, 2)
    win = (win_px, win_px)
    p1, st1, _ = cv2.calcOpticalFlowPyrLK(
        prev, cur, p0, None, winSize=win, maxLevel=levels, criteria=_CRITERIA
    )
    back, st2, _ = cv2.calcOpticalFlowPyrLK(
        cur, prev, p1, None, winSize=win, maxLevel=levels, criteria=_CRITERIA
    )
    nxt = np.asarray(p1, np.float32).reshape(-1, 2)
    fb = np.hypot(*(np.asarray(back, np.float32).reshape(-1, 2) - points).T)
    h, w = cur.shape
    inside = (nxt[:, 0] >= 0) & (nxt[:, 0] <= w - 1) & (nxt[:, 1] >= 0) & (nxt[:, 1] <= h - 1)
    converged = (st1.ravel() == 1) & (st2.ravel() == 1) & inside
    allowance = fb_allowance(
        fb[converged],
        fb_max_px=fb_max_px,
        noise_factor=fb_noise_factor,
        noisy_max_px=fb_noisy_max_px,
    )
    return nxt, converged & (fb <= allowance), allowance


def normalise(image: U8Array, *, target_std: float = 48.0) -> U8Array:
    """``image`` under one gain and offset: grey levels of mean 128 and std ``target_std``.

    A flicker or a change of exposure scales the whole frame; undoing it keeps
    Lucas-Kanade's constant brightness without CLAHE's pattern fixed to the image.
    """
    mean, std = cv2.meanStdDev(image)
    m, s = float(mean[0, 0]), float(std[0, 0])
    gain = target_std / s if s > 1e-6 else 1.0
    return np.asarray(cv2.convertScaleAbs(image, alpha=gain, beta=128.0 - gain * m), np.uint8)


def to_frame(points: F32Array, *, offset: tuple[int, int], scale: float) -> F32Array:
    """Work-image positions to full-frame pixels, as ``detect_sift`` maps its keypoints.

    ``offset`` is the ROI's corner, ``scale`` how much the ROI was shrunk.
    """
    pts = points
    if scale != 1.0:
        # A pixel centre at i in the shrunk image lies at (i + 0.5) / scale - 0.5 in the frame.
        pts = (pts + np.float32(0.5)) / np.float32(scale) - np.float32(0.5)
    return np.ascontiguousarray(pts + np.array(offset, dtype=np.float32), dtype=np.float32)


class PointTracker:
    """Carries points from frame to frame with Lucas-Kanade; tops them up with corners.

    Each :meth:`step` tracks the last frame's points into the new image, keeps those that
    pass :func:`track_with_allowance`, and detects new corners away from them when fewer than
    ``redetect_below`` remain or ``redetect_every`` frames have passed since the last
    detection. A new ``key`` (another ROI or work size) starts over: positions in two
    different crops cannot be compared.
    """

    def __init__(
        self,
        *,
        max_points: int = 400,
        quality: float = 0.01,
        min_distance_px: float = 7.0,
        block_px: int = 5,
        win_px: int = 13,
        levels: int = 3,
        fb_max_px: float = 0.5,
        fb_noise_factor: float = 0.0,
        fb_noisy_max_px: float = 0.0,
        redetect_every: int = 5,
        redetect_below: int = 300,
    ) -> None:
        self.max_points = max_points
        self.quality = quality
        self.min_distance_px = min_distance_px
        self.block_px = block_px
        self.win_px = win_px
        self.levels = levels
        self.fb_max_px = fb_max_px
        self.fb_noise_factor = fb_noise_factor
        self.fb_noisy_max_px = fb_noisy_max_px
        self.redetect_every = redetect_every
        self.redetect_below = redetect_below
        self.reset()

    def reset(self) -> None:
        """Forget the last frame."""
        self._image: U8Array | None = None
        self._points: F32Array = np.zeros((0, 2), np.float32)
        self._key: Hashable = None
        self._since_detect = 0
        # Whether the last step's backward check was widened by the image's noise.
        self.noise_limited = False

    def step(
        self,
        image: U8Array,
        key: Hashable,
        corners_in: U8Array | Callable[[], U8Array] | None = None,
        keep: U8Array | None = None,
    ) -> tuple[F32Array, I32Array, I32Array]:
        """Track into ``image``: this frame's points and the pairs ``prev_idx -> cur_idx``.

        The points tracked from the last frame come first, in their old order, so that
        ``cur_idx`` is ``0, 1, ...``; the new corners follow, found in ``corners_in`` (an
        image of the same size, ``image`` itself by default; or a function that makes it,
        called only on a frame that looks for corners). With ``keep`` (the image's size, 0
        where the vehicle's mask lies) no corner is found in the mask and a point tracked
        into it is dropped: the scene there is hidden behind the vehicle's body.
        """
        prev_idx = np.zeros(0, np.int32)
        tracked = np.zeros((0, 2), np.float32)
        self.noise_limited = False
        if self._image is not None and self._key == key and self._points.shape[0]:
            nxt, ok, allowance = track_with_allowance(
                self._image,
                image,
                self._points,
                win_px=self.win_px,
                levels=self.levels,
                fb_max_px=self.fb_max_px,
                fb_noise_factor=self.fb_noise_factor,
                fb_noisy_max_px=self.fb_noisy_max_px,
            )
            self.noise_limited = allowance > self.fb_max_px
            if keep is not None:
                ix = np.clip(np.rint(nxt[:, 0]).astype(np.int32), 0, keep.shape[1] - 1)
                iy = np.clip(np.rint(nxt[:, 1]).astype(np.int32), 0, keep.shape[0] - 1)
                ok &= keep[iy, ix] > 0
            prev_idx = np.flatnonzero(ok).astype(np.int32)
            tracked = nxt[ok]
        else:
            self._since_detect = self.redetect_every
        self._since_detect += 1
        points = tracked
        due = self._since_detect >= self.redetect_every
        if tracked.shape[0] < self.redetect_below or due:
            source = corners_in() if callable(corners_in) else corners_in
            new = detect_corners(
                image if source is None else source,
                tracked,
                max_corners=self.max_points - tracked.shape[0],
                quality=self.quality,
                min_distance_px=self.min_distance_px,
                block_px=self.block_px,
                keep=keep,
            )
            points = np.concatenate([tracked, new]) if new.shape[0] else tracked
            self._since_detect = 0
        # A view (of the caller's frame, say) could change under us before the next step.
        self._image = image if image.flags.owndata else image.copy()
        self._points = points
        self._key = key
        return points, prev_idx, np.arange(prev_idx.shape[0], dtype=np.int32)
