"""The topic map of a vehicle's bags: which ROS topics are the camera, the CAN bus and the speed.

A small TOML file per vehicle, parsed once into a frozen :class:`TopicMap`; every key is
optional (without a file the camera is found by its message type, CAN on every
``can_msgs/msg/Frame`` topic, and there is no speed besides what CAN carries)::

    time = "log_time"            # or "header": a message's header stamp where it has one

    [camera]
    topic = "/camera/left/image_raw/compressed"

    [can]
    topics = ["/can/from_can_bus"]

    [speed]
    topic = "/vehicle/twist"     # geometry_msgs/msg/TwistStamped
    field = "twist.linear.x"     # m/s
    scale = 3.6                  # to km/h
"""

from __future__ import annotations

import enum
import math
import re
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from zsd_replay.errors import ConfigError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["SpeedField", "TimeSource", "TopicMap", "load_topic_map", "parse_topic_map"]

_TOPIC = re.compile(r"^/?[A-Za-z_~{][A-Za-z0-9_/{}~]*$")
_FIELD = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_KEYS: Mapping[str, frozenset[str]] = {
    "": frozenset({"time", "camera", "can", "speed"}),
    "camera": frozenset({"topic"}),
    "can": frozenset({"topics"}),
    "speed": frozenset({"topic", "field", "scale"}),
}


class TimeSource(str, enum.Enum):
    """Which time a bag's message is recorded at."""

    LOG_TIME = "log_time"
    """When the bag recorder received it (the bag's own timestamp)."""
    HEADER = "header"
    """Its ``header.stamp`` where it has a non-zero one, else the log time."""


@dataclass(frozen=True, slots=True)
class SpeedField:
    """A numeric field of a message that carries the vehicle speed, and its scale to km/h."""

    topic: str
    field: tuple[str, ...]
    scale: float = 1.0

    @property
    def path(self) -> str:
        """The field as written in the topic map (``twist.linear.x``)."""
        return ".".join(self.field)


@dataclass(frozen=True, slots=True)
class TopicMap:
    """Where a vehicle's bags carry the camera, CAN and speed, and which time to use."""

    camera_topic: str | None = None
    can_topics: tuple[str, ...] | None = None
    speed: SpeedField | None = None
    time: TimeSource = TimeSource.LOG_TIME


def _topic(key: str, value: Any) -> str:
    if not isinstance(value, str) or not _TOPIC.match(value):
        raise ConfigError(f"{key} = {value!r}: must be a ROS topic name such as '/camera/image'")
    return value


def _table(key: str, value: Any) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ConfigError(f"{key} = {value!r}: must be a table")
    allowed = _KEYS[key]
    for name in value:
        if name not in allowed:
            where = f"{key}.{name}" if key else name
            raise ConfigError(f"{where}: unknown key (allowed: {', '.join(sorted(allowed))})")
    return value


def _speed(table: dict[str, Any]) -> SpeedField:
    for required in ("topic", "field"):
        if required not in table:
            raise ConfigError(f"speed.{required}: missing (speed needs topic and field)")
    topic = _topic("speed.topic", table["topic"])
    field = table["field"]
    parts = tuple(field.split(".")) if isinstance(field, str) else ()
    if not parts or not all(_FIELD.match(p) for p in parts):
        raise ConfigError(
            f"speed.field = {field!r}: must be a dotted field path such as 'twist.linear.x'"
        )
    scale = table.get("scale", 1.0)
    if isinstance(scale, bool) or not isinstance(scale, int | float):
        raise ConfigError(f"speed.scale = {scale!r}: must be a number (3.6 for m/s to km/h)")
    if not math.isfinite(scale) or scale <= 0:
        raise ConfigError(f"speed.scale = {scale!r}: must be a finite number > 0")
    return SpeedField(topic, parts, float(scale))


def parse_topic_map(text: str, *, source: str = "<topic map>") -> TopicMap:
    """Parse and validate a topic map; unknown keys and bad values are one-line errors."""
    try:
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{source}: not valid TOML: {err}") from err
    try:
        root = _table("", table)
        time_text = root.get("time", TimeSource.LOG_TIME.value)
        try:
            time = TimeSource(time_text)
        except ValueError as err:
            allowed = ", ".join(repr(t.value) for t in TimeSource)
            raise ConfigError(f"time = {time_text!r}: must be one of {allowed}") from err
        camera_topic = None
        if "camera" in root:
            camera = _table("camera", root["camera"])
            if "topic" in camera:
                camera_topic = _topic("camera.topic", camera["topic"])
        can_topics = None
        if "can" in root:
            can = _table("can", root["can"])
            if "topics" in can:
                names = can["topics"]
                if not isinstance(names, list):
                    raise ConfigError(f"can.topics = {names!r}: must be an array of topic names")
                can_topics = tuple(_topic("can.topics", name) for name in names)
        speed = _speed(_table("speed", root["speed"])) if "speed" in root else None
    except ConfigError as err:
        raise ConfigError(f"{source}: {err}") from err
    return TopicMap(camera_topic=camera_topic, can_topics=can_topics, speed=speed, time=time)


def load_topic_map(path: Path) -> TopicMap:
    """Read and validate a topic map file."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        detail = err.strerror if isinstance(err, OSError) and err.strerror else err
        raise ConfigError(f"{path}: cannot read the topic map: {detail}") from err
    return parse_topic_map(text, source=str(path))
