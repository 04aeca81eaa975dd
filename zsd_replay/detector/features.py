"""SIFT keypoints and descriptors with self-adjusting thresholds (paper section 3.1)."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

__all__ = ["Features", "ThresholdAdapter", "detect_sift"]

F32Array = npt.NDArray[np.float32]


@dataclass(frozen=True, slots=True, eq=False)
class Features:
    """Keypoint positions (N x 2, frame pixels) and their SIFT descriptors (N x 128)."""

    points: F32Array
    descriptors: F32Array

    def __len__(self) -> int:
        return int(self.points.shape[0])

    @classmethod
    def empty(cls) -> Features:
        """No features."""
        return cls(np.zeros((0, 2), np.float32), np.zeros((0, 128), np.float32))


_SIFT_CACHE: dict[tuple[int, float, float], cv2.SIFT] = {}


def _sift(max_features: int, contrast: float, edge: float) -> cv2.SIFT:
    key = (max_features, contrast, edge)
    sift = _SIFT_CACHE.get(key)
    if sift is None:
        if len(_SIFT_CACHE) > 64:
            _SIFT_CACHE.clear()
        sift = cv2.SIFT_create(  # type: ignore[attr-defined]
            nfeatures=max_features, contrastThreshold=contrast, edgeThreshold=edge
        )
        _SIFT_CACHE[key] = sift
    return sift


def detect_sift(
    image: npt.NDArray[np.uint8],
    *,
    max_features: int = 1000,  # paper 3.1
    contrast_threshold: float = 0.04,  # paper 3.1
    edge_threshold: float = 15.0,  # paper 3.1
    offset: tuple[int, int] = (0, 0),
    scale: float = 1.0,
    keep: npt.NDArray[np.uint8] | None = None,
) -> Features:
    """SIFT on ``image``; positions are divided by ``scale`` and shifted by ``offset``.

    ``scale`` is how much the image was shrunk from the frame, ``offset`` the ROI's corner,
    so the positions returned are in full-frame pixels. ``keep`` (the image's size, 0 on
    the vehicle's mask) limits where keypoints are found.

    Keypoints are put in a fixed order (strongest first, ties by position) so that the
    result never depends on how OpenCV's threads happened to interleave.
    """
    sift = _sift(max_features, contrast_threshold, edge_threshold)
    keypoints, descriptors = sift.detectAndCompute(image, keep)
    if not keypoints or descriptors is None:
        return Features.empty()
    pts = np.array([kp.pt for kp in keypoints], dtype=np.float32)
    response = np.array([kp.response for kp in keypoints], dtype=np.float32)
    order = np.lexsort((pts[:, 0], pts[:, 1], -response))
    pts = pts[order]
    if scale != 1.0:
        # A pixel centre at i in the shrunk image lies at (i + 0.5) / scale - 0.5 in the frame.
        pts = (pts + np.float32(0.5)) / np.float32(scale) - np.float32(0.5)
    pts = pts + np.array(offset, dtype=np.float32)
    return Features(np.ascontiguousarray(pts), np.ascontiguousarray(descriptors[order]))


class ThresholdAdapter:
    """Keeps the SIFT feature count inside a band by relaxing or restoring the thresholds.

    The paper adjusts its thresholds under blur, noise and uneven light, without a rule.
    Ours works in steps: when a frame yields fewer than ``target_min`` features, the next
    frame uses one relax step more (contrast threshold times ``relax_factor``, edge
    threshold divided by it, so weaker and more edge-like points are kept); when it yields
    the full ``max_features``, one step less. Step 0 is the configured thresholds.
    """

    def __init__(
        self,
        *,
        contrast_threshold: float = 0.04,
        edge_threshold: float = 15.0,
        max_features: int = 1000,
        target_min: int = 300,
        relax_factor: float = 0.7,
        max_relax: int = 4,
        enabled: bool = True,
    ) -> None:
        self._contrast = contrast_threshold
        self._edge = edge_threshold
        self._max_features = max_features
        self._target_min = target_min
        self._factor = relax_factor
        self._max_relax = max_relax if enabled else 0
        self.level = 0

    @property
    def thresholds(self) -> tuple[float, float]:
        """The (contrast, edge) thresholds for the next frame."""
        scale = self._factor**self.level
        return self._contrast * scale, self._edge / scale

    def update(self, count: int) -> None:
        """Take the feature count of the frame just processed."""
        if count < self._target_min and self.level < self._max_relax:
            self.level += 1
        elif count >= self._max_features and self.level > 0:
            self.level -= 1

    def reset(self) -> None:
        """Back to the configured thresholds."""
        self.level = 0
