"""Run the detector over a frame source, streaming each result to a sink."""

from __future__ import annotations

import json
from collections.abc import Callable

from zsd_replay.detector import ZeroSpeedDetector
from zsd_replay.results import ResultSummary, SummaryBuilder
from zsd_replay.sources.video import FrameSource

__all__ = ["detect_video"]


def detect_video(
    source: FrameSource,
    detector: ZeroSpeedDetector,
    write_line: Callable[[str], object] | None = None,
    *,
    on_frame: Callable[[int], None] | None = None,
) -> ResultSummary:
    """Feed every frame of ``source`` to ``detector``; each result's JSON to ``write_line``."""
    builder = SummaryBuilder()
    for frame in source.frames():
        result = detector.process(frame.image, frame.log_time)
        builder.add(result)
        if write_line is not None:
            write_line(json.dumps(result.to_json(), separators=(",", ":")))
        if on_frame is not None:
            on_frame(frame.index)
    return builder.finish()
