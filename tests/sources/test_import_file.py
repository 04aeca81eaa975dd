"""``import_file``: paths in, one recording out, and nothing left behind when it fails."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.test_import import FRAMES, _write_log, video  # noqa: F401  (fixture)
from zsd_replay.errors import SourceError, ZsdError
from zsd_replay.recording import open_recording, topics
from zsd_replay.sources.import_file import import_file


def test_import_file_writes_video_can_and_labels(tmp_path: Path, video: Path) -> None:  # noqa: F811
    log = tmp_path / "bus.blf"
    speeds = _write_log(log)
    labels = tmp_path / "labels.csv"
    labels.write_text("frame,state\n0,static\n5,moving\n", encoding="utf-8")
    out = tmp_path / "rec.mcap"
    report = import_file(video, out, can_log=log, labels=labels, vehicle_id="truck-7")
    assert (report.frames, report.labels) == (FRAMES, 2)
    assert report.vehicle_messages >= len(speeds)
    with open_recording(out) as reader:
        counts = {t.topic: t.message_count for t in reader.summary().topics}
        assert reader.metadata() is not None and reader.metadata().vehicle_id == "truck-7"
    assert counts[topics.CAMERA_IMAGE] == FRAMES and counts[topics.GROUND_TRUTH_LABEL] == 2


def test_unreadable_labels_fail_before_the_output_exists(tmp_path: Path, video: Path) -> None:  # noqa: F811
    labels = tmp_path / "labels.csv"
    labels.write_bytes(b"\xff\xfeframe,state\n")
    out = tmp_path / "rec.mcap"
    with pytest.raises(SourceError, match="cannot read labels"):
        import_file(video, out, labels=labels)
    with pytest.raises(SourceError, match="no such file"):
        import_file(tmp_path / "none.mp4", out)
    assert not out.exists()


def test_a_failing_import_leaves_the_output_as_it_was(tmp_path: Path, video: Path) -> None:  # noqa: F811
    labels = tmp_path / "labels.csv"
    labels.write_text("frame,state\n99,static\n", encoding="utf-8")  # beyond the video
    out = tmp_path / "rec.mcap"
    with pytest.raises(SourceError, match="frame 99"):
        import_file(video, out, labels=labels)
    assert list(tmp_path.iterdir()) == [labels]  # no output, no temporary file
    out.write_bytes(b"an older recording")
    with pytest.raises(SourceError, match="frame 99"):
        import_file(video, out, labels=labels)
    assert out.read_bytes() == b"an older recording"
    with pytest.raises(ZsdError, match="cannot write"):
        import_file(video, tmp_path / "no" / "dir" / "rec.mcap")
    assert not (tmp_path / "no").exists()
