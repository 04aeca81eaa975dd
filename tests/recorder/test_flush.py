"""Bounded loss: a new segment is readable at once; each flush puts the open chunk on disk."""

from __future__ import annotations

import io
from pathlib import Path

from zsd_replay.recorder import RecorderConfig
from zsd_replay.recorder.segments import SegmentFile
from zsd_replay.recording import RecordingMetadata, RecordingReader
from zsd_replay.recording import messages as pb

META = RecordingMetadata("v", "camera", 160, 120, "default")


def _on_disk(path: Path) -> RecordingReader:
    # What another process (a restart after a power cut) would read: the bytes on disk.
    return RecordingReader(io.BytesIO(path.read_bytes()), scan=True)


def test_a_new_segment_has_its_header_and_metadata_on_disk_before_any_message(
    tmp_path: Path,
) -> None:
    segment = SegmentFile(tmp_path, metadata=META, start_ns=10**18, index=0, config_toml="a = 1\n")
    try:
        reader = _on_disk(segment.open_path)
        assert reader.metadata() is not None and reader.config_text() == "a = 1\n"
        for i in range(50):
            frame = pb.CanFrame(timestamp=i, arbitration_id=0x100, data=bytes(8))
            segment.write("/can/raw", frame, log_time=10**18 + i, publish_time=i)
        assert _on_disk(segment.open_path).report.messages_recovered == 0  # in the open chunk
        segment.flush()
        assert _on_disk(segment.open_path).report.messages_recovered == 50
    finally:
        segment.close()


def test_the_recorder_flushes_at_least_every_half_second_by_default(tmp_path: Path) -> None:
    assert RecorderConfig(tmp_path).flush_interval_s <= 0.5
