"""Detector results built by hand, for tests of what consumes them (gate, events, metrics)."""

from __future__ import annotations

from typing import Any

from zsd_replay.detector.result import DetectorResult, Latency, MotionState, Roi, UnknownReason

FRAME_NS = 40_000_000  # 25 fps
_MEAN_PX = {
    MotionState.STATIC: 0.05,
    MotionState.VIBRATION: 0.4,
    MotionState.MOVING: 3.0,
    MotionState.UNKNOWN: 0.0,
}


def make_result(
    state: MotionState,
    log_time: int = 0,
    *,
    valid: bool | None = None,
    reason: UnknownReason | None = None,
    frame: int | None = None,
    latency_ms: float = 0.0,
    **fields: Any,
) -> DetectorResult:
    """A plausible result saying ``state`` at ``log_time``; any field can be overridden.

    ``valid`` defaults to "not unknown"; an invalid result's ``reason`` to ``few_tracks``.
    """
    if valid is None:
        valid = state is not MotionState.UNKNOWN
    if reason is None:
        reason = UnknownReason.NONE if valid else UnknownReason.FEW_TRACKS
    values: dict[str, Any] = {
        "frame": log_time // FRAME_NS if frame is None else frame,
        "log_time": log_time,
        "state": state,
        "valid": valid,
        "reason": reason,
        "mean_displacement_px": _MEAN_PX[state],
        "sigma_x_px": 0.1,
        "sigma_y_px": 0.1,
        "sigma_px": 0.14,
        "keypoints": 500,
        "matches": 300,
        "inliers": 250,
        "tracks": 200,
        "full_tracks": 150,
        "roi_px": Roi(48, 12, 275, 216),
        "roi_profile": "default",
        "roi_switched": False,
        "clahe_clip": 2.0,
        "contrast_threshold": 0.04,
        "edge_threshold": 15.0,
        "latency": Latency(total=latency_ms),
    }
    values.update(fields)
    return DetectorResult(**values)
