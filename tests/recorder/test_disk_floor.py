"""The disk floor is on by default; on a real, small tmpfs it deletes the oldest segments.

A full disk, at a restart or filled by another process while recording, loses nothing.
"""

from __future__ import annotations

import contextlib
import io
import os
import shutil
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from tests.recorder.conftest import GeneratedCamera, Running
from tests.recorder.test_segments import META, _old_segment, _run, _statuses
from zsd_replay.errors import OutputError
from zsd_replay.recorder import Recorder, RecorderConfig, segment_name
from zsd_replay.recorder.segments import (
    DEFAULT_FLOOR_BYTES,
    INDEX_BASE_NAME,
    OPEN_SUFFIX,
    DiskGuard,
    SegmentFile,
    default_floor_bytes,
    ensure_index_base,
)
from zsd_replay.recording import RecordingReader, RecordingWriter, topics
from zsd_replay.recording import messages as pb

Kind = pb.RecorderStatus.Kind
MIB = 1024 * 1024
ROOT = Path(__file__).resolve().parents[2]


def test_the_default_floor_is_300_mib_or_5_percent_of_the_disk(tmp_path: Path) -> None:
    total = shutil.disk_usage(tmp_path).total
    assert default_floor_bytes(tmp_path) == min(DEFAULT_FLOOR_BYTES, int(total * 0.05))
    assert default_floor_bytes(tmp_path / "not" / "yet") == default_floor_bytes(tmp_path)
    assert DiskGuard(tmp_path, None).min_free_bytes == default_floor_bytes(tmp_path)
    assert DiskGuard(tmp_path, 0).below_floor() is False  # 0: off
    assert RecorderConfig(tmp_path).min_free_bytes is None  # the default is the floor


def test_the_default_floor_deletes_and_says_so(tmp_path: Path) -> None:
    old = [_old_segment(tmp_path, 1_000_000_000 + i, i, 100_000, event=False) for i in range(3)]
    floor = default_floor_bytes(tmp_path)

    def free_bytes(directory: Path) -> int:
        # As if the disk were full but for the old segments' room.
        return floor - 150_000 + sum(100_000 for p in old if not p.exists())

    result = _run(RecorderConfig(tmp_path, duration_s=0.4), free_bytes=free_bytes)
    # Two make the floor; the third makes room for the open segment to grow as large.
    assert [p for p in old if not p.exists()] == old
    guard = [s for s in _statuses(result.segments) if s.kind == Kind.KIND_DISK_GUARD_DELETED]
    assert guard and old[0].name in guard[0].message
    started = [s.message for s in _statuses(result.segments) if s.kind == Kind.KIND_STARTED]
    assert any("disk floor" in m for m in started)


def test_the_guard_keeps_room_for_the_open_segment_to_grow(tmp_path: Path) -> None:
    # A floor of 150 KB under 1.2 MB segments: at the floor, the open segment alone filled
    # the disk and the recorder stopped on ENOSPC (found by an audit on a 3 MB tmpfs).
    old = [_old_segment(tmp_path, 1_000_000_000 + i, i, 1_200_000, event=False) for i in range(4)]
    free = {"bytes": 200_000}

    def free_bytes(directory: Path) -> int:
        return free["bytes"] + sum(1_200_000 for p in old if not p.exists())

    guard = DiskGuard(tmp_path, 150_000, free_bytes=free_bytes)
    assert 1_200_000 <= guard.reserve_bytes() < 1_210_000  # the newest segments' largest
    deleted = guard.enforce()
    assert deleted == old[:1]  # 200 KB + 1.2 MB free: the floor and a whole segment's room
    free["bytes"] = 1_400_000
    assert guard.enforce() == []


@pytest.fixture
def tmpfs(tmp_path: Path) -> Iterator[Path]:
    """An 8 MiB tmpfs, mounted for the test (needs root)."""
    if os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root")
    mount = shutil.which("mount")
    if mount is None:
        pytest.skip("no mount command")
    point = tmp_path / "small"
    point.mkdir()
    done = subprocess.run(
        [mount, "-t", "tmpfs", "-o", "size=8m", "tmpfs", str(point)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.strip()}")
    try:
        yield point
    finally:
        # Lazy: a failed test's traceback holds its files open, and the mount stayed.
        subprocess.run(["umount", "--lazy", str(point)], check=False)


def test_on_a_small_tmpfs_the_default_floor_makes_room(tmpfs: Path) -> None:
    # 3 old segments fill the 8 MiB but for less than the default floor (5 % = 0.4 MiB).
    old = [_old_segment(tmpfs, 1_000_000_000 + i, i, int(2.57 * MIB), event=False)
           for i in range(3)]  # fmt: skip
    assert shutil.disk_usage(tmpfs).free < default_floor_bytes(tmpfs)
    result = _run(RecorderConfig(tmpfs, duration_s=0.5))
    assert not old[0].exists() and old[2].exists()
    assert result.stats.files_deleted >= 1
    for path in result.segments:
        assert RecordingReader(path.open("rb")).report.complete
    guard = [s for s in _statuses(result.segments) if s.kind == Kind.KIND_DISK_GUARD_DELETED]
    assert guard and old[0].name in guard[0].message


def _crash_left(directory: Path, index: int, size: int) -> Path:
    """A segment a kill left open: ``size`` bytes of frames, torn in its last chunk."""
    rng = np.random.default_rng(index)
    buf = io.BytesIO()
    writer = RecordingWriter(buf, metadata=META, chunk_size=64 * 1024)
    for i in range(size // 20_000):
        jpeg = rng.integers(0, 256, 20_000, dtype=np.uint8).tobytes()  # not compressible
        writer.write_image(jpeg, log_time=10**18 + i * 50_000_000, publish_time=i)
    writer.flush()
    data = buf.getvalue()
    path = directory / (segment_name("old", 10**18, index) + OPEN_SUFFIX)
    path.write_bytes(data[: len(data) - 10_000])  # the writer died in the middle of a chunk
    return path


def _fill(disk: Path) -> Path:
    """Another program's file, taking every byte left on ``disk``."""
    filler = disk / "filler"
    with filler.open("wb", buffering=0) as stream, contextlib.suppress(OSError):
        while True:
            stream.write(bytes(4096))
    assert shutil.disk_usage(disk).free == 0
    return filler


def test_a_restart_on_a_full_disk_leaves_the_crash_left_segment_as_it_was(
    tmpfs: Path, clip: Path
) -> None:
    """Its copy could not be written, and the crash-left segment was taken for a broken one:
    renamed .open.broken, with a 0-byte .open of the new segment beside it. It is whole:
    kept as it is, nothing of the copy or of the new segment left, said in one line; the next
    start with room recovers every message it holds."""
    out = tmpfs / "out"
    out.mkdir()
    ensure_index_base(out)  # as the first start wrote it
    left = _crash_left(out, 0, 1_000_000)
    before = left.read_bytes()
    readable = RecordingReader(io.BytesIO(before), scan=True).report.messages_recovered
    assert readable > 40
    filler = _fill(tmpfs)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run(
        [sys.executable, "-m", "zsd_replay", "record", "--camera", str(clip), "-o", str(out),
         "--duration", "1"],
        env=env, capture_output=True, text=True, timeout=60, check=False,
    )  # fmt: skip
    assert done.returncode == 1, done.stderr
    [line] = done.stderr.strip().splitlines()
    assert line.startswith("zsd-replay: error: ") and "No space left on device" in line
    assert f"the crash-left {left.name} is not recovered yet, kept as it was" in line
    assert left.read_bytes() == before
    assert sorted(p.name for p in out.iterdir()) == [INDEX_BASE_NAME, left.name]

    filler.unlink()
    result = _run(RecorderConfig(out, duration_s=0.3))
    [seg] = result.recovered
    closed = left.with_name(left.name.removesuffix(OPEN_SUFFIX))
    assert seg.path == closed and seg.messages == readable and not left.exists()
    assert RecordingReader(closed.open("rb")).report.complete


def test_a_restart_on_a_full_disk_deletes_old_segments_to_recover_the_crash_left_one(
    tmpfs: Path,
) -> None:
    """The disk guard makes room for the copy as it would for the recording: the oldest
    non-event segments go, the event segment and the crash-left one's messages stay."""
    event = _old_segment(tmpfs, 1_000_000_000, 0, int(1.5 * MIB), event=True)
    old = [_old_segment(tmpfs, 1_000_000_100 + i, 1 + i, int(1.5 * MIB), event=False)
           for i in range(2)]  # fmt: skip
    ensure_index_base(tmpfs)
    left = _crash_left(tmpfs, 3, 1_000_000)
    readable = RecordingReader(left.open("rb"), scan=True).report.messages_recovered
    _fill(tmpfs)
    result = _run(RecorderConfig(tmpfs, duration_s=0.3))
    [seg] = result.recovered
    assert seg.outcome is not None and seg.messages == readable
    assert RecordingReader(seg.path.open("rb")).report.complete and not left.exists()
    assert old[0] in result.deleted and set(result.deleted) <= set(old)
    assert event.exists() and not list(tmpfs.glob("*.broken")) and not list(tmpfs.glob("*.tmp"))
    guard = [s for s in _statuses(result.segments) if s.kind == Kind.KIND_DISK_GUARD_DELETED]
    assert guard and old[0].name in guard[0].message


def test_a_recovery_never_deletes_a_copy_it_recovered_before_to_make_room(tmpfs: Path) -> None:
    """Two crash-left segments and room for one copy: the first is recovered and stays, the
    second is kept as it was (review: the first was deleted to make room for the second,
    and still reported as recovered)."""
    ensure_index_base(tmpfs)
    first = _crash_left(tmpfs, 0, 1_000_000)
    second = _crash_left(tmpfs, 1, 1_500_000)
    kept = second.read_bytes()
    with (tmpfs / "filler").open("wb") as f:
        f.write(bytes(shutil.disk_usage(tmpfs).free - 1_150_000))  # room for the first copy
    result = _run(RecorderConfig(tmpfs, duration_s=0.3, min_free_bytes=50_000))
    done, left = result.recovered
    assert done.open_path == first and done.outcome is not None and done.path.exists()
    assert left.open_path == second and left.outcome is None
    assert second.read_bytes() == kept
    assert done.path not in result.deleted


def _dd_fill(disk: Path) -> Path:
    """Another process filling ``disk`` to its last byte, as a full disk on a truck is filled."""
    filler = disk / "filler"
    done = subprocess.run(
        ["dd", "if=/dev/zero", f"of={filler}", "bs=64k"],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert "No space left on device" in done.stderr, done.stderr
    return filler


def test_a_segment_the_disk_refused_is_written_whole_once_there_is_room(tmpfs: Path) -> None:
    """A full disk used to tear the segment in a chunk that the MCAP writer had already
    indexed: nothing could be written after it, nor the file finished. What the disk
    refuses is held and written when there is room, the file read back whole."""
    segment = SegmentFile(tmpfs, metadata=META, start_ns=10**18, index=0)
    rng = np.random.default_rng(0)
    frames = [rng.integers(0, 256, 30_000, dtype=np.uint8).tobytes() for _ in range(120)]

    def write(i: int) -> None:
        image = pb.CompressedImage(frame_id="camera", data=frames[i], format="jpeg")
        segment.write(topics.CAMERA_IMAGE, image, log_time=10**18 + i, publish_time=i)

    for i in range(40):
        write(i)
    segment.flush()
    filler = _dd_fill(tmpfs)
    for i in range(40, 80):  # more than a chunk: the writer writes one while the disk is full
        write(i)
    with pytest.raises(OutputError, match="cannot flush: No space left on device"):
        segment.flush()
    filler.unlink()
    for i in range(80, 120):
        write(i)
    segment.flush()
    path = segment.close()
    reader = RecordingReader(path.open("rb"), verify=True)
    assert reader.report.complete
    assert [m.message.data for m in reader.messages()] == frames


def test_a_disk_another_process_fills_makes_the_recorder_delete_its_oldest_segments(
    tmpfs: Path,
) -> None:
    """The write of the open segment failed on ENOSPC and record stopped, the old segments
    kept. The disk guard deletes the oldest non-event ones, never the event segment or the
    open one, and the recording goes on; every frame recorded is in a whole segment."""
    event = _old_segment(tmpfs, 1_000_000_000, 0, MIB, event=True)
    old = [_old_segment(tmpfs, 1_000_000_100 + i, 1 + i, MIB, event=False) for i in range(3)]
    cfg = RecorderConfig(tmpfs, min_free_bytes=200_000)
    running = Running(Recorder(cfg, camera=lambda: GeneratedCamera(width=320, height=240)))
    running.wait_for(lambda: running.recorder.stats().frames_recorded >= 10)
    assert not running.recorder.stats().files_deleted  # room enough until the disk filled
    _dd_fill(tmpfs)
    running.wait_for(lambda: running.recorder.stats().files_deleted)
    after = running.recorder.stats().frames_recorded
    running.wait_for(lambda: running.recorder.stats().frames_recorded >= after + 20)
    result = running.stop()
    assert result.deleted and list(result.deleted) == old[: len(result.deleted)]  # oldest first
    assert event.exists()
    [segment] = result.segments  # the one written when the disk filled, finished
    reader = RecordingReader(segment.open("rb"), verify=True)
    assert reader.report.complete
    frames = [m.log_time for m in reader.messages([topics.CAMERA_IMAGE])]
    assert len(frames) == result.stats.frames_recorded == result.stats.frames_captured
    guard = [s for s in _statuses(result.segments) if s.kind == Kind.KIND_DISK_GUARD_DELETED]
    assert guard and old[0].name in guard[0].message


def test_a_full_disk_with_nothing_of_its_own_to_delete_stops_record_in_one_line(
    tmpfs: Path, clip: Path
) -> None:
    """With only an event segment left, record stops in one line (it was "recorder writer
    failed: OSError(28, ...)"), the event segment kept; the open segment keeps what the disk
    took, and the next start turns it into a whole segment."""
    event = _old_segment(tmpfs, 1_000_000_000, 0, MIB, event=True)
    out = tmpfs
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "zsd_replay", "record", "--camera", str(clip), "-o", str(out),
         "--min-free-mb", "0.2", "--duration", "30"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 30
        while not any(
            # a segment just created is empty a moment, before its header (CI, loaded)
            (data := p.read_bytes())
            and RecordingReader(io.BytesIO(data), scan=True).report.messages_recovered
            for p in out.glob("*.mcap.open")
        ):
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "the recorder wrote no chunk"
            time.sleep(0.05)
        filler = _dd_fill(tmpfs)
        _, err = proc.communicate(timeout=20)
    finally:
        proc.kill()
    assert proc.returncode == 1, err
    [line] = err.strip().splitlines()
    assert line.startswith("zsd-replay: error: ") and "No space left on device" in line
    assert "no segment of the recorder's own is left to delete" in line
    assert "recording stopped; the segment keeps what the disk took, for the next start" in line
    assert event.exists()
    [left] = out.glob("*.mcap.open")
    on_disk = RecordingReader(io.BytesIO(left.read_bytes()), scan=True).report.messages_recovered

    filler.unlink()
    result = _run(RecorderConfig(out, duration_s=0.3))
    [seg] = result.recovered
    assert seg.outcome is not None and seg.messages == on_disk > 0
    reader = RecordingReader(seg.path.open("rb"), verify=True)
    assert reader.report.complete
    sequences = [m.sequence for m in reader.raw_messages() if m.topic == topics.CAMERA_IMAGE]
    assert sorted(sequences) == list(range(len(sequences)))  # every frame up to the failure


def test_a_failed_push_to_the_disk_is_never_taken_back_for_written(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """fdatasync failing once (writeback ENOSPC on NFS, XFS, a thin volume; not producible on
    tmpfs, so injected): Linux reports it once, so a second sync returned 0 and the segment
    was closed as whole over pages that never reached the disk (review). Every later flush
    and the close fail now, in one line, and the .open is kept for the next start."""
    import errno

    from zsd_replay.errors import RecordingError
    from zsd_replay.recorder.segments import SegmentFile

    seg = SegmentFile(tmp_path, metadata=META, start_ns=10**18, index=0)
    for i in range(200):
        frame = pb.CanFrame(timestamp=i, arbitration_id=1, data=bytes(8))
        seg.write(topics.CAN_RAW, frame, log_time=10**18 + i, publish_time=i)
    real, calls = os.fdatasync, []

    def once(fd: int) -> None:
        calls.append(fd)
        if len(calls) == 1:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        real(fd)

    monkeypatch.setattr(os, "fdatasync", once)
    for _ in range(2):
        with pytest.raises(RecordingError, match="could not be pushed to the disk") as info:
            seg.flush()
        assert not isinstance(info.value, OutputError)  # no deleting mends it: not retried
    with pytest.raises(RecordingError, match="could not be pushed"):
        seg.close()
    seg.abandon()
    assert seg.open_path.exists() and not seg.path.exists()
