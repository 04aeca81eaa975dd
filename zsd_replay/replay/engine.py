"""Lockstep replay: a recording's frames through the detector, in log-time order.

The engine reads the recording once, in ``log_time`` order, and steps the detector on each
camera frame with the newest vehicle speed at or before that frame's ``log_time``; nothing
looks ahead and no wall clock is involved unless real-time pacing is asked for. Everything
it produces (results, overlays, gate decisions, the digest) is a pure function of the
recording and the configuration.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import cv2
import numpy as np
import numpy.typing as npt

from zsd_replay.config import DetectorConfig
from zsd_replay.detector import DetectorResult, VehicleSignals, ZeroSpeedDetector
from zsd_replay.errors import RecordingError
from zsd_replay.recording import RecordedMessage, RecordingReader
from zsd_replay.recording import topics as t
from zsd_replay.recording.records import (
    SPEED_STALE_NS,
    VEHICLE_TOPICS,
    SpeedJoin,
    SpeedSample,
    decode,
)

__all__ = [
    "FrameStep",
    "ReplayOptions",
    "decode_image",
    "replay_camera_topic",
    "replay_steps",
    "resolve_camera_topic",
    "signals_of",
]


@dataclass(frozen=True, slots=True)
class ReplayOptions:
    """What to replay and how.

    ``start`` and ``end`` bound ``log_time`` (inclusive, exclusive; ns). ``rate`` paces the
    replay at that multiple of real time (``None``: as fast as possible). A speed older than
    ``speed_stale_ns`` at a frame counts as unknown.
    """

    camera_topic: str | None = None
    start: int | None = None
    end: int | None = None
    rate: float | None = None
    overlay: bool = False
    speed_stale_ns: int = SPEED_STALE_NS


@dataclass(frozen=True, slots=True, eq=False)
class FrameStep:
    """One camera frame, the signals joined to it and the detector's result."""

    index: int
    log_time: int
    publish_time: int
    jpeg: bytes
    image_format: str
    signals: VehicleSignals
    speed: SpeedSample | None
    result: DetectorResult


def resolve_camera_topic(reader: RecordingReader, wanted: str | None) -> str:
    """The camera topic to replay: ``wanted``, or the one ``foxglove.CompressedImage`` topic."""
    summary = reader.summary()
    cameras = reader.camera_topics()
    if wanted is not None:
        if wanted in cameras:
            return wanted
        known = ", ".join(f"{ti.topic} ({ti.schema_name})" for ti in summary.topics) or "none"
        raise RecordingError(
            f"topic {wanted!r} is not a foxglove.CompressedImage camera topic (topics: {known})"
        )
    if not cameras:
        known = ", ".join(f"{ti.topic} ({ti.schema_name})" for ti in summary.topics) or "none"
        raise RecordingError(f"no foxglove.CompressedImage camera topic (topics: {known})")
    if t.CAMERA_IMAGE in cameras:
        return t.CAMERA_IMAGE
    if len(cameras) > 1:
        raise RecordingError(
            f"several camera topics ({', '.join(cameras)}): choose one with --camera-topic"
        )
    return cameras[0]


def replay_camera_topic(reader: RecordingReader, wanted: str | None) -> str | None:
    """The camera topic to replay, or ``None`` for a stretch recorded with no camera.

    A recorder that waits for its camera (or has lost it for longer than a segment) writes
    segments with the vehicle's topics and no camera topic (or, at a start or a stop, its
    status alone). Their brake messages are replayed all the same, with no detector result,
    so every one of them passes; a file with none of these is not a recording
    (``resolve_camera_topic``'s error).
    """
    if wanted is None and not reader.camera_topics():
        ours = {*VEHICLE_TOPICS, t.RECORDER_STATUS}
        # By topic and schema: another tool's /vehicle/speed is not our recorder's (review)
        if any(
            ti.topic in ours and ti.schema_name == t.SCHEMA_BY_TOPIC[ti.topic]
            for ti in reader.summary().topics
        ):
            return None
    return resolve_camera_topic(reader, wanted)


def decode_image(data: bytes, *, gray: bool = False) -> npt.NDArray[np.uint8] | None:
    """A BGR (or, with ``gray``, grey) image from JPEG/PNG bytes; None when they do not decode.

    The detector works on grey: decoding a JPEG straight to its luma plane skips the colour
    conversion and half the decoding (2 ms of 4 a 704x576 frame here).
    """
    buf = np.frombuffer(data, np.uint8)
    if buf.size == 0:
        return None
    image = cv2.imdecode(buf, cv2.IMREAD_GRAYSCALE if gray else cv2.IMREAD_COLOR)
    return None if image is None else np.asarray(image, np.uint8)


def signals_of(speed: SpeedSample | None) -> VehicleSignals:
    """The vehicle signals the detector sees for a joined speed (none known: empty)."""
    if speed is None:
        return VehicleSignals()
    return VehicleSignals(speed_kmh=speed.speed_kmh, speed_source=speed.source)


@dataclass(slots=True)
class _Pacer:
    """Sleeps so that log time advances at ``rate`` x real time."""

    rate: float
    first_log: int | None = None
    first_wall: int = field(default=0)

    def wait(self, log_time: int) -> None:
        now = time.monotonic_ns()
        if self.first_log is None:
            self.first_log, self.first_wall = log_time, now
            return
        due = self.first_wall + (log_time - self.first_log) / self.rate
        if due > now:
            time.sleep((due - now) / 1e9)


def replay_steps(
    reader: RecordingReader,
    config: DetectorConfig,
    options: ReplayOptions | None = None,
    *,
    on_message: Callable[[RecordedMessage], None] | None = None,
    all_topics: bool = False,
    on_undecodable: Callable[[RecordedMessage], None] | None = None,
    without_camera: bool = False,
) -> Iterator[FrameStep]:
    """Step the detector through the recording; yield each frame with its result.

    Every other message read (vehicle speed, AEB state, brake requests, and with
    ``all_topics`` everything else) goes to ``on_message`` in log-time order, before the
    frames that follow it. A frame whose image does not decode goes to ``on_undecodable``
    and is yielded with the detector's ``unknown`` for it (``bad_frame``): a camera fault,
    which the gate must see at once, not a frame that never came. With ``without_camera``
    a recording that has no camera topic (``replay_camera_topic``) yields no frame and its
    messages still go to ``on_message``; without it, that is an error.
    """
    options = options or ReplayOptions()
    camera = (
        replay_camera_topic(reader, options.camera_topic)
        if without_camera
        else resolve_camera_topic(reader, options.camera_topic)
    )
    wanted = None if all_topics else [*([camera] if camera else []), *VEHICLE_TOPICS]
    detector = ZeroSpeedDetector(config, overlay=options.overlay)
    pacer = _Pacer(options.rate) if options.rate else None
    speeds = SpeedJoin(options.speed_stale_ns)
    index = 0
    for msg in reader.messages(wanted, options.start, options.end):
        if msg.topic != camera:
            if camera is None and pacer is not None:
                pacer.wait(msg.log_time)  # no frame to pace by: the CAN keeps the --rate
            record = decode(msg)
            if isinstance(record, SpeedSample):
                speeds.update(record)
            if on_message is not None:
                on_message(msg)
            continue
        image = decode_image(bytes(msg.message.data), gray=True)
        if image is None and on_undecodable is not None:
            on_undecodable(msg)
        if pacer is not None:
            pacer.wait(msg.log_time)
        speed = speeds.at(msg.log_time)
        signals = signals_of(speed)
        result = (
            detector.process(image, msg.log_time, signals)
            if image is not None
            else detector.unreadable(msg.log_time)
        )
        yield FrameStep(
            index=index,
            log_time=msg.log_time,
            publish_time=msg.publish_time,
            jpeg=bytes(msg.message.data),
            image_format=str(msg.message.format or "jpeg"),
            signals=signals,
            speed=speed,
            result=result,
        )
        index += 1
