"""Write a recording: protobuf messages in a chunked, indexed MCAP file with a summary."""

from __future__ import annotations

import enum
from dataclasses import replace
from types import TracebackType
from typing import BinaryIO

from mcap.well_known import MessageEncoding, SchemaEncoding

from zsd_replay import __version__
from zsd_replay.errors import RecordingError
from zsd_replay.recording import topics
from zsd_replay.recording.damage import seal_metadata
from zsd_replay.recording.messages import (
    AebState,
    BrakeRequest,
    CanFrame,
    CompressedImage,
    DetectorResult,
    GateDecision,
    GroundTruthLabel,
    ImageAnnotations,
    ProtoMessage,
    RecorderStatus,
    VehicleSpeed,
    file_descriptor_set,
)
from zsd_replay.recording.metadata import (
    CONFIG_ATTACHMENT,
    METADATA_NAME,
    RecordingMetadata,
    config_hash,
)

__all__ = ["DEFAULT_CHUNK_SIZE", "Compression", "RecordingWriter"]

DEFAULT_CHUNK_SIZE = 1024 * 1024
"""Bytes of uncompressed messages per chunk: about 0.2 s of 720p JPEG, little lost in a crash."""

_LIBRARY = f"zsd-replay/{__version__}"
_SEQUENCE_MASK = 0xFFFF_FFFF  # MCAP sequence numbers are uint32


class Compression(str, enum.Enum):
    """Chunk compression."""

    ZSTD = "zstd"
    LZ4 = "lz4"
    NONE = "none"


class _Channel:
    """A registered topic: its MCAP channel id, message class and next sequence number."""

    __slots__ = ("cls", "id", "sequence")

    def __init__(self, channel_id: int, cls: type[ProtoMessage]) -> None:
        self.id = channel_id
        self.cls = cls
        self.sequence = 0


class RecordingWriter:
    """Writes protobuf messages to a chunked, indexed MCAP stream with metadata and summary.

    The stream must be binary, writable and support ``tell()``; it is not closed by
    ``finish()``. Use as a context manager or call ``finish()``; without it the file has no
    summary (``zsd-replay recover`` repairs that).
    """

    def __init__(
        self,
        stream: BinaryIO,
        *,
        metadata: RecordingMetadata,
        config_toml: str | None = None,
        compression: Compression | str = Compression.ZSTD,
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        start_time: int = 0,
    ) -> None:
        try:
            comp = Compression(compression)
        except ValueError as err:
            allowed = [c.value for c in Compression]
            raise RecordingError(
                f"compression {compression!r} is not supported; use one of {allowed!r}"
            ) from err
        if chunk_size <= 0:
            raise RecordingError(f"chunk_size {chunk_size!r} must be a positive number of bytes")
        if config_toml is not None:
            digest = config_hash(config_toml)
            if metadata.config_hash and metadata.config_hash != digest:
                raise RecordingError(
                    f"metadata config_hash {metadata.config_hash!r} is not the SHA-256 of the "
                    f"configuration given ({digest!r})"
                )
            metadata = replace(metadata, config_hash=digest)
        self.metadata = metadata
        """The metadata as written (``config_hash`` filled in from ``config_toml``)."""
        self._channels: dict[str, _Channel] = {}
        self._schemas: dict[str, int] = {}
        self._finished = False
        # mcap.writer looks its version up in the package metadata when imported (tens of
        # ms): only a writer pays for that, not a command that only reads.
        from mcap.writer import CompressionType, IndexType
        from mcap.writer import Writer as McapWriter

        try:
            self._writer = McapWriter(
                stream,
                chunk_size=chunk_size,
                compression=CompressionType[comp.name],
                index_types=IndexType.ALL,
                enable_crcs=True,
                # The data section's CRC is what catches a flipped byte in a record that has
                # no checksum of its own (header, message index) once the file is finished.
                enable_data_crcs=True,
            )
            self._writer.start(profile="", library=_LIBRARY)
            self._writer.add_metadata(
                METADATA_NAME, seal_metadata(METADATA_NAME, metadata.to_record())
            )
            if config_toml is not None:
                self._writer.add_attachment(
                    create_time=start_time,
                    log_time=start_time,
                    name=CONFIG_ATTACHMENT,
                    media_type="application/toml",
                    data=config_toml.encode("utf-8"),
                )
        except OSError as err:
            raise RecordingError(f"cannot write the recording header: {err}") from err

    def __enter__(self) -> RecordingWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.finish()

    @property
    def finished(self) -> bool:
        """Whether ``finish()`` has written the summary and footer."""
        return self._finished

    def _channel(self, topic: str, cls: type[ProtoMessage]) -> _Channel:
        channel = self._channels.get(topic)
        if channel is not None:
            if channel.cls is not cls:
                raise RecordingError(
                    f"topic {topic!r} carries {channel.cls.DESCRIPTOR.full_name!r}, "
                    f"not {cls.DESCRIPTOR.full_name!r}"
                )
            return channel
        name = cls.DESCRIPTOR.full_name
        schema_id = self._schemas.get(name)
        if schema_id is None:
            schema_id = self._writer.register_schema(
                name=name, encoding=SchemaEncoding.Protobuf, data=file_descriptor_set(cls)
            )
            self._schemas[name] = schema_id
        channel_id = self._writer.register_channel(
            topic=topic, message_encoding=MessageEncoding.Protobuf, schema_id=schema_id
        )
        channel = _Channel(channel_id, cls)
        self._channels[topic] = channel
        return channel

    def write(self, topic: str, message: ProtoMessage, *, log_time: int, publish_time: int) -> None:
        """Append ``message`` on ``topic``; times are integer nanoseconds (``>= 0``)."""
        self.write_encoded(
            topic,
            type(message),
            message.SerializeToString(),
            log_time=log_time,
            publish_time=publish_time,
        )

    def write_encoded(
        self,
        topic: str,
        message_type: type[ProtoMessage],
        data: bytes,
        *,
        log_time: int,
        publish_time: int,
    ) -> None:
        """Append a ``message_type`` message already encoded as ``data`` on ``topic``.

        For a caller that encodes faster than protobuf's objects (the replay's overlays).
        """
        if self._finished:
            raise RecordingError(f"cannot write to {topic!r}: the recording is finished")
        if log_time < 0 or publish_time < 0:
            raise RecordingError(
                f"times must be non-negative nanoseconds, got log_time={log_time!r}, "
                f"publish_time={publish_time!r} on {topic!r}"
            )
        channel = self._channel(topic, message_type)
        try:
            self._writer.add_message(
                channel_id=channel.id,
                log_time=log_time,
                data=data,
                publish_time=publish_time,
                sequence=channel.sequence,
            )
        except OSError as err:
            raise RecordingError(f"cannot write a message on {topic!r}: {err}") from err
        channel.sequence = (channel.sequence + 1) & _SEQUENCE_MASK

    def write_image(
        self,
        jpeg: bytes,
        *,
        log_time: int,
        publish_time: int,
        frame_id: str = "camera",
        topic: str = topics.CAMERA_IMAGE,
        image_format: str = "jpeg",
    ) -> None:
        """Append a JPEG frame as ``foxglove.CompressedImage`` stamped with ``publish_time``."""
        image = CompressedImage(frame_id=frame_id, data=jpeg, format=image_format)
        image.timestamp.FromNanoseconds(publish_time)
        self.write(topic, image, log_time=log_time, publish_time=publish_time)

    def write_annotations(
        self,
        annotations: ImageAnnotations,
        *,
        log_time: int,
        publish_time: int,
        topic: str = topics.CAMERA_ANNOTATIONS,
    ) -> None:
        """Append overlay geometry (``foxglove.ImageAnnotations``)."""
        self.write(topic, annotations, log_time=log_time, publish_time=publish_time)

    def write_can_frame(self, frame: CanFrame, *, log_time: int) -> None:
        """Append a raw CAN frame on ``/can/raw``; ``publish_time`` is its ``timestamp``."""
        self.write(topics.CAN_RAW, frame, log_time=log_time, publish_time=frame.timestamp)

    def write_vehicle_speed(self, speed: VehicleSpeed, *, log_time: int) -> None:
        """Append a decoded speed on ``/vehicle/speed``; ``publish_time`` is its ``timestamp``."""
        self.write(topics.VEHICLE_SPEED, speed, log_time=log_time, publish_time=speed.timestamp)

    def write_aeb_state(self, state: AebState, *, log_time: int) -> None:
        """Append an AEBS1 state on ``/vehicle/aeb``; ``publish_time`` is its ``timestamp``."""
        self.write(topics.AEB_STATE, state, log_time=log_time, publish_time=state.timestamp)

    def write_brake_request(self, request: BrakeRequest, *, log_time: int) -> None:
        """Append an XBR request on ``/vehicle/brake_request``, published at its ``timestamp``."""
        self.write(topics.BRAKE_REQUEST, request, log_time=log_time, publish_time=request.timestamp)

    def write_detector_result(
        self, result: DetectorResult, *, log_time: int, live: bool = False
    ) -> None:
        """Append a result on ``/detector/result`` (``/detector/live_result`` when ``live``)."""
        topic = topics.DETECTOR_LIVE_RESULT if live else topics.DETECTOR_RESULT
        self.write(topic, result, log_time=log_time, publish_time=result.timestamp)

    def write_gate_decision(self, decision: GateDecision, *, log_time: int) -> None:
        """Append a gate decision on ``/gate/decision``; ``publish_time`` is its ``timestamp``."""
        self.write(
            topics.GATE_DECISION, decision, log_time=log_time, publish_time=decision.timestamp
        )

    def write_ground_truth(self, label: GroundTruthLabel, *, log_time: int) -> None:
        """Append a label on ``/ground_truth/label``; ``publish_time`` is its ``timestamp``."""
        self.write(
            topics.GROUND_TRUTH_LABEL, label, log_time=log_time, publish_time=label.timestamp
        )

    def write_status(self, status: RecorderStatus, *, log_time: int) -> None:
        """Append a recorder event on ``/recorder/status``, published at its ``timestamp``."""
        self.write(topics.RECORDER_STATUS, status, log_time=log_time, publish_time=status.timestamp)

    def add_attachment(
        self, name: str, data: bytes, *, media_type: str, log_time: int, create_time: int = 0
    ) -> None:
        """Attach a file (a snapshot, a DBC...) to the recording."""
        if self._finished:
            raise RecordingError(f"cannot attach {name!r}: the recording is finished")
        try:
            self._writer.add_attachment(
                create_time=create_time,
                log_time=log_time,
                name=name,
                media_type=media_type,
                data=data,
            )
        except OSError as err:
            raise RecordingError(f"cannot write attachment {name!r}: {err}") from err

    def flush(self) -> None:
        """Close the chunk in progress and flush the stream, so a crash loses nothing before."""
        if self._finished:
            return
        try:
            self._writer.flush()  # type: ignore[no-untyped-call]
        except OSError as err:
            raise RecordingError(f"cannot flush the recording: {err}") from err

    def finish(self) -> None:
        """Write the last chunk, the summary and the footer; later calls do nothing."""
        if self._finished:
            return
        self._finished = True
        try:
            self._writer.finish()  # type: ignore[no-untyped-call]
        except OSError as err:
            raise RecordingError(f"cannot finish the recording: {err}") from err
