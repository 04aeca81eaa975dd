"""The ``zsd_replay`` metadata record that describes a recording."""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from dataclasses import dataclass

from zsd_replay import __version__
from zsd_replay.errors import RecordingError

__all__ = [
    "CONFIG_ATTACHMENT",
    "FORMAT_VERSION",
    "METADATA_NAME",
    "RECOVERED_NAME",
    "RecordingMetadata",
    "config_hash",
]

METADATA_NAME = "zsd_replay"
"""Name of the MCAP metadata record written by ``RecordingWriter``."""
CONFIG_ATTACHMENT = "config.toml"
"""Name of the attachment that holds the configuration in force."""
RECOVERED_NAME = "zsd_recovered"
"""The metadata record ``recover`` writes into a file rewritten after a loss: what was lost."""
FORMAT_VERSION = "2"
"""Version of the recording layout (topics, schemas, metadata keys); 2 seals the metadata."""


def config_hash(config_toml: str) -> str:
    """Return the SHA-256 hex digest of the configuration text (UTF-8)."""
    return hashlib.sha256(config_toml.encode("utf-8")).hexdigest()


@dataclass(frozen=True, slots=True)
class RecordingMetadata:
    """What a recording is: vehicle, camera, ROI profile, software and configuration."""

    vehicle_id: str
    camera_name: str
    width: int
    height: int
    roi_profile: str
    software_version: str = __version__
    config_hash: str = ""
    recording_id: str = ""
    segment_index: int = 0

    @property
    def resolution(self) -> str:
        """``"WxH"``, as written in the record."""
        return f"{self.width}x{self.height}"

    def to_record(self) -> dict[str, str]:
        """Return the string map stored in the MCAP metadata record."""
        return {
            "format_version": FORMAT_VERSION,
            "vehicle_id": self.vehicle_id,
            "camera_name": self.camera_name,
            "resolution": self.resolution,
            "roi_profile": self.roi_profile,
            "software_version": self.software_version,
            "config_hash": self.config_hash,
            "recording_id": self.recording_id,
            "segment_index": str(self.segment_index),
        }

    @classmethod
    def from_record(cls, record: Mapping[str, str]) -> RecordingMetadata:
        """Parse the string map of a metadata record; raise ``RecordingError`` if malformed."""
        try:
            width_text, height_text = record["resolution"].split("x")
            return cls(
                vehicle_id=record["vehicle_id"],
                camera_name=record["camera_name"],
                width=int(width_text),
                height=int(height_text),
                roi_profile=record["roi_profile"],
                software_version=record.get("software_version", ""),
                config_hash=record.get("config_hash", ""),
                recording_id=record.get("recording_id", ""),
                segment_index=int(record.get("segment_index", "0")),
            )
        except (KeyError, ValueError) as err:
            raise RecordingError(
                f"metadata record {METADATA_NAME!r} is malformed ({err!r}): {dict(record)!r}"
            ) from err
