"""What the detector says about one frame: the state, its statistics and how it got there."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = [
    "DetectorResult",
    "Latency",
    "MotionState",
    "Overlay",
    "Roi",
    "UnknownReason",
    "VehicleSignals",
]


class MotionState(str, enum.Enum):
    """The truck's motion as the camera sees it (paper section 3.4, plus ``unknown``)."""

    STATIC = "static"
    VIBRATION = "vibration"
    MOVING = "moving"
    UNKNOWN = "unknown"

    @property
    def standing(self) -> bool:
        """Static or vibration: the truck is not moving (unknown is neither)."""
        return self in (MotionState.STATIC, MotionState.VIBRATION)


class UnknownReason(str, enum.Enum):
    """Why a frame is ``unknown``; ``NONE`` on a valid frame.

    The camera-health reasons (``detector/health.py``): ``BAD_FRAME`` a blank (uniform) ROI,
    ``BLACK`` and ``SATURATED`` an ROI almost all at black or at white, ``FROZEN`` the same
    pixels as the frame before, ``TIME_BACKWARDS`` a frame time not after the one before,
    ``FRAME_GAP`` a frame time more than a few frame periods after the last frame of the
    window, ``RESOLUTION_CHANGE`` a frame of another size than the window's. ``SPREAD``:
    the trajectories disagree far beyond any cab shake (``decision.spread_max_px``).
    """

    NONE = ""
    WARMUP = "warmup"
    FEW_TRACKS = "few_tracks"
    LOW_TEXTURE = "low_texture"
    LIGHT_CHANGE = "light_change"
    BAD_FRAME = "bad_frame"
    BLACK = "black"
    SATURATED = "saturated"
    FROZEN = "frozen"
    TIME_BACKWARDS = "time_backwards"
    FRAME_GAP = "frame_gap"
    RESOLUTION_CHANGE = "resolution_change"
    SPREAD = "spread"


@dataclass(frozen=True, slots=True)
class Roi:
    """A region of interest in pixels: columns ``x0 <= x < x1``, rows ``y0 <= y < y1``."""

    x0: int
    y0: int
    x1: int
    y1: int

    @property
    def width(self) -> int:
        """Width in pixels."""
        return self.x1 - self.x0

    @property
    def height(self) -> int:
        """Height in pixels."""
        return self.y1 - self.y0

    def as_list(self) -> list[int]:
        """``[x0, y0, x1, y1]``, the JSON form."""
        return [self.x0, self.y0, self.x1, self.y1]


@dataclass(frozen=True, slots=True)
class VehicleSignals:
    """The newest vehicle signals at a frame's time, as far as they are known."""

    speed_kmh: float | None = None
    speed_source: str | None = None
    gear: int | None = None
    turn_signal: bool | None = None


@dataclass(frozen=True, slots=True)
class Latency:
    """Wall time per stage in milliseconds; never part of a digest."""

    enhance: float = 0.0
    roi: float = 0.0
    features: float = 0.0
    matching: float = 0.0
    tracks: float = 0.0
    statistics: float = 0.0
    decision: float = 0.0
    total: float = 0.0

    def as_dict(self) -> dict[str, float]:
        """Stage name to milliseconds."""
        return {
            "enhance": self.enhance,
            "roi": self.roi,
            "features": self.features,
            "matching": self.matching,
            "tracks": self.tracks,
            "statistics": self.statistics,
            "decision": self.decision,
            "total": self.total,
        }


FloatArray = npt.NDArray[np.float32]
BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True, slots=True, eq=False)
class Overlay:
    """Geometry for drawing: keypoints in full-frame pixels, inlier flags, live trajectories."""

    keypoints: FloatArray
    matched: FloatArray
    inlier: BoolArray
    track_ids: tuple[int, ...] = ()
    track_points: tuple[FloatArray, ...] = ()


@dataclass(frozen=True, slots=True)
class DetectorResult:
    """The detector's answer for one frame (the paper's figure 2 object, and more)."""

    frame: int
    log_time: int
    state: MotionState
    valid: bool
    reason: UnknownReason
    mean_displacement_px: float
    sigma_x_px: float
    sigma_y_px: float
    sigma_px: float
    keypoints: int
    matches: int
    inliers: int
    tracks: int
    full_tracks: int
    roi_px: Roi
    roi_profile: str
    roi_switched: bool
    clahe_clip: float
    contrast_threshold: float
    edge_threshold: float
    shake_px: float = 0.0
    last_motion_px: float = 0.0
    onset_excess_px: float = 0.0
    onset_envelope_px: float = 0.0
    window_motion_px: float = 0.0
    return_gap_px: float = 0.0
    returned: bool = False
    onset_held: bool = False
    latency: Latency = field(default_factory=Latency, compare=False)
    overlay: Overlay | None = field(default=None, compare=False, repr=False)

    def to_json(self) -> dict[str, Any]:
        """The JSON object of this result (schema: ``schemas/detector_result.schema.json``)."""
        return {
            "frame": self.frame,
            "log_time": self.log_time,
            "state": self.state.value,
            "valid": self.valid,
            "reason": self.reason.value,
            "mean_displacement_px": self.mean_displacement_px,
            "sigma_x_px": self.sigma_x_px,
            "sigma_y_px": self.sigma_y_px,
            "sigma_px": self.sigma_px,
            "shake_px": self.shake_px,
            "last_motion_px": self.last_motion_px,
            "onset_excess_px": self.onset_excess_px,
            "onset_envelope_px": self.onset_envelope_px,
            "window_motion_px": self.window_motion_px,
            "return_gap_px": self.return_gap_px,
            "returned": self.returned,
            "onset_held": self.onset_held,
            "keypoints": self.keypoints,
            "matches": self.matches,
            "inliers": self.inliers,
            "tracks": self.tracks,
            "full_tracks": self.full_tracks,
            "roi_px": self.roi_px.as_list(),
            "roi_profile": self.roi_profile,
            "roi_switched": self.roi_switched,
            "clahe_clip": self.clahe_clip,
            "contrast_threshold": self.contrast_threshold,
            "edge_threshold": self.edge_threshold,
            "latency_ms": self.latency.as_dict(),
        }
