"""The disk floor is on by default; on a real, small tmpfs it deletes the oldest segments."""

from __future__ import annotations

import os
import shutil
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.recorder.test_segments import _old_segment, _run, _statuses
from zsd_replay.recorder import RecorderConfig
from zsd_replay.recorder.segments import DEFAULT_FLOOR_BYTES, DiskGuard, default_floor_bytes
from zsd_replay.recording import RecordingReader
from zsd_replay.recording import messages as pb

Kind = pb.RecorderStatus.Kind
MIB = 1024 * 1024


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
        subprocess.run(["umount", str(point)], check=False)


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
