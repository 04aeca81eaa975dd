"""KNN matching with Lowe's ratio test and RANSAC verification (paper section 3.2)."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

__all__ = ["MatchResult", "knn_ratio_match", "match_frames", "ransac_inliers", "verify_matches"]

F32Array = npt.NDArray[np.float32]
I32Array = npt.NDArray[np.int32]
BoolArray = npt.NDArray[np.bool_]
F64Array = npt.NDArray[np.float64]

_MATCHER = cv2.BFMatcher(cv2.NORM_L2)


@dataclass(frozen=True, slots=True, eq=False)
class MatchResult:
    """Matches between the previous and the current frame's features, with RANSAC's verdict.

    ``prev_idx[i]`` and ``cur_idx[i]`` index the two feature sets; ``inlier[i]`` says
    whether the pair fits the global motion ``model`` (3 x 3, previous -> current).
    ``valid`` is false when there were too few matches to fit a model.
    """

    prev_idx: I32Array
    cur_idx: I32Array
    inlier: BoolArray
    model: F64Array | None
    valid: bool

    @property
    def matches(self) -> int:
        """How many matches passed the ratio test."""
        return int(self.prev_idx.shape[0])

    @property
    def inliers(self) -> int:
        """How many matches RANSAC kept."""
        return int(self.inlier.sum())

    @classmethod
    def none(cls) -> MatchResult:
        """No matches at all."""
        empty = np.zeros(0, np.int32)
        return cls(empty, empty.copy(), np.zeros(0, bool), None, False)


def knn_ratio_match(
    desc_prev: F32Array, desc_cur: F32Array, *, ratio: float = 0.75, k: int = 2
) -> tuple[I32Array, I32Array]:
    """Brute-force k-nearest matching (paper 3.2: k = 2) kept by Lowe's ratio test, one-to-one.

    The ratio test compares the two nearest neighbours, so ``k`` must be at least 2. When
    two previous features pick the same current one, the closer pair is kept, so a current
    keypoint never extends two trajectories.
    """
    if k < 2:
        raise ValueError(f"k = {k!r}: the ratio test needs the two nearest neighbours")
    if desc_prev.shape[0] < 2 or desc_cur.shape[0] < 2:
        empty = np.zeros(0, np.int32)
        return empty, empty.copy()
    pairs = _MATCHER.knnMatch(desc_prev, desc_cur, k=k)
    prev_idx: list[int] = []
    cur_idx: list[int] = []
    dist: list[float] = []
    for pair in pairs:
        if len(pair) >= 2 and pair[0].distance < ratio * pair[1].distance:
            prev_idx.append(pair[0].queryIdx)
            cur_idx.append(pair[0].trainIdx)
            dist.append(pair[0].distance)
    if not prev_idx:
        empty = np.zeros(0, np.int32)
        return empty, empty.copy()
    p = np.array(prev_idx, np.int32)
    c = np.array(cur_idx, np.int32)
    d = np.array(dist, np.float32)
    # Keep the closest match for each current feature; ties go to the lower previous index.
    order = np.lexsort((p, d, c))
    first = np.ones(order.shape[0], bool)
    first[1:] = c[order][1:] != c[order][:-1]
    keep = np.sort(order[first])
    return p[keep], c[keep]


def ransac_inliers(
    p_prev: F32Array,
    p_cur: F32Array,
    *,
    model: str = "homography",
    threshold_px: float = 1.0,
    max_iters: int = 2000,
    confidence: float = 0.995,
    seed: int = 0,
) -> tuple[F64Array | None, BoolArray]:
    """Fit the global motion previous -> current with RANSAC; the model and inlier flags.

    The road is a plane, so the camera's motion over it is a homography; ``affine`` is a
    cheaper, stiffer alternative. OpenCV's RNG is seeded before every fit so that the
    result is the same in any process and with any thread count.
    """
    n = p_prev.shape[0]
    need = 4 if model == "homography" else 3
    if n < need:
        return None, np.zeros(n, bool)
    cv2.setRNGSeed(seed)
    if model == "homography":
        m, mask = cv2.findHomography(
            p_prev, p_cur, cv2.RANSAC, threshold_px, maxIters=max_iters, confidence=confidence
        )
    else:
        a, mask = cv2.estimateAffine2D(
            p_prev,
            p_cur,
            method=cv2.RANSAC,
            ransacReprojThreshold=threshold_px,
            maxIters=max_iters,
            confidence=confidence,
            refineIters=10,
        )
        m = None if a is None else np.vstack([a, [0.0, 0.0, 1.0]])
    if m is None or mask is None:
        return None, np.zeros(n, bool)
    return np.asarray(m, np.float64), mask.ravel().astype(bool)


def match_frames(
    prev_points: F32Array,
    prev_desc: F32Array,
    cur_points: F32Array,
    cur_desc: F32Array,
    *,
    ratio: float = 0.75,
    k: int = 2,
    model: str = "homography",
    threshold_px: float = 1.0,
    max_iters: int = 2000,
    confidence: float = 0.995,
    seed: int = 0,
    min_matches: int = 8,
) -> MatchResult:
    """Match two frames' features and verify them against one global motion."""
    prev_idx, cur_idx = knn_ratio_match(prev_desc, cur_desc, ratio=ratio, k=k)
    return verify_matches(
        prev_points,
        cur_points,
        prev_idx,
        cur_idx,
        model=model,
        threshold_px=threshold_px,
        max_iters=max_iters,
        confidence=confidence,
        seed=seed,
        min_matches=min_matches,
    )


def verify_matches(
    prev_points: F32Array,
    cur_points: F32Array,
    prev_idx: I32Array,
    cur_idx: I32Array,
    *,
    model: str = "homography",
    threshold_px: float = 1.0,
    max_iters: int = 2000,
    confidence: float = 0.995,
    seed: int = 0,
    min_matches: int = 8,
) -> MatchResult:
    """Verify pairs found some other way (tracked points) against one global motion."""
    if prev_idx.shape[0] < min_matches:
        return MatchResult(prev_idx, cur_idx, np.zeros(prev_idx.shape[0], bool), None, False)
    h, inlier = ransac_inliers(
        prev_points[prev_idx],
        cur_points[cur_idx],
        model=model,
        threshold_px=threshold_px,
        max_iters=max_iters,
        confidence=confidence,
        seed=seed,
    )
    return MatchResult(prev_idx, cur_idx, inlier, h, h is not None)
