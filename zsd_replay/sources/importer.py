"""Import a video file, a CAN log and per-frame labels into a recording with the usual topics."""

from __future__ import annotations

import csv
import heapq
import math
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import BinaryIO, TextIO

import can
import cantools.database

from zsd_replay.detector.result import MotionState
from zsd_replay.errors import CanError, SourceError
from zsd_replay.recording import RecordingMetadata, RecordingWriter, topics
from zsd_replay.recording import messages as pb
from zsd_replay.recording.convert import motion_state_to_proto
from zsd_replay.recording.envelope import Envelope
from zsd_replay.sources.video import VideoSource, encode_jpeg
from zsd_replay.vehicle.decode import CanDecoder
from zsd_replay.vehicle.mapping import can_frame_to_proto, device_time_ns, vehicle_record_to_protos
from zsd_replay.vehicle.sources import SkippedFrames, read_log

__all__ = [
    "CsvLabel",
    "ImportReport",
    "can_frame_envelopes",
    "import_recording",
    "label_envelope",
    "read_label_csv",
    "write_recording",
]

_NS = 1_000_000_000


@dataclass(frozen=True, slots=True)
class CsvLabel:
    """One row of a labels CSV: the true state of a video frame, optionally its true speed."""

    frame: int
    state: MotionState
    speed_kmh: float | None = None


@dataclass(frozen=True, slots=True)
class ImportReport:
    """What an import wrote."""

    frames: int
    fps: float
    width: int
    height: int
    can_frames: int
    vehicle_messages: int
    labels: int
    start_time: int
    end_time: int
    can_skipped: SkippedFrames | None = None
    """Malformed lines and impossible frames of the CAN log left out (``None``: no log)."""
    video_cut_short: str = ""
    """Why the video seems cut short (``VideoSource.cut_short``); "" when it does not."""
    can_origin: str = ""
    """Why the CAN log's times may be off (its earliest frame far before its first); "" if not."""


def read_label_csv(stream: TextIO, *, source: str = "<labels>") -> dict[int, CsvLabel]:
    """Parse a labels CSV with columns ``frame,state`` and optionally ``speed_kmh``.

    ``state`` is one of static, vibration, moving, unknown. Raises ``SourceError`` naming
    ``source``, the line and the value on a missing or twice-named column, a row with more
    cells than the header, a bad value, or a file with no label at all.
    """
    reader = csv.DictReader(stream)
    if reader.fieldnames is None:
        raise SourceError(f"{source}: labels CSV is empty (needs a header frame,state)")
    columns = [c.strip() for c in reader.fieldnames]
    missing = [c for c in ("frame", "state") if c not in columns]
    if missing:
        raise SourceError(
            f"{source}: labels CSV lacks column(s) {missing!r} (has {columns!r}; "
            f"needs frame,state and optionally speed_kmh)"
        )
    twice = next((c for i, c in enumerate(columns) if c and c in columns[:i]), None)
    if twice is not None:
        # csv.DictReader keeps the last of the two: which one was meant is unknowable.
        raise SourceError(f"{source}:1: labels CSV has column {twice!r} twice")
    allowed = [s.value for s in MotionState]
    labels: dict[int, CsvLabel] = {}
    for row in reader:
        line = reader.line_num
        rest = row.get(None) or []  # the cells beyond the header's columns
        extra = [cell for cell in rest if cell.strip()]
        if extra:  # an empty one is a trailing comma, no value that could be meant
            raise SourceError(
                f"{source}:{line}: {len(columns) + len(rest)} cells, but the header names "
                f"{len(columns)} columns (the first beyond them: {extra[0]!r})"
            )
        cells = {k.strip(): (v or "").strip() for k, v in row.items() if k is not None}
        try:
            frame = int(cells["frame"])
        except ValueError as err:
            raise SourceError(
                f"{source}:{line}: frame {cells['frame']!r} is not an integer"
            ) from err
        if frame < 0:
            raise SourceError(f"{source}:{line}: frame {frame!r} must be >= 0")
        try:
            state = MotionState(cells["state"].lower())
        except ValueError as err:
            raise SourceError(
                f"{source}:{line}: state {cells['state']!r} is not one of {allowed!r}"
            ) from err
        speed: float | None = None
        text = cells.get("speed_kmh", "")
        if text:
            try:
                speed = float(text)
            except ValueError as err:
                raise SourceError(f"{source}:{line}: speed_kmh {text!r} is not a number") from err
            if not math.isfinite(speed) or speed < 0:
                raise SourceError(f"{source}:{line}: speed_kmh {text!r} must be >= 0")
        if frame in labels:
            raise SourceError(f"{source}:{line}: frame {frame} is labelled twice")
        labels[frame] = CsvLabel(frame, state, speed)
    if not labels:
        raise SourceError(f"{source}: labels CSV has a header but no label (no row after it)")
    return labels


def can_frame_envelopes(
    msg: can.Message, decoder: CanDecoder, *, log_time: int, device_time: int
) -> list[Envelope]:
    """The raw frame on ``/can/raw``, then the vehicle messages ``decoder`` finds in it."""
    frame = can_frame_to_proto(msg, timestamp=device_time)
    out = [Envelope(topics.CAN_RAW, frame, log_time, device_time)]
    for record in decoder.decode(msg):
        for item in vehicle_record_to_protos(
            record, timestamp=device_time, arbitration_id=msg.arbitration_id, data=bytes(msg.data)
        ):
            out.append(Envelope(item.topic, item.message, log_time, device_time))
    return out


_LOG_TIME_END = 1 << 63
"""The first log time a recording's readers cannot hold (int64 nanoseconds)."""
ORIGIN_BEFORE_FIRST_S = 1.0
"""An earliest frame this far before the log's first line is said (an error when strict)."""


def _earliest_time(path: str, *, strict: bool) -> tuple[float | None, str]:
    """The time (s) of the log's earliest frame, None without one: the origin of its times.

    A log is not always in time order (``candump -L any`` merges interfaces, a tool
    appends a line), so its first frame is not always its earliest. This reads the log
    once more (a fraction of what the import costs: no decoding, no writing); its malformed
    lines are counted by the import's own reading, and fail it here already when strict.

    Also what to say of it: one bad early stamp (an RTC not yet set, a converter's 0.0)
    moves every frame of the log by its error, away from the video (review); an earliest
    frame more than ``ORIGIN_BEFORE_FIRST_S`` before the first line is said, and is an
    error when strict. "" when there is nothing to say.
    """
    earliest: float | None = None
    first: float | None = None
    line = 0
    for index, msg in enumerate(read_log(path, skipped=None if strict else SkippedFrames())):
        stamp = float(msg.timestamp)
        if first is None:
            first = stamp
        if earliest is None or stamp < earliest:
            earliest, line = stamp, index + 1
    if earliest is None or first is None or first - earliest <= ORIGIN_BEFORE_FIRST_S:
        return earliest, ""
    said = (
        f"its times count from its earliest frame, frame {line} at {earliest:.6f} s, "
        f"{first - earliest:.3f} s before its first ({first:.6f} s): one wrong stamp there "
        "moves every frame of the log away from the video"
    )
    if strict:
        raise CanError(f"{path!r}: {said}")
    return earliest, said


def _can_envelopes(
    messages: Iterator[can.Message],
    decoder: CanDecoder,
    origin_ns: int,
    counts: list[int],
    *,
    earliest: float,
    skipped: SkippedFrames | None,
    source: str,
) -> Iterator[Envelope]:
    def refuse(index: int, msg: can.Message, why: str, *, kept: str = "") -> None:
        data = bytes(msg.data).hex().upper()
        text = f"({float(msg.timestamp):.6f}) {msg.arbitration_id:X}#{data}"
        if skipped is None:
            raise CanError(f"{source!r} frame {index}: {text!r}: {why}")
        skipped.add(f"frame {index}", text, why + kept)

    for index, msg in enumerate(messages, start=1):
        # Logs keep microseconds at best; a float of epoch seconds holds ~0.2 us, so the
        # difference is rounded to whole microseconds rather than carrying float noise.
        log_time = origin_ns + round((float(msg.timestamp) - earliest) * 1e6) * 1000
        if log_time < 0:
            # Earlier than the earliest frame: the log changed since that was found.
            refuse(index, msg, f"it is before the log's earliest frame ({earliest!r} s)")
            continue
        if log_time >= _LOG_TIME_END:
            # A recording's times are int64 nanoseconds to its readers: frames at -5e9 s and
            # +5e9 s imported, and `info` on the file raised OverflowError (review).
            refuse(index, msg, "it is more than 292 years after the log's earliest frame")
            continue
        problem = decoder.length_problem(msg)
        if problem is not None:
            # A torn line of a known message, most often: kept raw as it came, and counted,
            # for the decoder made no signal of it (a CCVS1's speed is "not available").
            refuse(index, msg, problem, kept=": recorded raw, not decoded")
        device = device_time_ns(msg, log_time)
        envelopes = can_frame_envelopes(msg, decoder, log_time=log_time, device_time=device)
        counts[0] += 1
        counts[1] += len(envelopes) - 1
        yield from envelopes


def label_envelope(label: CsvLabel, *, log_time: int, publish_time: int) -> Envelope:
    """The ``/ground_truth/label`` message of a frame's label."""
    message = pb.GroundTruthLabel(
        timestamp=publish_time,
        state=motion_state_to_proto(label.state),
        # no speed in the CSV: not known, never 0 km/h (eval counts it with the frames at speed)
        speed_kmh=label.speed_kmh if label.speed_kmh is not None else math.nan,
        frame=label.frame,
    )
    return Envelope(topics.GROUND_TRUTH_LABEL, message, log_time, publish_time)


def _video_envelopes(
    video: VideoSource,
    labels: Mapping[int, CsvLabel],
    *,
    camera_name: str,
    quality: int,
    counts: list[int],
    on_frame: Callable[[int], None] | None = None,
) -> Iterator[Envelope]:
    for frame in video.frames():
        if on_frame is not None:
            on_frame(frame.index)
        image = pb.CompressedImage(
            frame_id=camera_name, data=encode_jpeg(frame.image, quality), format="jpeg"
        )
        image.timestamp.FromNanoseconds(frame.publish_time)
        counts[0] += 1
        yield Envelope(topics.CAMERA_IMAGE, image, frame.log_time, frame.publish_time)
        label = labels.get(frame.index)
        if label is not None:
            counts[1] += 1
            yield label_envelope(label, log_time=frame.log_time, publish_time=frame.publish_time)


def write_recording(
    out: BinaryIO,
    envelopes: Iterable[Envelope],
    *,
    metadata: RecordingMetadata,
    config_toml: str | None = None,
    compression: str = "zstd",
    start_time: int = 0,
    attachments: Sequence[tuple[str, bytes, str]] = (),
) -> tuple[int, int]:
    """Write ``envelopes`` as one recording; return the first and last log time (0, 0 if none).

    ``attachments`` are (name, data, media type), attached at ``start_time``.
    """
    start: int | None = None
    end = 0
    with RecordingWriter(
        out,
        metadata=metadata,
        config_toml=config_toml,
        compression=compression,
        start_time=start_time,
    ) as writer:
        for name, data, media_type in attachments:
            writer.add_attachment(name, data, media_type=media_type, log_time=start_time)
        for item in envelopes:
            writer.write(
                item.topic, item.message, log_time=item.log_time, publish_time=item.publish_time
            )
            start = item.log_time if start is None else min(start, item.log_time)
            end = max(end, item.log_time)
    return (start if start is not None else 0), end


def import_recording(
    video_path: str,
    out: BinaryIO,
    *,
    can_log: str | None = None,
    labels: Mapping[int, CsvLabel] | None = None,
    can_offset_s: float = 0.0,
    dbc: cantools.database.Database | None = None,
    vehicle_id: str = "imported",
    camera_name: str = "camera",
    roi_profile: str = "default",
    config_toml: str | None = None,
    jpeg_quality: int = 90,
    compression: str = "zstd",
    strict: bool = False,
    on_frame: Callable[[int], None] | None = None,
) -> ImportReport:
    """Write ``video_path`` (and ``can_log``, ``labels``) to ``out`` as one recording.

    Frame ``i`` is at ``i / fps`` after the video start; a CAN frame at its log timestamp
    minus the log's earliest one (its first, in a log in time order), plus
    ``can_offset_s``. The timeline starts at 0 at the earlier of the two (a negative offset
    puts CAN before the video). Labels naming a frame the video does not have are an error
    (``SourceError``). A malformed line or an impossible frame of the CAN log is skipped
    and counted in ``can_skipped``; with ``strict`` it is an error (``CanError``) instead.
    ``on_frame`` sees each frame's index as it is read (a progress bar).
    """
    if not math.isfinite(can_offset_s):
        raise SourceError(f"CAN offset {can_offset_s!r} s is not a finite number")
    offset_ns = round(can_offset_s * _NS)
    video_start = max(0, -offset_ns)
    can_start = video_start + offset_ns
    labels = labels or {}
    can_stream: Iterator[Envelope] = iter(())
    can_counts = [0, 0]
    skipped = None
    can_origin = ""
    if can_log is not None:
        skipped = None if strict else SkippedFrames()
        # Read here, not lazily, so a missing or unknown log fails before anything is written.
        earliest, can_origin = _earliest_time(can_log, strict=strict)
        log_frames = read_log(can_log, skipped=skipped)
        can_stream = _can_envelopes(
            log_frames,
            CanDecoder(dbc),
            can_start,
            can_counts,
            earliest=0.0 if earliest is None else earliest,  # None: there is nothing to place
            skipped=skipped,
            source=can_log,
        )
    video = VideoSource(video_path, start_time=video_start)
    metadata = RecordingMetadata(
        vehicle_id=vehicle_id,
        camera_name=camera_name,
        width=video.width,
        height=video.height,
        roi_profile=roi_profile,
        recording_id=f"import-{vehicle_id}",
    )
    video_counts = [0, 0]
    frames = _video_envelopes(
        video,
        labels,
        camera_name=camera_name,
        quality=jpeg_quality,
        counts=video_counts,
        on_frame=on_frame,
    )
    start, end = write_recording(
        out,
        heapq.merge(frames, can_stream, key=lambda e: e.log_time),
        metadata=metadata,
        config_toml=config_toml,
        compression=compression,
        start_time=min(video_start, can_start),
    )
    n_frames = video_counts[0]
    beyond = sorted(f for f in labels if f >= n_frames)
    if beyond:
        raise SourceError(
            f"labels name frame {beyond[0]!r} but {video_path!r} has {n_frames} frames "
            f"(0..{n_frames - 1})"
        )
    return ImportReport(
        frames=n_frames,
        fps=video.fps,
        width=video.width,
        height=video.height,
        can_frames=can_counts[0],
        vehicle_messages=can_counts[1],
        labels=video_counts[1],
        start_time=start,
        end_time=end,
        can_skipped=skipped,
        video_cut_short=video.cut_short,
        can_origin=can_origin,
    )
