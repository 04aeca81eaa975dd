"""bench-recorder with the live detector: the counts it reports add up (figures are printed)."""

from __future__ import annotations

from zsd_replay.bench.recorder import run_recorder_bench
from zsd_replay.config import load_profile
from zsd_replay.detector import ZeroSpeedDetector
from zsd_replay.formatting import format_recorder_bench


def test_recorder_bench_counts_every_frame_the_detector_took_or_dropped() -> None:
    detector = ZeroSpeedDetector(load_profile("default"))
    r = run_recorder_bench(
        seconds=1.0, width=320, height=240, fps=10.0, can_rate_hz=100.0, detector=detector
    )
    assert r.detect
    assert r.frames_dropped == 0
    assert r.detector_results > 0
    # Each captured frame was classified, dropped, or still waiting when the recorder stopped.
    assert r.detector_results + r.detector_dropped <= r.frames_captured
    assert r.detector_results + r.detector_dropped >= r.frames_captured - 1
    assert 0.0 < r.detector_cpu_ms_p50 <= r.detector_cpu_ms_p99
    assert "detector:" in format_recorder_bench(r)


def test_recorder_bench_without_the_detector_reports_none() -> None:
    r = run_recorder_bench(seconds=1.0, width=160, height=120, fps=5.0, can_rate_hz=0.0)
    assert not r.detect
    assert r.detector_results == 0
    assert "detector:" not in format_recorder_bench(r)
