"""What the detector says about one frame: the state, its statistics and how it got there."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

__all__ = [
    "RESULT_FIELDS",
    "DetectorResult",
    "Latency",
    "MotionState",
    "Overlay",
    "ResultField",
    "Roi",
    "Thresholds",
    "TrackBlock",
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

    The camera-health reasons (``detector/health.py``): ``BAD_FRAME`` a blank (uniform) ROI
    or an image that does not decode,
    ``BLACK`` and ``SATURATED`` an ROI almost all at black or at white, ``FROZEN`` the same
    pixels as the frame before, ``TIME_BACKWARDS`` a frame time not after the one before,
    ``FRAME_GAP`` a frame time more than a few frame periods after the last frame of the
    window, ``RESOLUTION_CHANGE`` a frame of another size than the window's. ``SPREAD``:
    the trajectories disagree far beyond any cab shake (``decision.spread_max_px``).
    ``UNRESOLVED``: a standing window on a camera that cannot tell standing from creeping
    (``decision.standing_resolvable`` false, written by ``calibrate``).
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
    UNRESOLVED = "unresolved"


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


@dataclass(frozen=True, slots=True)
class Thresholds:
    """The thresholds and rules one frame is decided on, in px at the frame's size and rate.

    The detector works them out per frame from the configuration, the frame's width and the
    window's frame rate (``decision.frame_thresholds``) and each result carries them, so
    whoever reads a result (the viewer, events, eval) sees the bars it was decided against.
    """

    mean: float
    sigma: float
    shake: float  # 0: the shake term is off
    stuck: float  # inliers moving less are left out of the global motion; 0: none are
    per_interval: float  # the mean threshold's share of one frame-to-frame interval
    onset: float  # the onset rule's threshold on the latest interval
    onset_excess: float  # past the envelope; 0: the onset rule is off
    onset_envelope_share: float  # and past this share of the envelope's extent
    return_margin: float | None  # a reversing window no further than this past: None, off
    min_tracks: int  # fewer full trajectories: unknown, or moving on steady global motion
    steady_moving: bool = False  # a steady one-way global motion is moving
    steady_without_tracks: bool = False  # ... also with fewer than min_tracks trajectories
    spread_max: float = 0.0  # a standing window spread wider is no cab shake; 0: off
    spread_state: str = "moving"  # what such a window is: moving or unknown
    # False: this camera cannot tell standing from creeping, a standing window is unknown.
    # Not carried into JSON or protobuf (the reason "unresolved" says it on the result).
    standing_resolvable: bool = True

    def onset_bar(self, envelope: float) -> float:
        """How far past an envelope of this extent (px) the onset rule asks the image to go."""
        return max(self.onset_excess, self.onset_envelope_share * envelope)

    def to_json(self) -> dict[str, Any]:
        """The JSON object of these thresholds."""
        return {
            "mean": self.mean,
            "sigma": self.sigma,
            "shake": self.shake,
            "stuck": self.stuck,
            "per_interval": self.per_interval,
            "onset": self.onset,
            "onset_excess": self.onset_excess,
            "onset_envelope_share": self.onset_envelope_share,
            "return_margin": self.return_margin,
            "min_tracks": self.min_tracks,
            "steady_moving": self.steady_moving,
            "steady_without_tracks": self.steady_without_tracks,
            "spread_max": self.spread_max,
            "spread_state": self.spread_state,
        }


FloatArray = npt.NDArray[np.float32]
BoolArray = npt.NDArray[np.bool_]


class TrackBlock(NamedTuple):
    """Trajectories as one array: row k's positions are its last ``lengths[k]``, oldest first."""

    lengths: npt.NDArray[np.intp]
    positions: FloatArray  # n x window x 2


@dataclass(frozen=True, slots=True, eq=False)
class Overlay:
    """Geometry for drawing: keypoints in full-frame pixels, inlier flags, live trajectories.

    ``track_block``, when the detector made the overlay, holds the same trajectories as
    ``track_points`` in one array, for writers that encode them all at once (the encoder
    prefers it: an overlay made with other ``track_points`` must leave it ``None``).
    """

    keypoints: FloatArray
    matched: FloatArray
    inlier: BoolArray
    track_ids: tuple[int, ...] = ()
    track_points: tuple[FloatArray, ...] = ()
    track_block: TrackBlock | None = None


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
    # What the frame was decided against; None only for results made by hand or read from
    # a file written before results carried them.
    thresholds: Thresholds | None = field(default=None, compare=False)
    latency: Latency = field(default_factory=Latency, compare=False)
    overlay: Overlay | None = field(default=None, compare=False, repr=False)

    def to_json(self) -> dict[str, Any]:
        """The JSON object of this result (schema: ``schemas/detector_result.schema.json``)."""
        return {f.name: f.json(self) for f in RESULT_FIELDS}


@dataclass(frozen=True, slots=True)
class ResultField:
    """One field of a result as the outputs see it: its JSON name, kind and comparison.

    ``RESULT_FIELDS`` is the one list of them: the JSON line, the digest (the ``digested``
    ones), the expected TSV's columns and the regression check's comparison (``tolerance``:
    how far a replay may move the value before the check fails, 0 exact) derive from it.
    """

    name: str
    kind: str  # int, float, bool, str, state, reason, roi, latency, thresholds
    tolerance: float = 0.0
    digested: bool = True
    attr: str = ""  # the DetectorResult attribute, when it is not ``name``

    def value(self, result: DetectorResult) -> Any:
        """The field's value on ``result``, as the dataclass holds it."""
        return getattr(result, self.attr or self.name)

    def json(self, result: DetectorResult) -> Any:
        """The field's value on ``result`` in its JSON form."""
        v = self.value(result)
        if self.kind in ("state", "reason"):
            return v.value
        if self.kind == "roi":
            return v.as_list()
        if self.kind == "latency":
            return v.as_dict()
        if self.kind == "thresholds":
            return None if v is None else v.to_json()
        return v


_PX = 1e-4  # pixel statistics: far below any threshold's margin, far above float noise
_ADAPT = 1e-5  # adaptive parameters: exact up to an expected file's 6 decimals

RESULT_FIELDS: tuple[ResultField, ...] = (
    ResultField("frame", "int"),
    ResultField("log_time", "int"),
    ResultField("state", "state"),
    ResultField("valid", "bool"),
    ResultField("reason", "reason"),
    ResultField("mean_displacement_px", "float", _PX),
    ResultField("sigma_x_px", "float", _PX),
    ResultField("sigma_y_px", "float", _PX),
    ResultField("sigma_px", "float", _PX),
    ResultField("shake_px", "float", _PX),
    ResultField("last_motion_px", "float", _PX),
    ResultField("onset_excess_px", "float", _PX),
    ResultField("onset_envelope_px", "float", _PX),
    ResultField("window_motion_px", "float", _PX),
    ResultField("return_gap_px", "float", _PX),
    ResultField("returned", "bool"),
    ResultField("onset_held", "bool"),
    ResultField("keypoints", "int"),
    ResultField("matches", "int"),
    ResultField("inliers", "int"),
    ResultField("tracks", "int"),
    ResultField("full_tracks", "int"),
    ResultField("roi_px", "roi"),
    ResultField("roi_profile", "str"),
    ResultField("roi_switched", "bool"),
    ResultField("clahe_clip", "float", _ADAPT),
    ResultField("contrast_threshold", "float", _ADAPT),
    ResultField("edge_threshold", "float", _ADAPT),
    # A function of the configuration (whose digest the results carry), the frame's width
    # and the window's frame rate: shown, not digested.
    ResultField("thresholds", "thresholds", digested=False),
    # They measure the machine, not the detector.
    ResultField("latency_ms", "latency", digested=False, attr="latency"),
)
"""Every field of a result's JSON form, in output order."""
