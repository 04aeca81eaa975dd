"""A camera that is not there when the recorder starts (it boots later, or never comes)."""

from __future__ import annotations

import shutil
import threading
from pathlib import Path

import pytest

from tests.recorder.conftest import read_all
from zsd_replay.config import load_profile
from zsd_replay.errors import ConfigError, SourceError
from zsd_replay.recorder import RecorderConfig, RecordOptions, run_recorder
from zsd_replay.recording import RecordingReader
from zsd_replay.recording import messages as pb
from zsd_replay.recording import topics as t
from zsd_replay.replay import run_replay

CFG = load_profile("default")


def _options(tmp_path: Path, camera: Path, channel: str, **kwargs) -> RecordOptions:
    return RecordOptions(
        camera_source=str(camera), output_dir=tmp_path / "out", config=CFG,
        can_interface="virtual", can_channel=channel, simulate_ecu_kmh=8.0,
        segment_seconds=0.5, **kwargs,
    )  # fmt: skip


def _size(segment: Path) -> tuple[int, int]:
    with segment.open("rb") as stream:
        meta = RecordingReader(stream).metadata()
    assert meta is not None
    return meta.width, meta.height


def test_a_camera_that_boots_after_the_recorder_is_waited_for_and_can_recorded_meanwhile(
    tmp_path: Path, clip: Path
) -> None:
    camera = tmp_path / "cam" / "camera.avi"  # not there yet: the camera has not booted
    camera.parent.mkdir()
    boot = threading.Timer(1.2, shutil.copy, (clip, camera))
    boot.start()
    try:
        result = run_recorder(
            _options(tmp_path, camera, "wait-boot", camera_wait_s=30.0, duration_s=2.5),
            handle_signals=False,
        )
    finally:
        boot.cancel()
    segments = list(result.segments)
    assert result.stats.frames_recorded > 0 and result.stats.can_recorded > 0
    messages = [m for s in segments for m in read_all(s)]
    first_frame = min(m.log_time for m in messages if m.topic == t.CAMERA_IMAGE)
    can_before = [m for m in messages if m.topic == t.CAN_RAW and m.log_time < first_frame]
    # about a second of the bus before the camera came: 50 CCVS1 a second at least
    assert len(can_before) > 40
    # the segments before the camera say its size is unknown; those after carry it
    sizes = [_size(s) for s in segments]
    assert sizes[0] == (0, 0) and sizes[-1] == (320, 240)
    assert sizes == sorted(sizes)
    statuses = [m.message for m in messages if m.topic == t.RECORDER_STATUS]
    lost = [s for s in statuses if s.kind == pb.RecorderStatus.KIND_CAMERA_LOST]
    assert "recording without it and retrying for 30 s" in lost[0].message
    opened = [s for s in statuses if s.kind == pb.RecorderStatus.KIND_CAMERA_REOPENED]
    assert "opened" in opened[0].message and "reopened" not in opened[0].message


def test_a_camera_that_never_comes_stops_the_recorder_after_the_wait_and_keeps_the_can(
    tmp_path: Path,
) -> None:
    missing = tmp_path / "no-camera.avi"
    with pytest.raises(SourceError, match=r"no such file or device \(for 1 s since the start\)"):
        options = _options(tmp_path, missing, "wait-never", camera_wait_s=1.0)
        run_recorder(options, handle_signals=False)
    segments = sorted((tmp_path / "out").glob("*.mcap"))
    assert segments and not list((tmp_path / "out").glob("*.open"))
    messages = [m for s in segments for m in read_all(s)]
    assert sum(m.topic == t.CAN_RAW for m in messages) > 30
    assert not any(m.topic == t.CAMERA_IMAGE for m in messages)
    # each segment replays as CAN only (it used to be refused: no camera topic)
    for segment in segments:
        with segment.open("rb") as stream:
            report = run_replay(RecordingReader(stream), CFG)
        assert report.camera_topic is None and report.summary.frames == 0
        assert report.gate_suppressions == 0


def test_without_a_wait_a_missing_camera_stops_at_once_and_leaves_nothing(tmp_path: Path) -> None:
    with pytest.raises(SourceError, match=r"no such file or device$"):
        run_recorder(_options(tmp_path, tmp_path / "none.avi", "wait-zero"), handle_signals=False)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("bad", [-1.0, float("nan")])
def test_a_negative_or_nan_wait_is_refused(tmp_path: Path, bad: float) -> None:
    with pytest.raises(ConfigError, match="camera_wait_s must be >= 0"):
        RecorderConfig(tmp_path, camera_wait_s=bad)
