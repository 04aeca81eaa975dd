"""``--detect``: live results on /detector/live_result; a slow detector skips, never drops."""

from __future__ import annotations

import threading
import time
from typing import Any

from tests.recorder.conftest import GeneratedCamera, read_all
from zsd_replay.config import load_profile
from zsd_replay.detector import ZeroSpeedDetector
from zsd_replay.detector.result import DetectorResult, VehicleSignals
from zsd_replay.recorder import CameraFrame, Recorder, RecorderConfig
from zsd_replay.recording import messages as pb
from zsd_replay.recording import topics


class SlowDetector:
    """The real detector with an added delay per frame."""

    def __init__(self, delay_s: float) -> None:
        self.inner = ZeroSpeedDetector(load_profile("default"))
        self.delay_s = delay_s

    def process(
        self, frame: Any, log_time: int, signals: VehicleSignals | None = None
    ) -> DetectorResult:
        time.sleep(self.delay_s)
        return self.inner.process(frame, log_time, signals)

    def unreadable(self, log_time: int) -> DetectorResult:
        return self.inner.unreadable(log_time)


def _by_topic(path):
    out: dict[str, list] = {}
    for m in read_all(path):
        out.setdefault(m.topic, []).append(m)
    return out


def test_live_results_follow_recorded_frames(tmp_path) -> None:
    cfg = RecorderConfig(tmp_path, duration_s=1.2)
    detector = ZeroSpeedDetector(load_profile("default"))
    result = Recorder(cfg, camera=GeneratedCamera, detector=detector).run(threading.Event())
    topics_ = _by_topic(result.segments[0])
    images = {m.log_time: m.publish_time for m in topics_[topics.CAMERA_IMAGE]}
    live = [m.message for m in topics_[topics.DETECTOR_LIVE_RESULT]]
    assert len(live) == result.stats.detector_results > 0
    assert all(images[r.log_time] == r.timestamp for r in live)  # each result names its frame
    frames = [r.frame for r in live]
    assert frames == sorted(frames) and len(set(frames)) == len(frames)
    assert {r.state for r in live} <= set(pb.MotionState.values())


def test_slow_detector_skips_frames_but_none_is_dropped(tmp_path) -> None:
    cfg = RecorderConfig(tmp_path, duration_s=1.5)
    rec = Recorder(cfg, camera=GeneratedCamera, detector=SlowDetector(0.25))
    result = rec.run(threading.Event())
    s = result.stats
    assert s.frames_dropped == 0 and s.frames_recorded == s.frames_captured
    assert s.detector_skipped > 0 and s.detector_results > 0
    assert s.detector_results + s.detector_skipped <= s.frames_captured
    assert s.frames_captured - (s.detector_results + s.detector_skipped) <= 2  # in flight
    topics_ = _by_topic(result.segments[0])
    assert len(topics_[topics.CAMERA_IMAGE]) == s.frames_captured
    skipped = [
        m.message
        for m in topics_[topics.RECORDER_STATUS]
        if m.message.kind == pb.RecorderStatus.KIND_DETECTOR_SKIPPED
    ]
    assert skipped and skipped[-1].counters.detector_skipped <= s.detector_skipped
    assert sum(int(m.message.split()[2]) for m in skipped) == s.detector_skipped


class TornCamera(GeneratedCamera):
    """The generated camera, handing out every 5th frame as JPEG bytes that do not decode."""

    def read(self) -> CameraFrame | None:
        frame = super().read()
        if frame is not None and self._i % 5 == 0:
            return CameraFrame(None, b"\xff\xd8" + bytes(98), frame.device_time)
        return frame


def test_a_frame_that_does_not_decode_gets_a_live_unknown_result(tmp_path) -> None:
    # As in replay: a camera fault seen at its own time, not a gap in the live results.
    cfg = RecorderConfig(tmp_path, duration_s=1.2)
    detector = ZeroSpeedDetector(load_profile("default"))
    result = Recorder(cfg, camera=TornCamera, detector=detector).run(threading.Event())
    topics_ = _by_topic(result.segments[0])
    torn = {m.log_time for m in topics_[topics.CAMERA_IMAGE] if len(m.message.data) == 100}
    live = {m.message.log_time: m.message for m in topics_[topics.DETECTOR_LIVE_RESULT]}
    assert torn and torn <= set(live)
    for t in torn:
        assert live[t].state == pb.MotionState.MOTION_STATE_UNKNOWN
        assert live[t].reason == pb.UnknownReason.UNKNOWN_REASON_BAD_FRAME


def test_replay_compares_its_results_with_the_live_ones_frame_by_frame(tmp_path) -> None:
    from zsd_replay.recording import RecordingReader
    from zsd_replay.replay import run_replay

    cfg = RecorderConfig(tmp_path, duration_s=1.5)
    detector = ZeroSpeedDetector(load_profile("default"))
    result = Recorder(cfg, camera=GeneratedCamera, detector=detector).run(threading.Event())
    with result.segments[0].open("rb") as f:
        report = run_replay(RecordingReader(f), load_profile("default"))
    assert report.live is not None and report.live.live_results > 10
    # before: "compared 0", the live results keyed by when they were written
    assert report.live.compared == report.live.live_results
