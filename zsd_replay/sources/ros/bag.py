"""ROS 1 and rosbag2 bags, read without ROS: camera frames, CAN frames and speed as records.

``rosbags`` (pure Python) reads ROS 1 ``.bag``, rosbag2 MCAP and SQLite ``.db3`` storage
(a bare file or a rosbag2 directory with its ``metadata.yaml``) and decodes messages from
the definitions the bag carries, else from its own tables of the ROS distributions'
standard types. Topics are chosen by a :class:`~zsd_replay.sources.ros.topic_map.TopicMap`, or by
message type where there is none.
"""

from __future__ import annotations

import dataclasses
import math
import os
import sqlite3
import struct
import zlib
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any, TypeAlias

import apsw
import can
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.interfaces import Connection, MessageDefinitionFormat
from rosbags.rosbag1 import ReaderError as Rosbag1Error
from rosbags.rosbag2 import ReaderError as Rosbag2Error
from rosbags.serde import SerdeError
from rosbags.typesys import Stores, TypesysError, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from zsd_replay.errors import SourceError
from zsd_replay.sources.ros.images import compressed_format, raw_to_bgr
from zsd_replay.sources.ros.kind import (
    BAG_FORMATS,
    ROS_PROFILES,
    is_bag,
    is_ros_bag,
    mcap_profile,
)
from zsd_replay.sources.ros.topic_map import SpeedField, TimeSource, TopicMap
from zsd_replay.sources.video import encode_jpeg
from zsd_replay.vehicle.j1939 import SPEED_MAX_KMH

__all__ = [
    "BAG_FORMATS",
    "CAMERA_TYPES",
    "CAN_FRAME_TYPE",
    "COMPRESSED_IMAGE_TYPE",
    "RAW_IMAGE_TYPE",
    "BagCanFrame",
    "BagChannel",
    "BagImage",
    "BagRecord",
    "BagSpeed",
    "BagTopic",
    "RosBag",
    "default_typestore",
    "is_bag",
    "is_ros_bag",
    "mcap_profile",
]

COMPRESSED_IMAGE_TYPE = "sensor_msgs/msg/CompressedImage"
RAW_IMAGE_TYPE = "sensor_msgs/msg/Image"
CAMERA_TYPES = (COMPRESSED_IMAGE_TYPE, RAW_IMAGE_TYPE)
"""Message types a camera topic may carry."""
CAN_FRAME_TYPE = "can_msgs/msg/Frame"
"""The CAN frame ros2_socketcan (and ROS 1 socketcan_bridge) publishes."""

# can_msgs is not among rosbags' standard types; a bag without definitions still reads.
_CAN_FRAME_MSG = """std_msgs/Header header
uint32 id
bool is_rtr
bool is_extended
bool is_error
uint8 dlc
uint8[8] data
"""

# What rosbags and the storage below it raise on a damaged, torn or foreign bag.
_BAG_ERRORS = (
    AnyReaderError,
    Rosbag1Error,
    Rosbag2Error,
    SerdeError,
    TypesysError,
    OSError,
    ValueError,
    KeyError,
    IndexError,
    AssertionError,
    struct.error,
    zlib.error,
    apsw.Error,  # rosbags' SQLite (.db3) storage
    sqlite3.Error,
)


@dataclass(frozen=True, slots=True)
class BagTopic:
    """A topic of a bag: its name, message type and message count."""

    name: str
    msgtype: str
    count: int


@dataclass(frozen=True, slots=True)
class BagImage:
    """A camera frame: JPEG or PNG bytes (raw images are encoded to JPEG)."""

    log_time: int
    publish_time: int
    topic: str
    frame_id: str
    format: str
    data: bytes


@dataclass(frozen=True, slots=True)
class BagCanFrame:
    """A CAN frame as python-can's message, its ``timestamp`` the header stamp (s)."""

    log_time: int
    publish_time: int
    topic: str
    frame: can.Message


@dataclass(frozen=True, slots=True)
class BagSpeed:
    """The vehicle speed read from the topic map's field, in km/h (None: not a number)."""

    log_time: int
    publish_time: int
    topic: str
    speed_kmh: float | None


BagRecord: TypeAlias = BagImage | BagCanFrame | BagSpeed


@dataclass(frozen=True, slots=True)
class BagChannel:
    """A bag topic as MCAP names it: schema name, schema encoding and text, message encoding."""

    topic: str
    schema_name: str
    schema_encoding: str
    schema: bytes
    message_encoding: str


def default_typestore() -> Typestore:
    """The types used where a bag carries no definitions: the newest ROS 2 ones and can_msgs."""
    store = get_typestore(Stores.LATEST)
    store.register(get_types_from_msg(_CAN_FRAME_MSG, CAN_FRAME_TYPE))
    return store


def _format_name(path: Path) -> str:
    return "rosbag2 folder" if path.is_dir() else BAG_FORMATS.get(path.suffix.lower(), "bag")


def _detail(err: BaseException) -> str:
    text = " ".join(str(a) for a in err.args) if err.args else str(err)
    text = text.strip().splitlines()[0] if text.strip() else type(err).__name__
    return text


def _stamp_ns(message: Any) -> int:
    header = getattr(message, "header", None)
    stamp = getattr(header, "stamp", None)
    if stamp is None:
        return 0
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _field_names(value: Any) -> str:
    if dataclasses.is_dataclass(value):
        names = [f.name for f in dataclasses.fields(value) if not f.name.startswith("__")]
        return ", ".join(names) or "none"
    return "none"


class RosBag:
    """A bag opened for reading its camera, CAN and speed topics as :data:`BagRecord` s.

    ``camera_topic`` (else the topic map's) picks the camera; without either, the one
    topic of a camera type is taken, and several are an error asking to choose. CAN is
    read from the topic map's ``can.topics``, else from every ``can_msgs/msg/Frame`` topic.
    Every failure is a ``SourceError`` naming the bag.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        topic_map: TopicMap | None = None,
        *,
        camera_topic: str | None = None,
        jpeg_quality: int = 90,
    ) -> None:
        self.path = Path(path)
        self.topic_map = topic_map or TopicMap()
        self._quality = jpeg_quality
        self._name = f"{self.path} ({_format_name(self.path)})"
        if not self.path.exists():
            raise SourceError(f"{self.path}: no such bag")
        profile = mcap_profile(self.path) if self.path.is_file() else None
        if profile is not None and profile not in ROS_PROFILES:
            raise SourceError(
                f"{self.path}: an MCAP file but not a ROS bag (its profile is {profile!r}, "
                "not 'ros2'); a zsd-replay recording is read as it is, without import"
            )
        try:
            self._reader = AnyReader([self.path], default_typestore=default_typestore())
            self._reader.open()
        except _BAG_ERRORS as err:
            raise SourceError(
                f"{self._name}: cannot be read (torn, damaged or not a bag?): {_detail(err)}"
            ) from err
        try:
            self.topics = self._read_topics()
            self.camera_topic = self._resolve_camera(camera_topic or self.topic_map.camera_topic)
            self.can_topics = self._resolve_can()
            self.speed = self.topic_map.speed
            if self.speed is not None:
                self._require(self.speed.topic, "speed.topic")
        except BaseException:
            self.close()
            raise

    # -- topics ----------------------------------------------------------------------------

    def _read_topics(self) -> tuple[BagTopic, ...]:
        topics = []
        for name, info in sorted(self._reader.topics.items()):
            if info.msgtype is None:
                types = sorted({c.msgtype for c in info.connections})
                raise SourceError(f"{self._name}: topic {name!r} carries several types {types!r}")
            topics.append(BagTopic(name, info.msgtype, info.msgcount))
        return tuple(topics)

    def _listing(self) -> str:
        return ", ".join(f"{t.name} ({t.msgtype})" for t in self.topics) or "none"

    def _type_of(self, topic: str) -> str | None:
        return next((t.msgtype for t in self.topics if t.name == topic), None)

    def _require(self, topic: str, key: str, types: Sequence[str] = ()) -> str:
        msgtype = self._type_of(topic)
        if msgtype is None:
            raise SourceError(
                f"{self._name}: {key} {topic!r} is not in the bag (topics: {self._listing()})"
            )
        if types and msgtype not in types:
            raise SourceError(
                f"{self._name}: {key} {topic!r} carries {msgtype}, not {' or '.join(types)}"
            )
        if msgtype not in self._reader.typestore.fielddefs:
            raise SourceError(
                f"{self._name}: {key} {topic!r} carries {msgtype}, whose definition is neither "
                "in the bag nor among the standard ROS types; record it with a rosbag2 that "
                "stores definitions (Iron or later) or with ROS 1"
            )
        return msgtype

    def _resolve_camera(self, wanted: str | None) -> str:
        if wanted is not None:
            self._require(wanted, "camera topic", CAMERA_TYPES)
            return wanted
        cameras = [t for t in self.topics if t.msgtype in CAMERA_TYPES]
        if not cameras:
            raise SourceError(
                f"{self._name}: no camera topic ({' or '.join(CAMERA_TYPES)}; topics: "
                f"{self._listing()})"
            )
        if len(cameras) > 1:
            names = ", ".join(t.name for t in cameras)
            raise SourceError(
                f"{self._name}: several camera topics ({names}): choose one with --camera-topic "
                "or [camera] topic in a topic map (--topic-map)"
            )
        self._require(cameras[0].name, "camera topic", CAMERA_TYPES)
        return cameras[0].name

    def _resolve_can(self) -> tuple[str, ...]:
        wanted = self.topic_map.can_topics
        if wanted is None:
            return tuple(t.name for t in self.topics if t.msgtype == CAN_FRAME_TYPE)
        for topic in wanted:
            self._require(topic, "can topic", (CAN_FRAME_TYPE,))
        return wanted

    # -- records ---------------------------------------------------------------------------

    def _times(self, log_time: int, message: Any) -> tuple[int, int]:
        stamp = _stamp_ns(message)
        publish = stamp if stamp > 0 else log_time
        if self.topic_map.time is TimeSource.HEADER:
            return publish, publish
        return log_time, publish

    def _image(self, topic: str, msgtype: str, log_time: int, message: Any) -> BagImage:
        log, publish = self._times(log_time, message)
        frame_id = str(message.header.frame_id)
        if msgtype == COMPRESSED_IMAGE_TYPE:
            data = bytes(message.data)
            fmt = compressed_format(data, str(message.format), topic=f"{self._name} {topic}")
            return BagImage(log, publish, topic, frame_id, fmt, data)
        bgr = raw_to_bgr(
            message.data,
            encoding=str(message.encoding),
            width=int(message.width),
            height=int(message.height),
            step=int(message.step),
            is_bigendian=bool(message.is_bigendian),
            topic=f"{self._name} {topic}",
        )
        return BagImage(log, publish, topic, frame_id, "jpeg", encode_jpeg(bgr, self._quality))

    def _can(self, topic: str, log_time: int, message: Any) -> BagCanFrame:
        log, publish = self._times(log_time, message)
        dlc = min(int(message.dlc), 8)
        frame = can.Message(
            timestamp=publish / 1e9,
            arbitration_id=int(message.id),
            is_extended_id=bool(message.is_extended),
            is_remote_frame=bool(message.is_rtr),
            is_error_frame=bool(message.is_error),
            dlc=dlc,
            data=bytes(message.data)[:dlc],
            channel=topic,
            check=False,
        )
        return BagCanFrame(log, publish, topic, frame)

    def _speed(self, speed: SpeedField, log_time: int, message: Any) -> BagSpeed:
        log, publish = self._times(log_time, message)
        value = message
        for depth, name in enumerate(speed.field):
            if not hasattr(value, name) or not dataclasses.is_dataclass(value):
                where = ".".join(speed.field[:depth]) or "the message"
                raise SourceError(
                    f"{self._name}: speed.field {speed.path!r}: {where} of {speed.topic!r} has no "
                    f"field {name!r} (has: {_field_names(value)})"
                )
            value = getattr(value, name)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise SourceError(
                f"{self._name}: speed.field {speed.path!r} of {speed.topic!r} is "
                f"{type(value).__name__}, not a number"
            )
        kmh = abs(float(value) * speed.scale)
        # abs: a reversing truck's negative speed must not read as standing to the gate.
        # Above what CCVS1 can carry it is no speed but a wrong field or scale (a stamp's
        # seconds read as 1.7e9 km/h, valid; audit): not available, which the gate passes.
        plausible = math.isfinite(kmh) and kmh <= SPEED_MAX_KMH
        return BagSpeed(log, publish, speed.topic, kmh if plausible else None)

    def records(self) -> Iterator[BagRecord]:
        """The camera frames, CAN frames and speeds, in the bag's log-time order."""
        kinds: dict[str, str] = {self.camera_topic: "camera"}
        kinds.update({topic: "can" for topic in self.can_topics})
        if self.speed is not None:
            kinds[self.speed.topic] = "speed"
        connections: list[Connection] = [c for c in self._reader.connections if c.topic in kinds]
        messages = self._reader.messages(connections=connections)
        while True:
            # Only the bag's own reading is guarded: an error of the mapping below is a bug.
            try:
                item = next(messages, None)
                if item is None:
                    return
                connection, log_time, raw = item
                message = self._reader.deserialize(raw, connection.msgtype)
            except _BAG_ERRORS as err:
                raise SourceError(f"{self._name}: damaged or torn: {_detail(err)}") from err
            kind = kinds[connection.topic]
            if kind == "camera":
                yield self._image(connection.topic, connection.msgtype, log_time, message)
            elif kind == "can":
                yield self._can(connection.topic, log_time, message)
            elif self.speed is not None:
                yield self._speed(self.speed, log_time, message)

    def _channel(self, connection: Connection) -> BagChannel | None:
        ros1 = not self._reader.is2
        msgdef = connection.msgdef
        if msgdef.format == MessageDefinitionFormat.NONE:
            try:
                text, _ = self._reader.typestore.generate_msgdef(
                    connection.msgtype, ros_version=1 if ros1 else 2
                )
            except TypesysError:
                return None  # a type known nowhere: nothing to describe it with
            encoding = "ros1msg" if ros1 else "ros2msg"
        else:
            text = msgdef.data
            if ros1:
                encoding = "ros1msg"
            else:
                idl = msgdef.format == MessageDefinitionFormat.IDL
                encoding = "ros2idl" if idl else "ros2msg"
        # ROS 1 names a type pkg/Type; rosbags normalises every name to pkg/msg/Type.
        name = connection.msgtype.replace("/msg/", "/", 1) if ros1 else connection.msgtype
        return BagChannel(
            connection.topic, name, encoding, text.encode("utf-8"), "ros1" if ros1 else "cdr"
        )

    def raw_messages(self) -> Iterator[tuple[BagChannel, int, bytes]]:
        """Every message of the bag undecoded, with its channel, in log-time order.

        A topic whose type has no definition in the bag nor among the standard types is
        left out (it could not be described to a reader).
        """
        channels = {c.id: self._channel(c) for c in self._reader.connections}
        messages = self._reader.messages()
        while True:
            try:
                item = next(messages, None)
            except _BAG_ERRORS as err:
                raise SourceError(f"{self._name}: damaged or torn: {_detail(err)}") from err
            if item is None:
                return
            connection, log_time, raw = item
            channel = channels[connection.id]
            if channel is not None:
                yield channel, log_time, bytes(raw)

    # -- life cycle ------------------------------------------------------------------------

    def close(self) -> None:
        """Close the bag; later calls do nothing."""
        reader = getattr(self, "_reader", None)
        if reader is not None and reader.stack is not None:
            reader.close()

    def __enter__(self) -> RosBag:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
