"""What a recording holds: topics, rates, gaps, camera-to-CAN offset and metadata."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from zsd_replay.recording import topics as topic_names
from zsd_replay.recording.messages import CanFrame
from zsd_replay.recording.metadata import RecordingMetadata
from zsd_replay.recording.reader import AttachmentInfo, ReadReport, RecordingReader

__all__ = ["GAP_FACTOR", "CameraCanOffset", "RecordingInfo", "TopicStats", "recording_info"]

GAP_FACTOR = 3.0
"""A gap is an interval longer than this many median periods."""

_CAN_SCHEMA = CanFrame.DESCRIPTOR.full_name
_EMPTY: npt.NDArray[np.int64] = np.empty(0, np.int64)


@dataclass(frozen=True, slots=True)
class TopicStats:
    """One topic's count, rate and gaps; times in integer nanoseconds."""

    topic: str
    schema_name: str
    message_encoding: str
    message_count: int
    first_log_time: int | None
    last_log_time: int | None
    rate_hz: float | None
    median_period_ns: int | None
    largest_gap_ns: int | None
    largest_gap_at: int | None
    """Log time of the message that ends the largest gap."""
    gaps: int
    """Intervals longer than ``GAP_FACTOR`` median periods."""


@dataclass(frozen=True, slots=True)
class CameraCanOffset:
    """How the camera's log times sit against the CAN frames' (camera minus CAN)."""

    camera_topic: str
    can_topic: str
    first_offset_ns: int
    """First camera log time minus first CAN log time."""
    median_nearest_offset_ns: int
    """Median over frames of (frame log time minus the nearest CAN frame's log time)."""


@dataclass(frozen=True, slots=True)
class RecordingInfo:
    """Everything ``zsd-replay info`` shows about one recording."""

    topics: tuple[TopicStats, ...]
    message_count: int
    start_time: int | None
    end_time: int | None
    duration_ns: int
    chunk_count: int
    library: str
    metadata: RecordingMetadata | None
    metadata_records: tuple[tuple[str, Mapping[str, str]], ...]
    attachments: tuple[AttachmentInfo, ...]
    camera_can: CameraCanOffset | None
    report: ReadReport
    damaged_attachments: tuple[str, ...] = ()
    """Attachments that fail their CRC: their content is not what was written."""


def _stats(topic: str, schema: str, encoding: str, times: npt.NDArray[np.int64]) -> TopicStats:
    count = len(times)
    if count == 0:
        return TopicStats(topic, schema, encoding, 0, None, None, None, None, None, None, 0)
    first, last = int(times[0]), int(times[-1])
    if count < 2:
        return TopicStats(topic, schema, encoding, 1, first, last, None, None, None, None, 0)
    diffs = np.diff(times)
    # The period between distinct times: two sources on one topic (CCVS1 and a bag's twist
    # on /vehicle/speed) share stamps, a median of 0 made every step a gap (audit).
    steps = diffs[diffs > 0]
    median = int(np.median(steps)) if len(steps) else 0
    worst = int(np.argmax(diffs))
    span = last - first
    return TopicStats(
        topic=topic,
        schema_name=schema,
        message_encoding=encoding,
        message_count=count,
        first_log_time=first,
        last_log_time=last,
        rate_hz=(count - 1) * 1e9 / span if span > 0 else None,
        median_period_ns=median,
        largest_gap_ns=int(diffs[worst]),
        largest_gap_at=int(times[worst + 1]),
        gaps=int(np.count_nonzero(steps > GAP_FACTOR * median)) if median else 0,
    )


def _nearest_offsets(
    camera: npt.NDArray[np.int64], can: npt.NDArray[np.int64]
) -> npt.NDArray[np.int64]:
    """For each camera time, camera minus the nearest CAN time (``can`` sorted, non-empty)."""
    right = np.clip(np.searchsorted(can, camera), 0, len(can) - 1)
    left = np.clip(right - 1, 0, len(can) - 1)
    to_left = camera - can[left]
    to_right = camera - can[right]
    return np.where(np.abs(to_left) <= np.abs(to_right), to_left, to_right)


def recording_info(reader: RecordingReader) -> RecordingInfo:
    """Compute topic statistics, gaps and the camera-to-CAN offset of a recording."""
    summary = reader.summary()
    times = reader.log_times()
    stats = tuple(
        _stats(
            t.topic, t.schema_name, t.message_encoding, times.get(t.topic, np.empty(0, np.int64))
        )
        for t in summary.topics
    )
    cameras = reader.camera_topics()
    camera = topic_names.CAMERA_IMAGE if topic_names.CAMERA_IMAGE in cameras else None
    camera = camera or (cameras[0] if cameras else None)
    can_topics = [t.topic for t in summary.topics if t.schema_name == _CAN_SCHEMA]
    can = topic_names.CAN_RAW if topic_names.CAN_RAW in can_topics else None
    can = can or (can_topics[0] if can_topics else None)
    offset = None
    if camera is not None and can is not None and len(times[camera]) and len(times[can]):
        cam_times, can_times = times[camera], times[can]
        offset = CameraCanOffset(
            camera_topic=camera,
            can_topic=can,
            first_offset_ns=int(cam_times[0] - can_times[0]),
            median_nearest_offset_ns=int(np.median(_nearest_offsets(cam_times, can_times))),
        )
    start, end = summary.start_time, summary.end_time
    return RecordingInfo(
        topics=stats,
        message_count=summary.message_count,
        start_time=start,
        end_time=end,
        duration_ns=(end - start) if start is not None and end is not None else 0,
        chunk_count=summary.chunk_count,
        library=summary.library,
        metadata=reader.metadata(),
        metadata_records=reader.metadata_records(),
        attachments=reader.attachments(),
        camera_can=offset,
        report=reader.report,
        damaged_attachments=reader.damaged_attachments(),
    )
