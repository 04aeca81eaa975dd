"""What a person reviews of one recording: frames, CAN, brake requests, gate decisions, events.

:func:`review_recording` gathers it from a recording by replaying it through the detector,
or, when the file already carries replay results *and* their inputs (``replay -o FILE
--copy-inputs``), by reading those back without replaying. Either way every frame goes to
``on_frame`` as a :class:`~zsd_replay.replay.engine.FrameStep` (with its overlay: the
replay draws one, a results file has it in ``/camera/annotations``), and the returned
:class:`Review` holds the time-ordered streams and the events found in them
(:func:`zsd_replay.gate.events.find_events`). The viewer and the ``events`` command both build
on it; nothing here knows about rerun.
"""

from __future__ import annotations

import datetime as dt
import enum
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace
from typing import Any, TypeVar

import numpy as np
from foxglove_schemas_protobuf.ImageAnnotations_pb2 import ImageAnnotations
from foxglove_schemas_protobuf.PointsAnnotation_pb2 import PointsAnnotation

from zsd_replay.config import DetectorConfig, parse_config
from zsd_replay.detector.result import DetectorResult, Overlay, VehicleSignals
from zsd_replay.errors import RecordingError
from zsd_replay.evaluation.labels import Truth, read_labels
from zsd_replay.gate import BrakeRequestEvent, GateConfig, GateDecision, SpeedSample
from zsd_replay.gate.events import Event, EventConfig, find_events
from zsd_replay.recording import RecordedMessage, RecordingReader
from zsd_replay.recording import topics as t
from zsd_replay.recording.convert import detector_result_from_proto
from zsd_replay.replay.engine import FrameStep, ReplayOptions, resolve_camera_topic
from zsd_replay.replay.session import GateRun, run_replay

__all__ = [
    "AebSample",
    "Review",
    "ReviewSource",
    "XbrSample",
    "carries_results",
    "clock_time",
    "event_record",
    "overlay_from_annotations",
    "review_recording",
]

_NS = 1_000_000_000
_T = TypeVar("_T", SpeedSample, BrakeRequestEvent, GateDecision)


class ReviewSource(str, enum.Enum):
    """Where a review's detector results came from."""

    REPLAY = "replay"  # the recording was replayed through the detector now
    RESULTS = "results"  # read back from a results file that carries its inputs


@dataclass(frozen=True, slots=True)
class AebSample:
    """One AEBS1 state message: the system state (SPN 5671) and whether it demands braking."""

    log_time: int
    system_state: int
    brake_demand: bool


@dataclass(frozen=True, slots=True)
class XbrSample:
    """One XBR message: the external acceleration demand in m/s^2 (negative brakes)."""

    log_time: int
    accel_mps2: float


@dataclass(slots=True)
class Review:
    """The streams of one recording (or of its window) and the events found in them."""

    source: ReviewSource
    camera_topic: str
    recording_start: int  # the file's first log time, the origin of "seconds into"
    config: DetectorConfig  # the configuration that produced the results
    start: int | None = None  # the window asked for (log time, ns), None = open
    end: int | None = None
    results: list[DetectorResult] = field(default_factory=list, repr=False)
    speeds: list[SpeedSample] = field(default_factory=list, repr=False)
    requests: list[BrakeRequestEvent] = field(default_factory=list, repr=False)
    decisions: list[GateDecision] = field(default_factory=list, repr=False)
    aeb: list[AebSample] = field(default_factory=list, repr=False)
    xbr: list[XbrSample] = field(default_factory=list, repr=False)
    labels: dict[int, Truth] = field(default_factory=dict, repr=False)
    events: list[Event] = field(default_factory=list)

    @property
    def frames(self) -> int:
        """How many frames were reviewed."""
        return len(self.results)


def clock_time(log_time: int) -> str:
    """``HH:MM:SS.mmm`` UTC of a log time, the clock a complaint is given in."""
    moment = dt.datetime.fromtimestamp(log_time // _NS, tz=dt.timezone.utc)
    return f"{moment:%H:%M:%S}.{(log_time % _NS) // 1_000_000:03d}"


def event_record(event: Event, origin: int) -> dict[str, Any]:
    """An event's JSON with its times as seconds since ``origin`` and as UTC clock time."""
    return {
        **event.to_json(),
        "start_s": round((event.start_ns - origin) / _NS, 6),
        "end_s": round((event.end_ns - origin) / _NS, 6),
        "start_utc": clock_time(event.start_ns),
        "end_utc": clock_time(event.end_ns),
        "summary": event.summary(origin),
    }


def carries_results(reader: RecordingReader) -> bool:
    """Whether the file has replay results with their inputs (``replay --copy-inputs``)."""
    names = {ti.topic for ti in reader.summary().topics}
    return t.DETECTOR_RESULT in names and bool(reader.camera_topics())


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


def _vehicle_series(
    reader: RecordingReader, start: int | None, end: int | None
) -> tuple[list[AebSample], list[XbrSample]]:
    names = {ti.topic for ti in reader.summary().topics}
    wanted = [name for name in (t.AEB_STATE, t.BRAKE_REQUEST) if name in names]
    aeb: list[AebSample] = []
    xbr: list[XbrSample] = []
    if not wanted:
        return aeb, xbr
    for msg in reader.messages(wanted, start, end):
        m = msg.message
        if msg.schema_name == "zsd.AebState":
            aeb.append(AebSample(msg.log_time, int(m.system_state), bool(m.brake_demand)))
        elif msg.schema_name == "zsd.BrakeRequest":
            xbr.append(XbrSample(msg.log_time, float(m.accel_demand_mps2)))
    return aeb, xbr


def _results_config(reader: RecordingReader, fallback: DetectorConfig) -> DetectorConfig:
    text = reader.config_text()
    return fallback if text is None else parse_config(text, source="attached config.toml")


def _gate_from_results(
    reader: RecordingReader, options: ReplayOptions, gate_config: GateConfig | None
) -> GateRun:
    """The gate over a results file's results and CAN inputs, from the file's start.

    From the start, not the window's: the results were made from the start, so the gate
    that saw them had confirmed a stop already before the window opened.
    """
    names = {ti.topic for ti in reader.summary().topics}
    wanted = [
        x for x in (t.DETECTOR_RESULT, t.VEHICLE_SPEED, t.AEB_STATE, t.BRAKE_REQUEST) if x in names
    ]
    gate = GateRun(gate_config, speed_stale_ns=options.speed_stale_ns)
    for msg in reader.messages(wanted, None, options.end):
        if msg.topic == t.DETECTOR_RESULT and msg.schema_name == "zsd.DetectorResult":
            gate.observe(detector_result_from_proto(msg.message))
        else:
            gate.message(msg)
    return gate


def _in_window(items: list[_T], start: int | None) -> list[_T]:
    return [x for x in items if start is None or x.log_time >= start]


class _SpeedJoin:
    """The newest valid speed at or before a time, for queries in non-decreasing time."""

    def __init__(self, speeds: list[SpeedSample]) -> None:
        self._valid = [s for s in speeds if s.speed_kmh is not None]
        self._i = 0

    def __call__(self, log_time: int) -> SpeedSample | None:
        while self._i < len(self._valid) and self._valid[self._i].log_time <= log_time:
            self._i += 1
        return self._valid[self._i - 1] if self._i else None


def _steps_from_results(
    reader: RecordingReader, camera: str, options: ReplayOptions, speeds: list[SpeedSample]
) -> Iterator[FrameStep]:
    """Frames of a results file: image, result and overlay joined on their log time.

    A replay writes the image, then the result, then its annotations, all at the frame's
    log time; a frame is complete when its annotations come or a later message does.
    """
    speed_at = _SpeedJoin(speeds)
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
        elif msg.topic == t.CAMERA_ANNOTATIONS and msg.schema_name == "foxglove.ImageAnnotations":
            if pending is not None:
                overlaid = replace(pending.result, overlay=overlay_from_annotations(msg.message))
                yield replace(pending, result=overlaid)
                pending = None
        elif msg.topic == t.DETECTOR_RESULT and msg.schema_name == "zsd.DetectorResult":
            result = detector_result_from_proto(msg.message)
            speed = speed_at(msg.log_time)
            if speed is not None and msg.log_time - speed.log_time > options.speed_stale_ns:
                speed = None
            frame = image if image is not None and image.log_time == msg.log_time else None
            pending = FrameStep(
                index=index,
                log_time=msg.log_time,
                publish_time=msg.publish_time,
                jpeg=bytes(frame.message.data) if frame is not None else b"",
                image_format=str(frame.message.format or "jpeg") if frame is not None else "",
                signals=(
                    VehicleSignals(speed_kmh=speed.speed_kmh, speed_source=speed.source)
                    if speed is not None
                    else VehicleSignals()
                ),
                speed=speed,
                result=result,
            )
            index += 1
    if pending is not None:
        yield pending


def review_recording(
    reader: RecordingReader,
    config: DetectorConfig,
    options: ReplayOptions | None = None,
    *,
    use_results: bool | None = None,
    overlay: bool = True,
    on_frame: Callable[[FrameStep], None] | None = None,
    gate_config: GateConfig | None = None,
    event_config: EventConfig | None = None,
) -> Review:
    """Gather what a person reviews of ``reader``'s recording, inside ``options``' window.

    ``use_results``: ``None`` reads the file's results back when it carries them with their
    inputs (:func:`carries_results`) and replays otherwise; ``True`` insists on reading them
    (a ``RecordingError`` if the file has none); ``False`` always replays with ``config``.
    Read-back results keep the configuration attached to the file (``Review.config``).
    ``on_frame`` sees every frame, with its overlay when ``overlay``.
    """
    options = options or ReplayOptions()
    readable = carries_results(reader)
    if use_results and not readable:
        names = {ti.topic for ti in reader.summary().topics}
        what = (
            "has detector results but not their inputs (write it with replay --copy-inputs)"
            if t.DETECTOR_RESULT in names
            else f"has no {t.DETECTOR_RESULT} topic"
        )
        raise RecordingError(f"cannot read results back: the file {what}")
    from_results = readable if use_results is None else use_results
    recording_start = reader.summary().start_time or 0
    aeb, xbr = _vehicle_series(reader, options.start, options.end)
    lo, hi = options.start, options.end
    labels = {
        k: v
        for k, v in read_labels(reader).items()
        if (lo is None or k >= lo) and (hi is None or k < hi)
    }
    if from_results:
        camera = resolve_camera_topic(reader, options.camera_topic)
        gate = _gate_from_results(reader, options, gate_config)
        speeds = _in_window(gate.speeds, options.start)
        results: list[DetectorResult] = []
        for step in _steps_from_results(reader, camera, options, gate.speeds):
            results.append(replace(step.result, overlay=None))
            if on_frame is not None:
                on_frame(step)
        review = Review(
            source=ReviewSource.RESULTS,
            camera_topic=camera,
            recording_start=recording_start,
            config=_results_config(reader, config),
            results=results,
            speeds=speeds,
            requests=_in_window(gate.requests, options.start),
            decisions=_in_window(gate.decisions, options.start),
        )
    else:
        report = run_replay(
            reader,
            config,
            replace(options, overlay=overlay or options.overlay),
            on_frame=on_frame,
            gate_config=gate_config,
            keep_results=True,
        )
        assert report.gate is not None  # run_replay always runs the gate
        review = Review(
            source=ReviewSource.REPLAY,
            camera_topic=report.camera_topic,
            recording_start=recording_start,
            config=config,
            results=report.results,
            speeds=report.gate.speeds,
            requests=report.gate.requests,
            decisions=report.gate.decisions,
        )
    review.start, review.end = options.start, options.end
    review.aeb, review.xbr, review.labels = aeb, xbr, labels
    review.events = find_events(
        review.results, review.speeds, review.requests, review.decisions, event_config
    )
    return review
