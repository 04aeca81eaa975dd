"""Real bags for the tests, written by rosbags (ROS 1 .bag, rosbag2 MCAP and .db3) and by
mcap-ros2-support (a bare ROS 2 MCAP, as Foxglove's tools write it)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import can
import numpy as np
from mcap_ros2.writer import Writer as McapRos2Writer
from rosbags.rosbag1 import Writer as Ros1Writer
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Ros2Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

CAN_FRAME_MSG = """std_msgs/Header header
uint32 id
bool is_rtr
bool is_extended
bool is_error
uint8 dlc
uint8[8] data
"""

#: A vendor's speed message, as a fleet's own driver might publish it.
VENDOR_SPEED_MSG = """std_msgs/Header header
float32 speed_mps
uint8 quality
"""
VENDOR_SPEED_TYPE = "acme_msgs/msg/WheelSpeed"

#: Every way a bag is written here: rosbags' three formats (bare file or rosbag2 folder)
#: and mcap-ros2-support's bare MCAP.
KINDS = ("mcap", "db3", "bag", "mcap-dir", "mcap-ros2")


def typestore(ros1: bool) -> Typestore:
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    store.register(get_types_from_msg(CAN_FRAME_MSG, "can_msgs/msg/Frame"))
    store.register(get_types_from_msg(VENDOR_SPEED_MSG, VENDOR_SPEED_TYPE))
    return store


@dataclass(frozen=True)
class Msg:
    """One message to write: topic, type, log time and its fields as plain values."""

    topic: str
    msgtype: str
    log_time: int
    fields: dict[str, Any]


def _stamp(ns: int) -> dict[str, int]:
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def header(stamp_ns: int, frame_id: str = "") -> dict[str, Any]:
    return {"stamp": _stamp(stamp_ns), "frame_id": frame_id}


def compressed(topic: str, log_time: int, data: bytes, *, stamp: int = 0, fmt: str = "jpeg") -> Msg:
    return Msg(
        topic,
        "sensor_msgs/msg/CompressedImage",
        log_time,
        {"header": header(stamp, "cam"), "format": fmt, "data": data},
    )


def raw_image(
    topic: str, log_time: int, pixels: np.ndarray, encoding: str, *, stamp: int = 0
) -> Msg:
    height, width = pixels.shape[:2]
    step = pixels.strides[0]
    return Msg(
        topic,
        "sensor_msgs/msg/Image",
        log_time,
        {
            "header": header(stamp, "cam"),
            "height": height,
            "width": width,
            "encoding": encoding,
            "is_bigendian": 0,
            "step": step,
            "data": pixels.tobytes(),
        },
    )


def can_frame(topic: str, log_time: int, frame: can.Message, *, stamp: int = 0) -> Msg:
    data = bytes(frame.data).ljust(8, b"\0")
    return Msg(
        topic,
        "can_msgs/msg/Frame",
        log_time,
        {
            "header": header(stamp, "can0"),
            "id": frame.arbitration_id,
            "is_rtr": frame.is_remote_frame,
            "is_extended": frame.is_extended_id,
            "is_error": frame.is_error_frame,
            "dlc": frame.dlc,
            "data": data,
        },
    )


def twist(topic: str, log_time: int, mps: float, *, stamp: int = 0) -> Msg:
    zero = {"x": 0.0, "y": 0.0, "z": 0.0}
    return Msg(
        topic,
        "geometry_msgs/msg/TwistStamped",
        log_time,
        {"header": header(stamp), "twist": {"linear": {**zero, "x": mps}, "angular": zero}},
    )


def odometry(topic: str, log_time: int, mps: float) -> Msg:
    zero = {"x": 0.0, "y": 0.0, "z": 0.0}
    pose = {"position": zero, "orientation": {**zero, "w": 1.0}}
    twist_ = {"linear": {**zero, "x": mps}, "angular": zero}
    return Msg(
        topic,
        "nav_msgs/msg/Odometry",
        log_time,
        {
            "header": header(0),
            "child_frame_id": "base_link",
            "pose": {"pose": pose, "covariance": [0.0] * 36},
            "twist": {"twist": twist_, "covariance": [0.0] * 36},
        },
    )


def vendor_speed(topic: str, log_time: int, mps: float) -> Msg:
    return Msg(
        topic, VENDOR_SPEED_TYPE, log_time, {"header": header(0), "speed_mps": mps, "quality": 3}
    )


def text(topic: str, log_time: int, value: str) -> Msg:
    return Msg(topic, "std_msgs/msg/String", log_time, {"data": value})


def _build(store: Typestore, msgtype: str, fields: dict[str, Any], ros1: bool) -> Any:
    """A rosbags message object of ``msgtype`` from plain fields (nested dicts, bytes)."""
    cls = store.types[msgtype]
    values: dict[str, Any] = {}
    for field in dataclasses.fields(cls):
        if field.name == "__msgtype__":
            continue
        if field.name == "seq" and msgtype == "std_msgs/msg/Header":
            values["seq"] = 0
            continue
        value = fields[field.name]
        if isinstance(value, dict):
            # fielddefs: (constants, [(name, (node type, nested type name)), ...])
            [(_, name)] = [d for n, d in store.fielddefs[msgtype][1] if n == field.name]
            value = _build(store, name, value, ros1)
        elif isinstance(value, bytes):
            value = np.frombuffer(value, np.uint8)
        elif isinstance(value, list):
            value = np.asarray(value, np.float64)
        values[field.name] = value
    return cls(**values)


def write_bag(path: Path, kind: str, messages: list[Msg]) -> Path:
    """Write ``messages`` as a bag of ``kind`` (one of :data:`KINDS`); return what to open."""
    if kind == "mcap-ros2":
        return _write_mcap_ros2(path.with_suffix(".mcap"), messages)
    ros1 = kind == "bag"
    store = typestore(ros1)
    if ros1:
        target = path.with_suffix(".bag")
        writer: Any = Ros1Writer(target)
    else:
        plugin = StoragePlugin.SQLITE3 if kind == "db3" else StoragePlugin.MCAP
        writer = Ros2Writer(path, version=9, storage_plugin=plugin)
    serialize = store.serialize_ros1 if ros1 else store.serialize_cdr
    with writer:
        connections: dict[str, Any] = {}
        for msg in messages:
            if msg.topic not in connections:
                connections[msg.topic] = writer.add_connection(
                    msg.topic, msg.msgtype, typestore=store
                )
            obj = _build(store, msg.msgtype, msg.fields, ros1)
            writer.write(connections[msg.topic], msg.log_time, serialize(obj, msg.msgtype))
    if ros1:
        return target
    if kind == "mcap-dir":
        return path
    return path / f"{path.name}.{'db3' if kind == 'db3' else 'mcap'}"


def _write_mcap_ros2(path: Path, messages: list[Msg]) -> Path:
    store = typestore(False)
    with path.open("wb") as stream:
        writer = McapRos2Writer(stream)
        schemas: dict[str, Any] = {}
        for msg in messages:
            if msg.msgtype not in schemas:
                text_, _ = store.generate_msgdef(msg.msgtype, ros_version=2)
                schemas[msg.msgtype] = writer.register_msgdef(msg.msgtype, text_)
            writer.write_message(
                msg.topic, schemas[msg.msgtype], msg.fields, log_time=msg.log_time,
                publish_time=msg.log_time,
            )  # fmt: skip
        writer.finish()
    return path


def strip_definitions(db3: Path) -> Path:
    """Make ``db3`` a bag as rosbag2 before Iron wrote it: no message definitions stored."""
    import sqlite3

    con = sqlite3.connect(db3)
    try:
        con.execute("DELETE FROM message_definitions")
        con.commit()
    finally:
        con.close()
    metadata = db3.parent / "metadata.yaml"
    metadata.unlink(missing_ok=True)
    return db3
