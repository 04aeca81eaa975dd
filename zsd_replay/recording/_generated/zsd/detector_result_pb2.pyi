from zsd_replay.recording._generated.zsd import common_pb2 as _common_pb2
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class UnknownReason(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    UNKNOWN_REASON_NONE: _ClassVar[UnknownReason]
    UNKNOWN_REASON_WARMUP: _ClassVar[UnknownReason]
    UNKNOWN_REASON_FEW_TRACKS: _ClassVar[UnknownReason]
    UNKNOWN_REASON_LOW_TEXTURE: _ClassVar[UnknownReason]
    UNKNOWN_REASON_LIGHT_CHANGE: _ClassVar[UnknownReason]
    UNKNOWN_REASON_BAD_FRAME: _ClassVar[UnknownReason]
    UNKNOWN_REASON_BLACK: _ClassVar[UnknownReason]
    UNKNOWN_REASON_SATURATED: _ClassVar[UnknownReason]
    UNKNOWN_REASON_FROZEN: _ClassVar[UnknownReason]
    UNKNOWN_REASON_TIME_BACKWARDS: _ClassVar[UnknownReason]
    UNKNOWN_REASON_FRAME_GAP: _ClassVar[UnknownReason]
    UNKNOWN_REASON_RESOLUTION_CHANGE: _ClassVar[UnknownReason]
    UNKNOWN_REASON_SPREAD: _ClassVar[UnknownReason]
    UNKNOWN_REASON_UNRESOLVED: _ClassVar[UnknownReason]
UNKNOWN_REASON_NONE: UnknownReason
UNKNOWN_REASON_WARMUP: UnknownReason
UNKNOWN_REASON_FEW_TRACKS: UnknownReason
UNKNOWN_REASON_LOW_TEXTURE: UnknownReason
UNKNOWN_REASON_LIGHT_CHANGE: UnknownReason
UNKNOWN_REASON_BAD_FRAME: UnknownReason
UNKNOWN_REASON_BLACK: UnknownReason
UNKNOWN_REASON_SATURATED: UnknownReason
UNKNOWN_REASON_FROZEN: UnknownReason
UNKNOWN_REASON_TIME_BACKWARDS: UnknownReason
UNKNOWN_REASON_FRAME_GAP: UnknownReason
UNKNOWN_REASON_RESOLUTION_CHANGE: UnknownReason
UNKNOWN_REASON_SPREAD: UnknownReason
UNKNOWN_REASON_UNRESOLVED: UnknownReason

class Roi(_message.Message):
    __slots__ = ("x0", "y0", "x1", "y1")
    X0_FIELD_NUMBER: _ClassVar[int]
    Y0_FIELD_NUMBER: _ClassVar[int]
    X1_FIELD_NUMBER: _ClassVar[int]
    Y1_FIELD_NUMBER: _ClassVar[int]
    x0: int
    y0: int
    x1: int
    y1: int
    def __init__(self, x0: _Optional[int] = ..., y0: _Optional[int] = ..., x1: _Optional[int] = ..., y1: _Optional[int] = ...) -> None: ...

class Latency(_message.Message):
    __slots__ = ("enhance", "roi", "features", "matching", "tracks", "statistics", "decision", "total")
    ENHANCE_FIELD_NUMBER: _ClassVar[int]
    ROI_FIELD_NUMBER: _ClassVar[int]
    FEATURES_FIELD_NUMBER: _ClassVar[int]
    MATCHING_FIELD_NUMBER: _ClassVar[int]
    TRACKS_FIELD_NUMBER: _ClassVar[int]
    STATISTICS_FIELD_NUMBER: _ClassVar[int]
    DECISION_FIELD_NUMBER: _ClassVar[int]
    TOTAL_FIELD_NUMBER: _ClassVar[int]
    enhance: float
    roi: float
    features: float
    matching: float
    tracks: float
    statistics: float
    decision: float
    total: float
    def __init__(self, enhance: _Optional[float] = ..., roi: _Optional[float] = ..., features: _Optional[float] = ..., matching: _Optional[float] = ..., tracks: _Optional[float] = ..., statistics: _Optional[float] = ..., decision: _Optional[float] = ..., total: _Optional[float] = ...) -> None: ...

class Thresholds(_message.Message):
    __slots__ = ("mean", "sigma", "shake", "stuck", "per_interval", "onset", "onset_excess", "onset_envelope_share", "return_margin", "min_tracks", "steady_moving", "steady_without_tracks", "spread_max", "spread_state")
    MEAN_FIELD_NUMBER: _ClassVar[int]
    SIGMA_FIELD_NUMBER: _ClassVar[int]
    SHAKE_FIELD_NUMBER: _ClassVar[int]
    STUCK_FIELD_NUMBER: _ClassVar[int]
    PER_INTERVAL_FIELD_NUMBER: _ClassVar[int]
    ONSET_FIELD_NUMBER: _ClassVar[int]
    ONSET_EXCESS_FIELD_NUMBER: _ClassVar[int]
    ONSET_ENVELOPE_SHARE_FIELD_NUMBER: _ClassVar[int]
    RETURN_MARGIN_FIELD_NUMBER: _ClassVar[int]
    MIN_TRACKS_FIELD_NUMBER: _ClassVar[int]
    STEADY_MOVING_FIELD_NUMBER: _ClassVar[int]
    STEADY_WITHOUT_TRACKS_FIELD_NUMBER: _ClassVar[int]
    SPREAD_MAX_FIELD_NUMBER: _ClassVar[int]
    SPREAD_STATE_FIELD_NUMBER: _ClassVar[int]
    mean: float
    sigma: float
    shake: float
    stuck: float
    per_interval: float
    onset: float
    onset_excess: float
    onset_envelope_share: float
    return_margin: float
    min_tracks: int
    steady_moving: bool
    steady_without_tracks: bool
    spread_max: float
    spread_state: str
    def __init__(self, mean: _Optional[float] = ..., sigma: _Optional[float] = ..., shake: _Optional[float] = ..., stuck: _Optional[float] = ..., per_interval: _Optional[float] = ..., onset: _Optional[float] = ..., onset_excess: _Optional[float] = ..., onset_envelope_share: _Optional[float] = ..., return_margin: _Optional[float] = ..., min_tracks: _Optional[int] = ..., steady_moving: _Optional[bool] = ..., steady_without_tracks: _Optional[bool] = ..., spread_max: _Optional[float] = ..., spread_state: _Optional[str] = ...) -> None: ...

class DetectorResult(_message.Message):
    __slots__ = ("timestamp", "frame", "log_time", "state", "valid", "reason", "mean_displacement_px", "sigma_x_px", "sigma_y_px", "sigma_px", "shake_px", "keypoints", "matches", "inliers", "tracks", "full_tracks", "roi_px", "roi_profile", "roi_switched", "clahe_clip", "contrast_threshold", "edge_threshold", "latency_ms", "last_motion_px", "onset_excess_px", "onset_envelope_px", "window_motion_px", "return_gap_px", "returned", "onset_held", "thresholds")
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    FRAME_FIELD_NUMBER: _ClassVar[int]
    LOG_TIME_FIELD_NUMBER: _ClassVar[int]
    STATE_FIELD_NUMBER: _ClassVar[int]
    VALID_FIELD_NUMBER: _ClassVar[int]
    REASON_FIELD_NUMBER: _ClassVar[int]
    MEAN_DISPLACEMENT_PX_FIELD_NUMBER: _ClassVar[int]
    SIGMA_X_PX_FIELD_NUMBER: _ClassVar[int]
    SIGMA_Y_PX_FIELD_NUMBER: _ClassVar[int]
    SIGMA_PX_FIELD_NUMBER: _ClassVar[int]
    SHAKE_PX_FIELD_NUMBER: _ClassVar[int]
    KEYPOINTS_FIELD_NUMBER: _ClassVar[int]
    MATCHES_FIELD_NUMBER: _ClassVar[int]
    INLIERS_FIELD_NUMBER: _ClassVar[int]
    TRACKS_FIELD_NUMBER: _ClassVar[int]
    FULL_TRACKS_FIELD_NUMBER: _ClassVar[int]
    ROI_PX_FIELD_NUMBER: _ClassVar[int]
    ROI_PROFILE_FIELD_NUMBER: _ClassVar[int]
    ROI_SWITCHED_FIELD_NUMBER: _ClassVar[int]
    CLAHE_CLIP_FIELD_NUMBER: _ClassVar[int]
    CONTRAST_THRESHOLD_FIELD_NUMBER: _ClassVar[int]
    EDGE_THRESHOLD_FIELD_NUMBER: _ClassVar[int]
    LATENCY_MS_FIELD_NUMBER: _ClassVar[int]
    LAST_MOTION_PX_FIELD_NUMBER: _ClassVar[int]
    ONSET_EXCESS_PX_FIELD_NUMBER: _ClassVar[int]
    ONSET_ENVELOPE_PX_FIELD_NUMBER: _ClassVar[int]
    WINDOW_MOTION_PX_FIELD_NUMBER: _ClassVar[int]
    RETURN_GAP_PX_FIELD_NUMBER: _ClassVar[int]
    RETURNED_FIELD_NUMBER: _ClassVar[int]
    ONSET_HELD_FIELD_NUMBER: _ClassVar[int]
    THRESHOLDS_FIELD_NUMBER: _ClassVar[int]
    timestamp: int
    frame: int
    log_time: int
    state: _common_pb2.MotionState
    valid: bool
    reason: UnknownReason
    mean_displacement_px: float
    sigma_x_px: float
    sigma_y_px: float
    sigma_px: float
    shake_px: float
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
    latency_ms: Latency
    last_motion_px: float
    onset_excess_px: float
    onset_envelope_px: float
    window_motion_px: float
    return_gap_px: float
    returned: bool
    onset_held: bool
    thresholds: Thresholds
    def __init__(self, timestamp: _Optional[int] = ..., frame: _Optional[int] = ..., log_time: _Optional[int] = ..., state: _Optional[_Union[_common_pb2.MotionState, str]] = ..., valid: _Optional[bool] = ..., reason: _Optional[_Union[UnknownReason, str]] = ..., mean_displacement_px: _Optional[float] = ..., sigma_x_px: _Optional[float] = ..., sigma_y_px: _Optional[float] = ..., sigma_px: _Optional[float] = ..., shake_px: _Optional[float] = ..., keypoints: _Optional[int] = ..., matches: _Optional[int] = ..., inliers: _Optional[int] = ..., tracks: _Optional[int] = ..., full_tracks: _Optional[int] = ..., roi_px: _Optional[_Union[Roi, _Mapping]] = ..., roi_profile: _Optional[str] = ..., roi_switched: _Optional[bool] = ..., clahe_clip: _Optional[float] = ..., contrast_threshold: _Optional[float] = ..., edge_threshold: _Optional[float] = ..., latency_ms: _Optional[_Union[Latency, _Mapping]] = ..., last_motion_px: _Optional[float] = ..., onset_excess_px: _Optional[float] = ..., onset_envelope_px: _Optional[float] = ..., window_motion_px: _Optional[float] = ..., return_gap_px: _Optional[float] = ..., returned: _Optional[bool] = ..., onset_held: _Optional[bool] = ..., thresholds: _Optional[_Union[Thresholds, _Mapping]] = ...) -> None: ...
