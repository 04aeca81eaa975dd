"""Convert between the detector's result records and their protobuf messages."""

from __future__ import annotations

from types import MappingProxyType

from zsd_replay.detector.result import DetectorResult, Latency, MotionState, Roi, UnknownReason
from zsd_replay.errors import RecordingError
from zsd_replay.recording import messages as pb

__all__ = [
    "detector_result_from_proto",
    "detector_result_to_proto",
    "motion_state_from_proto",
    "motion_state_to_proto",
]

_STATE_TO_PB = MappingProxyType(
    {
        MotionState.STATIC: pb.MotionState.MOTION_STATE_STATIC,
        MotionState.VIBRATION: pb.MotionState.MOTION_STATE_VIBRATION,
        MotionState.MOVING: pb.MotionState.MOTION_STATE_MOVING,
        MotionState.UNKNOWN: pb.MotionState.MOTION_STATE_UNKNOWN,
    }
)
_STATE_FROM_PB = MappingProxyType({v: k for k, v in _STATE_TO_PB.items()})
_REASON_TO_PB = MappingProxyType(
    {
        UnknownReason.NONE: pb.UnknownReason.UNKNOWN_REASON_NONE,
        UnknownReason.WARMUP: pb.UnknownReason.UNKNOWN_REASON_WARMUP,
        UnknownReason.FEW_TRACKS: pb.UnknownReason.UNKNOWN_REASON_FEW_TRACKS,
        UnknownReason.LOW_TEXTURE: pb.UnknownReason.UNKNOWN_REASON_LOW_TEXTURE,
        UnknownReason.LIGHT_CHANGE: pb.UnknownReason.UNKNOWN_REASON_LIGHT_CHANGE,
        UnknownReason.BAD_FRAME: pb.UnknownReason.UNKNOWN_REASON_BAD_FRAME,
        UnknownReason.BLACK: pb.UnknownReason.UNKNOWN_REASON_BLACK,
        UnknownReason.SATURATED: pb.UnknownReason.UNKNOWN_REASON_SATURATED,
        UnknownReason.FROZEN: pb.UnknownReason.UNKNOWN_REASON_FROZEN,
        UnknownReason.TIME_BACKWARDS: pb.UnknownReason.UNKNOWN_REASON_TIME_BACKWARDS,
        UnknownReason.FRAME_GAP: pb.UnknownReason.UNKNOWN_REASON_FRAME_GAP,
        UnknownReason.RESOLUTION_CHANGE: pb.UnknownReason.UNKNOWN_REASON_RESOLUTION_CHANGE,
        UnknownReason.SPREAD: pb.UnknownReason.UNKNOWN_REASON_SPREAD,
    }
)
_REASON_FROM_PB = MappingProxyType({v: k for k, v in _REASON_TO_PB.items()})


def motion_state_to_proto(state: MotionState) -> pb.MotionState:
    """Return the protobuf enum value of ``state``."""
    return _STATE_TO_PB[state]


def motion_state_from_proto(value: int) -> MotionState:
    """Return the ``MotionState`` of a protobuf enum value; ``UNSPECIFIED`` is an error."""
    try:
        return _STATE_FROM_PB[value]  # type: ignore[index]
    except KeyError as err:
        raise RecordingError(
            f"motion state {value!r} is not static/vibration/moving/unknown"
        ) from err


def detector_result_to_proto(result: DetectorResult, *, timestamp: int) -> pb.DetectorResult:
    """Build the ``zsd.DetectorResult`` of ``result``; ``timestamp`` is the frame's device time."""
    roi = result.roi_px
    lat = result.latency
    return pb.DetectorResult(
        timestamp=timestamp,
        frame=result.frame,
        log_time=result.log_time,
        state=_STATE_TO_PB[result.state],
        valid=result.valid,
        reason=_REASON_TO_PB[result.reason],
        mean_displacement_px=result.mean_displacement_px,
        sigma_x_px=result.sigma_x_px,
        sigma_y_px=result.sigma_y_px,
        sigma_px=result.sigma_px,
        shake_px=result.shake_px,
        last_motion_px=result.last_motion_px,
        onset_excess_px=result.onset_excess_px,
        onset_envelope_px=result.onset_envelope_px,
        window_motion_px=result.window_motion_px,
        return_gap_px=result.return_gap_px,
        returned=result.returned,
        onset_held=result.onset_held,
        keypoints=result.keypoints,
        matches=result.matches,
        inliers=result.inliers,
        tracks=result.tracks,
        full_tracks=result.full_tracks,
        roi_px=pb.Roi(x0=roi.x0, y0=roi.y0, x1=roi.x1, y1=roi.y1),
        roi_profile=result.roi_profile,
        roi_switched=result.roi_switched,
        clahe_clip=result.clahe_clip,
        contrast_threshold=result.contrast_threshold,
        edge_threshold=result.edge_threshold,
        latency_ms=pb.Latency(**lat.as_dict()),
    )


def detector_result_from_proto(message: pb.DetectorResult) -> DetectorResult:
    """Rebuild the ``DetectorResult`` of a ``zsd.DetectorResult`` message (without overlay)."""
    reason = _REASON_FROM_PB.get(message.reason)
    if reason is None:
        raise RecordingError(f"unknown reason {message.reason!r} in a detector result")
    roi = message.roi_px
    lat = message.latency_ms
    return DetectorResult(
        frame=message.frame,
        log_time=message.log_time,
        state=motion_state_from_proto(message.state),
        valid=message.valid,
        reason=reason,
        mean_displacement_px=message.mean_displacement_px,
        sigma_x_px=message.sigma_x_px,
        sigma_y_px=message.sigma_y_px,
        sigma_px=message.sigma_px,
        shake_px=message.shake_px,
        last_motion_px=message.last_motion_px,
        onset_excess_px=message.onset_excess_px,
        onset_envelope_px=message.onset_envelope_px,
        window_motion_px=message.window_motion_px,
        return_gap_px=message.return_gap_px,
        returned=message.returned,
        onset_held=message.onset_held,
        keypoints=message.keypoints,
        matches=message.matches,
        inliers=message.inliers,
        tracks=message.tracks,
        full_tracks=message.full_tracks,
        roi_px=Roi(roi.x0, roi.y0, roi.x1, roi.y1),
        roi_profile=message.roi_profile,
        roi_switched=message.roi_switched,
        clahe_clip=message.clahe_clip,
        contrast_threshold=message.contrast_threshold,
        edge_threshold=message.edge_threshold,
        latency=Latency(
            enhance=lat.enhance,
            roi=lat.roi,
            features=lat.features,
            matching=lat.matching,
            tracks=lat.tracks,
            statistics=lat.statistics,
            decision=lat.decision,
            total=lat.total,
        ),
    )
