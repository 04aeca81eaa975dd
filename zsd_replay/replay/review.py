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
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any, TypeVar

from zsd_replay.config import DetectorConfig, parse_config
from zsd_replay.detector.result import DetectorResult
from zsd_replay.errors import RecordingError
from zsd_replay.gate import BrakeRequestEvent, GateConfig, GateDecision, GateRun
from zsd_replay.gate.events import Event, EventConfig, find_events
from zsd_replay.recording import RecordingReader
from zsd_replay.recording import topics as t
from zsd_replay.recording.records import (
    VEHICLE_TOPICS,
    AebSample,
    ResultRecord,
    SpeedSample,
    Truth,
    XbrSample,
    decode,
    present,
    read_labels,
)
from zsd_replay.replay.engine import FrameStep, ReplayOptions, resolve_camera_topic
from zsd_replay.replay.inputs import overlay_from_annotations, steps_from_results, vehicle_series
from zsd_replay.replay.session import run_replay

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


@dataclass(slots=True)
class Review:
    """The streams of one recording (or of its window) and the events found in them."""

    source: ReviewSource
    camera_topic: str | None  # None: a recording with no camera (CAN only)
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
    """``HH:MM:SS.mmm`` UTC of a log time, the clock a complaint is given in.

    Truncated to the millisecond, as the seconds beside it are (``format_seconds``).
    """
    moment = dt.datetime.fromtimestamp(log_time // _NS, tz=dt.timezone.utc)
    return f"{moment:%H:%M:%S}.{(log_time % _NS) // 1_000_000:03d}"


def event_record(event: Event, origin: int) -> dict[str, Any]:
    """An event's JSON with its times as seconds since ``origin`` and as UTC clock time."""
    return {
        **event.to_json(),
        # Truncated to the microsecond, as clock_time truncates: both say the same instant.
        "start_s": (event.start_ns - origin) // 1000 / 1e6,
        "end_s": (event.end_ns - origin) // 1000 / 1e6,
        "start_utc": clock_time(event.start_ns),
        "end_utc": clock_time(event.end_ns),
        "summary": event.summary(origin),
    }


def carries_results(reader: RecordingReader) -> bool:
    """Whether the file has replay results with their inputs (``replay --copy-inputs``)."""
    return bool(present(reader, t.DETECTOR_RESULT)) and bool(reader.camera_topics())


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
    wanted = present(reader, t.DETECTOR_RESULT, *VEHICLE_TOPICS)
    gate = GateRun(gate_config)
    for msg in reader.messages(wanted, None, options.end):
        record = decode(msg)
        gate.record(record.result if isinstance(record, ResultRecord) else record)
    return gate


def _in_window(items: list[_T], start: int | None) -> list[_T]:
    return [x for x in items if start is None or x.log_time >= start]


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
        what = (
            "has detector results but not their inputs (write it with replay --copy-inputs)"
            if present(reader, t.DETECTOR_RESULT)
            else f"has no {t.DETECTOR_RESULT} topic"
        )
        raise RecordingError(f"cannot read results back: the file {what}")
    from_results = readable if use_results is None else use_results
    recording_start = reader.summary().start_time or 0
    aeb, xbr = vehicle_series(reader, options.start, options.end)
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
        for step in steps_from_results(reader, camera, options, gate.speeds):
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
