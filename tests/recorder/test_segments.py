"""Segment rotation, the open marker, crash-left segments recovered on start, the disk guard."""

from __future__ import annotations

import io
import threading
from pathlib import Path

from tests.recorder.conftest import GeneratedCamera, read_all
from zsd_replay.recorder import Recorder, RecorderClock, RecorderConfig, segment_name
from zsd_replay.recorder.segments import (
    INDEX_BASE_NAME,
    closed_segments,
    next_segment_index,
    segment_index,
)
from zsd_replay.recording import RecordingMetadata, RecordingReader, RecordingWriter, topics
from zsd_replay.recording import messages as pb

Kind = pb.RecorderStatus.Kind
META = RecordingMetadata("old", "camera", 160, 120, "default")


def _run(cfg: RecorderConfig, **kwargs):
    return Recorder(cfg, camera=GeneratedCamera, **kwargs).run(threading.Event())


def _statuses(paths) -> list[pb.RecorderStatus]:
    return [m.message for p in paths for m in read_all(p) if m.topic == topics.RECORDER_STATUS]


def test_segments_rotate_by_seconds(tmp_path: Path) -> None:
    cfg = RecorderConfig(tmp_path, vehicle_id="t/1", segment_seconds=0.4, duration_s=1.5)
    result = _run(cfg)
    assert len(result.segments) >= 3
    # nothing left .open; beside the segments only the folder's index base (0: it was empty)
    assert sorted(p for p in tmp_path.iterdir() if p.name != INDEX_BASE_NAME) == sorted(
        result.segments
    )
    assert (tmp_path / INDEX_BASE_NAME).read_text() == "0\n"
    assert [p.name.split("_")[0] for p in result.segments] == ["t-1"] * len(result.segments)
    indexes = [int(p.stem.split("_")[-1]) for p in result.segments]
    assert indexes == list(range(len(indexes)))
    frames = 0
    for path in result.segments:
        reader = RecordingReader(path.open("rb"))
        assert reader.report.complete
        meta = reader.metadata()
        assert meta is not None and meta.segment_index == int(path.stem.split("_")[-1])
        times = [m.log_time for m in reader.messages([topics.CAMERA_IMAGE])]
        frames += len(times)
        assert times and max(times) - min(times) < 0.4e9 + 0.05e9
    assert frames == result.stats.frames_recorded == result.stats.frames_captured
    kinds = [s.kind for s in _statuses(result.segments)]
    assert kinds.count(Kind.KIND_SEGMENT_STARTED) == len(result.segments) - 1


def test_segments_rotate_by_bytes(tmp_path: Path) -> None:
    limit = 60_000
    cfg = RecorderConfig(tmp_path, segment_bytes=limit, duration_s=1.2, jpeg_quality=95)
    result = _run(cfg)
    sizes = [p.stat().st_size for p in result.segments]
    assert len(sizes) >= 3
    assert all(0.8 * limit <= s < limit + 40_000 for s in sizes[:-1]), sizes
    assert sum(len(read_all(p)) for p in result.segments) > 0


def _old_segment(directory: Path, start_s: int, index: int, size: int, *, event: bool) -> Path:
    path = directory / segment_name("old", start_s * 10**9, index, event=event)
    with path.open("wb") as stream, RecordingWriter(stream, metadata=META) as writer:
        writer.add_attachment("pad", bytes(size), media_type="application/octet-stream", log_time=0)
    return path


def test_disk_guard_deletes_oldest_non_event_segments(tmp_path: Path) -> None:
    mb = 1_000_000
    event = _old_segment(tmp_path, 1_000_000_000, 0, mb, event=True)  # the oldest of all
    regular = [_old_segment(tmp_path, 1_000_000_100 + i, i, mb, event=False) for i in range(3)]
    capacity = 10 * mb
    # Two of the four old files must go: the floor, and room for the open segment to grow
    # as large as the newest closed one (1 MB).
    floor = capacity - int(3.5 * mb)

    def free_bytes(directory: Path) -> int:
        return capacity - sum(p.stat().st_size for p in directory.iterdir())

    cfg = RecorderConfig(tmp_path, min_free_bytes=floor, duration_s=0.5)
    result = _run(cfg, free_bytes=free_bytes)
    assert list(result.deleted) == regular[:2]
    assert event.exists() and regular[2].exists()
    assert result.stats.files_deleted == 2
    guard = [s for s in _statuses(result.segments) if s.kind == Kind.KIND_DISK_GUARD_DELETED]
    assert len(guard) == 1 and regular[0].name in guard[0].message
    assert regular[1].name in guard[0].message and event.name not in guard[0].message


def test_crash_left_open_segment_is_recovered_on_start(tmp_path: Path) -> None:
    buf = io.BytesIO()
    writer = RecordingWriter(buf, metadata=META, chunk_size=2048)
    for i in range(200):
        frame = pb.CanFrame(timestamp=i, arbitration_id=0x100, data=bytes(8))
        writer.write_can_frame(frame, log_time=10**18 + i * 10**6)
    writer.flush()
    torn = buf.getvalue()
    torn = torn[: len(torn) * 3 // 5]  # the writer died in the middle of a chunk
    left = tmp_path / (segment_name("old", 10**18, 0) + ".open")
    left.write_bytes(torn)

    result = _run(RecorderConfig(tmp_path, duration_s=0.3))
    assert not left.exists()
    closed = left.with_name(left.name.removesuffix(".open"))
    assert [r.path for r in result.recovered] == [closed]
    reader = RecordingReader(closed.open("rb"))
    assert reader.report.complete
    recovered = list(reader.messages())
    assert 0 < len(recovered) == result.recovered[0].messages < 200
    assert [m.message.timestamp for m in recovered] == list(range(len(recovered)))
    notes = [s.message for s in _statuses(result.segments) if s.kind == Kind.KIND_STARTED]
    assert any(left.name in note and "recovered" in note for note in notes)


def test_the_disk_guard_deletes_by_index_when_the_clock_came_back_wrong(tmp_path: Path) -> None:
    """A truck's clock that came back at 2000-01-01 (a flat RTC battery) names the new
    segments before the old ones: by name the guard deleted the new drive, segment after
    segment, and kept the old. The indices run on across restarts, and the guard deletes
    by them."""
    mb = 1_000_000
    y2026, y2000 = 1_797_000_000, 946_684_800
    old = [_old_segment(tmp_path, y2026 + 60 * i, i, mb, event=False) for i in range(3)]
    # room at start for the floor and the open segment to grow as large as the newest (1 MB),
    # and 50 kB: the new segments cross the floor after a segment or two
    capacity = int(4.55 * mb)

    def free_bytes(directory: Path) -> int:
        return capacity - sum(p.stat().st_size for p in directory.iterdir())

    clock = RecorderClock(wall_ns=y2000 * 10**9)  # the clock after the battery went flat
    cfg = RecorderConfig(
        tmp_path, vehicle_id="old", min_free_bytes=mb // 2, segment_seconds=0.3, duration_s=1.3
    )
    result = _run(cfg, free_bytes=free_bytes, clock=clock)
    new = list(result.segments)
    assert len(new) >= 3 and all(p.name.startswith("old_20000101T") for p in new)
    assert [segment_index(p) for p in new] == list(range(3, 3 + len(new)))
    assert sorted(tmp_path.glob("*.mcap"))[0] == new[0]  # by name the new come first
    # the oldest drive went, the new one is whole
    assert result.deleted and set(result.deleted) <= set(old) and old[0] in result.deleted
    assert all(p.exists() for p in new)
    # and a restart goes on from there
    again = _run(RecorderConfig(tmp_path, vehicle_id="old", duration_s=0.3), clock=clock)
    assert [segment_index(p) for p in again.segments] == [3 + len(new)]
    assert next_segment_index(tmp_path) == 4 + len(new)


def test_segment_index_reads_every_kind_of_segment_name() -> None:
    name = segment_name("v", 10**18, 42)
    assert segment_index(Path(name)) == 42
    assert segment_index(Path(name + ".open")) == 42
    assert segment_index(Path(name + ".open.broken")) == 42
    assert segment_index(Path(segment_name("v", 10**18, 7, event=True))) == 7
    assert segment_index(Path("notes.mcap")) is None


def test_segments_recorded_before_indices_ran_on_stay_first_and_in_their_order(
    tmp_path: Path,
) -> None:
    """A folder recorded by runs that each counted from 0: the old segments share indices.
    By index they would interleave two drives; they stay ordered by name, before every
    segment recorded since."""
    mb = 1_000
    run1 = [_old_segment(tmp_path, 1_790_000_000 + 60 * i, i, mb, event=False) for i in range(3)]
    run2 = [_old_segment(tmp_path, 1_790_100_000 + 60 * i, i, mb, event=False) for i in range(2)]
    (tmp_path / "notes.mcap").write_bytes(b"")
    clock = RecorderClock(wall_ns=946_684_800 * 10**9)  # and the clock came back at 2000
    result = _run(RecorderConfig(tmp_path, vehicle_id="old", duration_s=0.3), clock=clock)
    [new] = result.segments
    assert segment_index(new) == 3 and (tmp_path / INDEX_BASE_NAME).read_text() == "3\n"
    assert closed_segments(tmp_path) == [tmp_path / "notes.mcap", *run1, *run2, new]
