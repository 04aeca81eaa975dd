"""The input side of replay: a recording's camera and vehicle streams, and stored results.

A live replay (:func:`zsd_replay.replay.engine.replay_steps`) and a results file read back
(:func:`steps_from_results`) yield the same :class:`~zsd_replay.replay.engine.FrameStep`
for each frame, with the vehicle speed joined to it by the one speed join
(:class:`~zsd_replay.recording.records.SpeedJoin`). The AEBS1 and XBR series are read here
too, as typed records, and so are the labels
(:func:`~zsd_replay.recording.records.read_labels`).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import replace

import numpy as np
from foxglove_schemas_protobuf.ImageAnnotations_pb2 import ImageAnnotations
from foxglove_schemas_protobuf.PointsAnnotation_pb2 import PointsAnnotation

from zsd_replay.detector.result import Overlay
from zsd_replay.recording import RecordedMessage, RecordingReader
from zsd_replay.recording import topics as t
from zsd_replay.recording.records import (
    AebSample,
    ResultRecord,
    SpeedSample,
    SpeedSeries,
    XbrSample,
    decode,
    present,
)
from zsd_replay.replay.engine import FrameStep, ReplayOptions, signals_of

__all__ = ["overlay_from_annotations", "steps_from_results", "vehicle_series"]


def overlay_from_annotations(message: ImageAnnotations) -> Overlay:
    """The overlay geometry written as ``foxglove.ImageAnnotations`` by a replay, read back.

    Points are the matched keypoints (green inliers, red outliers: the colour tells which);
    line strips are the trajectories; the ROI's line loop is left out (the result has it).
    """
    matched: list[tuple[float, float]] = []
    inlier: list[bool] = []
    tracks: list[np.ndarray] = []
    for ann in message.points:
        if ann.type == PointsAnnotation.POINTS:
            colours = list(ann.outline_colors)
            for i, p in enumerate(ann.points):
                matched.append((p.x, p.y))
                c = colours[i] if i < len(colours) else ann.outline_color
                inlier.append(c.g > c.r)
        elif ann.type == PointsAnnotation.LINE_STRIP:
            tracks.append(np.array([(p.x, p.y) for p in ann.points], np.float32).reshape(-1, 2))
    points = np.array(matched, np.float32).reshape(-1, 2)
    return Overlay(
        keypoints=points,
        matched=points,
        inlier=np.array(inlier, np.bool_),
        track_points=tuple(tracks),
    )


def vehicle_series(
    reader: RecordingReader, start: int | None, end: int | None
) -> tuple[list[AebSample], list[XbrSample]]:
    """The AEBS1 states and XBR messages of the recording inside ``[start, end)``."""
    aeb: list[AebSample] = []
    xbr: list[XbrSample] = []
    wanted = present(reader, t.AEB_STATE, t.BRAKE_REQUEST)
    if not wanted:
        return aeb, xbr
    for msg in reader.messages(wanted, start, end):
        record = decode(msg)
        if isinstance(record, AebSample):
            aeb.append(record)
        elif isinstance(record, XbrSample):
            xbr.append(record)
    return aeb, xbr


def steps_from_results(
    reader: RecordingReader, camera: str, options: ReplayOptions, speeds: Sequence[SpeedSample]
) -> Iterator[FrameStep]:
    """Frames of a results file: image, result and overlay joined on their log time.

    A replay writes the image, then the result, then its annotations, all at the frame's
    log time; a frame is complete when its annotations come or a later message does.
    ``speeds`` are the file's speed samples from its start, in time order.
    """
    speed_at = SpeedSeries(speeds, options.speed_stale_ns)
    wanted = [camera, t.CAMERA_ANNOTATIONS, t.DETECTOR_RESULT]
    image: RecordedMessage | None = None
    pending: FrameStep | None = None
    index = 0
    for msg in reader.messages(wanted, options.start, options.end):
        if pending is not None and msg.log_time > pending.log_time:
            yield pending
            pending = None
        if msg.topic == camera:
            image = msg
        elif msg.topic == t.CAMERA_ANNOTATIONS:
            if msg.schema_name != t.SCHEMA_BY_TOPIC[t.CAMERA_ANNOTATIONS] or pending is None:
                continue
            overlaid = replace(pending.result, overlay=overlay_from_annotations(msg.message))
            yield replace(pending, result=overlaid)
            pending = None
        else:
            record = decode(msg)
            if not isinstance(record, ResultRecord):
                continue
            speed = speed_at.at(msg.log_time)
            frame = image if image is not None and image.log_time == msg.log_time else None
            pending = FrameStep(
                index=index,
                log_time=msg.log_time,
                publish_time=msg.publish_time,
                jpeg=bytes(frame.message.data) if frame is not None else b"",
                image_format=str(frame.message.format or "jpeg") if frame is not None else "",
                signals=signals_of(speed),
                speed=speed,
                result=record.result,
            )
            index += 1
    if pending is not None:
        yield pending
