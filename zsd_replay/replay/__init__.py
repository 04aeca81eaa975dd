"""Deterministic replay of recordings through the detector, regression checks, fleet batch."""

from zsd_replay.replay.engine import (
    FrameStep,
    ReplayOptions,
    decode_image,
    replay_steps,
    resolve_camera_topic,
)
from zsd_replay.replay.session import FrameDifference, LiveComparison, ReplayReport, run_replay

__all__ = [
    "FrameDifference",
    "FrameStep",
    "LiveComparison",
    "ReplayOptions",
    "ReplayReport",
    "decode_image",
    "replay_steps",
    "resolve_camera_topic",
    "run_replay",
]
