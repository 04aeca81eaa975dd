"""Convert between the detector's result records and their protobuf messages."""

from __future__ import annotations

from types import MappingProxyType

from zsd_replay.detector.result import (
    RESULT_FIELDS,
    DetectorResult,
    Latency,
    MotionState,
    Roi,
    Thresholds,
    UnknownReason,
)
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
        UnknownReason.UNRESOLVED: pb.UnknownReason.UNKNOWN_REASON_UNRESOLVED,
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


def _thresholds_to_proto(th: Thresholds) -> pb.Thresholds:
    values = th.to_json()
    if values["return_margin"] is None:
        del values["return_margin"]
    return pb.Thresholds(**values)


def _thresholds_from_proto(m: pb.Thresholds) -> Thresholds:
    return Thresholds(
        mean=m.mean,
        sigma=m.sigma,
        shake=m.shake,
        stuck=m.stuck,
        per_interval=m.per_interval,
        onset=m.onset,
        onset_excess=m.onset_excess,
        onset_envelope_share=m.onset_envelope_share,
        return_margin=m.return_margin if m.HasField("return_margin") else None,
        min_tracks=m.min_tracks,
        steady_moving=m.steady_moving,
        steady_without_tracks=m.steady_without_tracks,
        spread_max=m.spread_max,
        spread_state=m.spread_state or "moving",
    )


# Fields whose protobuf form is not the value itself; every other field of RESULT_FIELDS is
# a scalar of the same name in zsd.DetectorResult.
_SPECIAL = frozenset({"state", "reason", "roi", "latency", "thresholds"})
_SCALARS = tuple(f for f in RESULT_FIELDS if f.kind not in _SPECIAL)


def detector_result_to_proto(result: DetectorResult, *, timestamp: int) -> pb.DetectorResult:
    """Build the ``zsd.DetectorResult`` of ``result``; ``timestamp`` is the frame's device time."""
    roi = result.roi_px
    message = pb.DetectorResult(
        timestamp=timestamp,
        state=_STATE_TO_PB[result.state],
        reason=_REASON_TO_PB[result.reason],
        roi_px=pb.Roi(x0=roi.x0, y0=roi.y0, x1=roi.x1, y1=roi.y1),
        latency_ms=pb.Latency(**result.latency.as_dict()),
        **{f.name: f.value(result) for f in _SCALARS},
    )
    if result.thresholds is not None:
        message.thresholds.CopyFrom(_thresholds_to_proto(result.thresholds))
    return message


def detector_result_from_proto(message: pb.DetectorResult) -> DetectorResult:
    """Rebuild the ``DetectorResult`` of a ``zsd.DetectorResult`` message (without overlay)."""
    reason = _REASON_FROM_PB.get(message.reason)
    if reason is None:
        raise RecordingError(f"unknown reason {message.reason!r} in a detector result")
    roi = message.roi_px
    lat = message.latency_ms
    return DetectorResult(
        state=motion_state_from_proto(message.state),
        reason=reason,
        roi_px=Roi(roi.x0, roi.y0, roi.x1, roi.y1),
        thresholds=(
            _thresholds_from_proto(message.thresholds) if message.HasField("thresholds") else None
        ),
        latency=Latency(**{k: getattr(lat, k) for k in Latency().as_dict()}),
        **{f.attr or f.name: getattr(message, f.name) for f in _SCALARS},
    )
