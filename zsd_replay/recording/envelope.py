"""A message ready to be written, as the recorder, import and snapshots hand it over."""

from __future__ import annotations

from dataclasses import dataclass

from zsd_replay.recording.messages import ProtoMessage

__all__ = ["Envelope"]


@dataclass(frozen=True, slots=True)
class Envelope:
    """A message ready to be written: topic, protobuf message and its two times (ns)."""

    topic: str
    message: ProtoMessage
    log_time: int
    publish_time: int
