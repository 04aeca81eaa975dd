"""Import a ROS bag (ROS 1 ``.bag``, rosbag2 MCAP or ``.db3``) into a recording.

The camera goes on ``/camera/image`` as ``foxglove.CompressedImage`` (a JPEG or PNG frame
keeps its bytes; a raw image is encoded to JPEG), every ``can_msgs/msg/Frame`` on
``/can/raw`` and through the same J1939/OBD-II/DBC decoders as a CAN log, and the topic
map's speed field on ``/vehicle/speed`` (source ``import``). Times are the bag's own
(``log_time``, or the header stamps when the topic map asks), not shifted to zero.
"""

from __future__ import annotations

import contextlib
import heapq
import itertools
import os
import tempfile
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import BinaryIO

import cantools.database
import cv2
import numpy as np
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.writer import CompressionType, IndexType
from mcap.writer import Writer as McapWriter

from zsd_replay.errors import RecordingError, SourceError
from zsd_replay.recording import RecordingMetadata, RecordingReader, topics
from zsd_replay.recording import messages as pb
from zsd_replay.recording.envelope import Envelope
from zsd_replay.sources.importer import (
    CsvLabel,
    ImportReport,
    can_frame_envelopes,
    label_envelope,
    write_recording,
)
from zsd_replay.sources.ros.bag import (
    BagCanFrame,
    BagImage,
    BagRecord,
    BagSpeed,
    RosBag,
)
from zsd_replay.sources.ros.topic_map import TopicMap
from zsd_replay.vehicle.decode import CanDecoder

__all__ = ["TOPIC_MAP_ATTACHMENT", "add_bag_channels", "import_bag", "open_bag"]

TOPIC_MAP_ATTACHMENT = "topic_map.toml"
"""Name of the attachment that keeps the topic map an import was made with."""


class _Counts:
    __slots__ = ("can_frames", "frames", "labels", "vehicle_messages")

    def __init__(self) -> None:
        self.frames = 0
        self.can_frames = 0
        self.vehicle_messages = 0
        self.labels = 0


def _first_frame(records: Iterator[BagRecord], camera: str) -> tuple[BagImage, list[BagRecord]]:
    """The first camera frame and every record before it (the writer needs the size first)."""
    before: list[BagRecord] = []
    for record in records:
        if isinstance(record, BagImage):
            return record, before
        before.append(record)
    raise SourceError(f"camera topic {camera!r} has no frames")


def _envelopes(
    records: Iterator[BagRecord],
    decoder: CanDecoder,
    labels: Mapping[int, CsvLabel],
    counts: _Counts,
) -> Iterator[Envelope]:
    for record in records:
        if isinstance(record, BagImage):
            image = pb.CompressedImage(
                frame_id=record.frame_id, data=record.data, format=record.format
            )
            image.timestamp.FromNanoseconds(record.publish_time)
            yield Envelope(topics.CAMERA_IMAGE, image, record.log_time, record.publish_time)
            label = labels.get(counts.frames)
            if label is not None:
                counts.labels += 1
                yield label_envelope(
                    label, log_time=record.log_time, publish_time=record.publish_time
                )
            counts.frames += 1
        elif isinstance(record, BagCanFrame):
            envelopes = can_frame_envelopes(
                record.frame, decoder, log_time=record.log_time, device_time=record.publish_time
            )
            counts.can_frames += 1
            counts.vehicle_messages += len(envelopes) - 1
            yield from envelopes
        elif isinstance(record, BagSpeed):
            speed = pb.VehicleSpeed(
                timestamp=record.publish_time,
                speed_kmh=record.speed_kmh if record.speed_kmh is not None else 0.0,
                source=pb.SpeedSource.SPEED_SOURCE_IMPORT,
                valid=record.speed_kmh is not None,
            )
            counts.vehicle_messages += 1
            yield Envelope(topics.VEHICLE_SPEED, speed, record.log_time, record.publish_time)


def import_bag(
    path: str | os.PathLike[str],
    out: BinaryIO,
    *,
    topic_map: TopicMap | None = None,
    topic_map_toml: str | None = None,
    camera_topic: str | None = None,
    labels: Mapping[int, CsvLabel] | None = None,
    dbc: cantools.database.Database | None = None,
    vehicle_id: str = "imported",
    roi_profile: str = "default",
    config_toml: str | None = None,
    jpeg_quality: int = 90,
    compression: str = "zstd",
    on_frame: Callable[[int], None] | None = None,
) -> ImportReport:
    """Write the bag at ``path`` to ``out`` as one recording.

    ``topic_map_toml`` (the topic map's text) is attached as ``topic_map.toml``. Labels
    name camera frames by their index in the bag. ``on_frame`` sees each frame's index as
    it is written (progress). Every failure is a ``ZsdError``.
    """
    labels = labels or {}
    with RosBag(path, topic_map, camera_topic=camera_topic, jpeg_quality=jpeg_quality) as bag:
        records = bag.records()
        first, before = _first_frame(records, bag.camera_topic)
        image = cv2.imdecode(np.frombuffer(first.data, np.uint8), cv2.IMREAD_COLOR)
        if image is None:
            raise SourceError(
                f"{path}: the first frame of {bag.camera_topic!r} does not decode as {first.format}"
            )
        height, width = image.shape[:2]
        metadata = RecordingMetadata(
            vehicle_id=vehicle_id,
            camera_name=first.frame_id or bag.camera_topic,
            width=width,
            height=height,
            roi_profile=roi_profile,
            recording_id=f"import-{vehicle_id}",
        )
        attachments = []
        if topic_map_toml is not None:
            attachments.append(
                (TOPIC_MAP_ATTACHMENT, topic_map_toml.encode("utf-8"), "application/toml")
            )
        counts = _Counts()
        frame_times: list[int] = []

        def noting_frames() -> Iterator[Envelope]:
            stream = itertools.chain(before, [first], records)
            for envelope in _envelopes(stream, CanDecoder(dbc), labels, counts):
                if envelope.topic == topics.CAMERA_IMAGE:
                    frame_times.append(envelope.log_time)
                    if on_frame is not None:
                        on_frame(len(frame_times) - 1)
                yield envelope

        start_time = min([r.log_time for r in before] + [first.log_time])
        start, end = write_recording(
            out,
            noting_frames(),
            metadata=metadata,
            config_toml=config_toml,
            compression=compression,
            start_time=start_time,
            attachments=attachments,
        )
    beyond = sorted(f for f in labels if f >= counts.frames)
    if beyond:
        raise SourceError(
            f"labels name frame {beyond[0]!r} but {path!s} has {counts.frames} frames "
            f"(0..{counts.frames - 1})"
        )
    span = max(frame_times) - min(frame_times) if len(frame_times) > 1 else 0
    fps = (len(frame_times) - 1) * 1e9 / span if span > 0 else 0.0
    return ImportReport(
        frames=counts.frames,
        fps=fps,
        width=width,
        height=height,
        can_frames=counts.can_frames,
        vehicle_messages=counts.vehicle_messages,
        labels=counts.labels,
        start_time=start,
        end_time=end,
    )


@contextlib.contextmanager
def open_bag(
    path: str | os.PathLike[str],
    *,
    topic_map: TopicMap | None = None,
    topic_map_toml: str | None = None,
    camera_topic: str | None = None,
    dbc: cantools.database.Database | None = None,
) -> Iterator[RecordingReader]:
    """A reader of the bag at ``path`` as a recording, for every command that reads one.

    The bag goes through :func:`import_bag` into an anonymous temporary file (not
    compressed: it is read, never kept), so a bag replays exactly as its import does: the
    same messages, the same digest. The file is closed (and gone) on exit.
    """
    with tempfile.TemporaryFile(prefix="zsd-bag-") as stream:
        import_bag(
            path,
            stream,
            topic_map=topic_map,
            topic_map_toml=topic_map_toml,
            camera_topic=camera_topic,
            dbc=dbc,
            vehicle_id=Path(path).stem,
            compression="none",
        )
        stream.seek(0)
        yield RecordingReader(stream)


def add_bag_channels(
    recording: BinaryIO,
    bag_path: str | os.PathLike[str],
    out: BinaryIO,
    *,
    topic_map: TopicMap | None = None,
    camera_topic: str | None = None,
    prefix: str = "/bag",
) -> int:
    """Write ``recording`` to ``out`` with every channel of the bag added as it is.

    The bag's messages keep their bytes, schema (``ros2msg``/``ros2idl``/``ros1msg``) and
    encoding (``cdr``/``ros1``), so Foxglove and rerun show them beside ours; a bag topic
    named like one of ours goes under ``prefix``. Returns how many bag messages were added.
    """
    try:
        source = make_reader(recording)
        header = source.get_header()
        attachments = list(source.iter_attachments())
        metadata = list(source.iter_metadata())
    except (McapError, OSError, ValueError) as err:
        raise RecordingError(f"cannot read the results to add the bag's channels: {err}") from err
    writer = McapWriter(out, compression=CompressionType.ZSTD, index_types=IndexType.ALL)
    writer.start(profile=header.profile, library=header.library)
    for record in metadata:
        writer.add_metadata(record.name, dict(record.metadata))
    for att in attachments:
        writer.add_attachment(
            create_time=att.create_time, log_time=att.log_time, name=att.name,
            media_type=att.media_type, data=att.data,
        )  # fmt: skip
    schemas: dict[tuple[str, str, bytes], int] = {}
    channels: dict[object, int] = {}
    ours: set[str] = set()

    def schema_id(name: str, encoding: str, data: bytes) -> int:
        key = (name, encoding, data)
        if key not in schemas:
            schemas[key] = writer.register_schema(name=name, encoding=encoding, data=data)
        return schemas[key]

    def channel_id(key: object, topic: str, encoding: str, schema: int) -> int:
        if key not in channels:
            channels[key] = writer.register_channel(
                topic=topic, message_encoding=encoding, schema_id=schema
            )
        return channels[key]

    def from_recording() -> Iterator[tuple[int, int, int, bytes]]:
        for schema, channel, message in source.iter_messages(log_time_order=True):
            sid = schema_id(schema.name, schema.encoding, schema.data) if schema else 0
            cid = channel_id(("ours", channel.id), channel.topic, channel.message_encoding, sid)
            yield message.log_time, message.publish_time, cid, message.data

    added = 0

    def from_bag(bag: RosBag) -> Iterator[tuple[int, int, int, bytes]]:
        nonlocal added
        for channel, log_time, data in bag.raw_messages():
            sid = schema_id(channel.schema_name, channel.schema_encoding, channel.schema)
            topic = prefix + channel.topic if channel.topic in ours else channel.topic
            cid = channel_id(("bag", channel.topic), topic, channel.message_encoding, sid)
            added += 1
            yield log_time, log_time, cid, data

    with RosBag(bag_path, topic_map, camera_topic=camera_topic) as bag:
        summary = source.get_summary()
        if summary is not None:
            # Known before any bag topic is placed: a bag topic named like ours moves.
            ours.update(c.topic for c in summary.channels.values())
        sequence: dict[int, int] = {}
        for log_time, publish_time, cid, data in heapq.merge(
            from_recording(), from_bag(bag), key=lambda m: m[0]
        ):
            seq = sequence.get(cid, 0)
            sequence[cid] = (seq + 1) & 0xFFFF_FFFF
            writer.add_message(
                channel_id=cid, log_time=log_time, data=data, publish_time=publish_time,
                sequence=seq,
            )  # fmt: skip
    writer.finish()  # type: ignore[no-untyped-call]
    return added
