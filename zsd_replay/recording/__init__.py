"""The recording format: protobuf messages in chunked, indexed MCAP files, and its tools."""

from zsd_replay.recording.damage import LostRecord
from zsd_replay.recording.info import CameraCanOffset, RecordingInfo, TopicStats, recording_info
from zsd_replay.recording.metadata import CONFIG_ATTACHMENT, METADATA_NAME, RecordingMetadata
from zsd_replay.recording.open import (
    camera_message_count,
    open_binary,
    open_recording,
    recover_file,
)
from zsd_replay.recording.reader import (
    AttachmentInfo,
    ChannelInfo,
    RawMessage,
    ReadReport,
    RecordedMessage,
    RecordingReader,
    RecordingSummary,
    TopicInfo,
    camera_topics,
    read_messages,
)
from zsd_replay.recording.recover import (
    RecoverOutcome,
    RecoverReport,
    describe_loss,
    recover,
    require_intact,
)
from zsd_replay.recording.writer import Compression, RecordingWriter

__all__ = [
    "CONFIG_ATTACHMENT",
    "METADATA_NAME",
    "AttachmentInfo",
    "CameraCanOffset",
    "ChannelInfo",
    "Compression",
    "LostRecord",
    "RawMessage",
    "ReadReport",
    "RecordedMessage",
    "RecordingInfo",
    "RecordingMetadata",
    "RecordingReader",
    "RecordingSummary",
    "RecordingWriter",
    "RecoverOutcome",
    "RecoverReport",
    "TopicInfo",
    "TopicStats",
    "camera_message_count",
    "camera_topics",
    "describe_loss",
    "open_binary",
    "open_recording",
    "read_messages",
    "recording_info",
    "recover",
    "recover_file",
    "require_intact",
]
