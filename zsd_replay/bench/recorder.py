"""Benchmark of the recorder: 30 fps 1280x720 generated frames plus 2,000 CAN frames/s."""

from __future__ import annotations

import resource
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import can
import cv2
import numpy as np
import numpy.typing as npt

from zsd_replay.detector.result import DetectorResult, VehicleSignals
from zsd_replay.errors import RecordingError
from zsd_replay.recorder.camera import CameraFrame
from zsd_replay.recorder.recorder import FrameDetector, Recorder, RecorderConfig, RecordResult
from zsd_replay.vehicle.ecu_sim import SimulatedTruckEcu

__all__ = ["RecorderBenchReport", "SyntheticCamera", "TimedDetector", "run_recorder_bench"]

_CCVS1_HZ, _AEBS1_HZ = 50.0, 20.0


def _render(width: int, height: int, count: int, seed: int) -> list[npt.NDArray[np.uint8]]:
    """``count`` varied frames: multi-scale noise texture drifting, with sensor noise."""
    rng = np.random.default_rng(seed)
    base = np.zeros((height + 64, width + 64), np.float32)
    for scale in (4, 16, 64):
        small = rng.normal(0, 1, ((height + 64) // scale + 1, (width + 64) // scale + 1))
        base += cv2.resize(small.astype(np.float32), (width + 64, height + 64)) * scale**0.5
    base = (base - base.min()) / (base.max() - base.min()) * 255
    frames = []
    for i in range(count):
        window = base[i * 2 : i * 2 + height, i * 3 : i * 3 + width]
        noisy = window + rng.normal(0, 4, window.shape)
        gray = np.clip(noisy, 0, 255).astype(np.uint8)
        frames.append(cv2.applyColorMap(gray, cv2.COLORMAP_BONE))
    return frames


class SyntheticCamera:
    """A ``Camera`` delivering pre-rendered frames at ``fps`` in real time."""

    def __init__(self, width: int, height: int, fps: float, *, count: int = 16, seed: int = 0):
        self.name = f"synthetic {width}x{height}@{fps:g}"
        self.width, self.height, self.fps = width, height, fps
        self._frames = _render(width, height, count, seed)
        self._i = 0
        self._start = time.monotonic()

    def read(self) -> CameraFrame | None:
        """The next frame at its due time."""
        wait = self._start + self._i / self.fps - time.monotonic()
        if wait > 0:
            time.sleep(wait)
        image = self._frames[self._i % len(self._frames)]
        self._i += 1
        return CameraFrame(image, None, round(self._i * 1e9 / self.fps))

    def close(self) -> None:
        """Nothing to release."""

    @property
    def delivered(self) -> int:
        """Frames delivered so far."""
        return self._i


class TimedDetector:
    """A live detector that keeps the CPU time of each frame it took (its thread's time)."""

    def __init__(self, detector: FrameDetector) -> None:
        self._detector = detector
        self.cpu_ns: list[int] = []

    def process(
        self, frame: npt.NDArray[Any], log_time: int, signals: VehicleSignals | None = None
    ) -> DetectorResult:
        """Classify one frame, timing it."""
        start = time.thread_time_ns()
        try:
            return self._detector.process(frame, log_time, signals)
        finally:
            self.cpu_ns.append(time.thread_time_ns() - start)

    def unreadable(self, log_time: int) -> DetectorResult:
        """The result of a frame that could not be read (not timed: no detector work)."""
        return self._detector.unreadable(log_time)


@dataclass(frozen=True, slots=True)
class RecorderBenchReport:
    """Figures of one recorder benchmark run."""

    seconds: float
    width: int
    height: int
    fps: float
    can_rate_hz: float
    frames_captured: int
    frames_recorded: int
    frames_dropped: int
    can_sent: int
    can_received: int
    can_recorded: int
    can_dropped: int
    segments: int
    bytes_written: int
    wall_s: float
    cpu_s: float
    detect: bool = False
    detector_results: int = 0
    detector_dropped: int = 0  # frames the detector never took or could not classify
    detector_cpu_ms_p50: float = 0.0
    detector_cpu_ms_p99: float = 0.0
    detector_cpu_s: float = 0.0

    @property
    def cpu_cores(self) -> float:
        """Process CPU time over wall time (1.0 = one core busy)."""
        return self.cpu_s / self.wall_s if self.wall_s > 0 else 0.0


def _cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def run_recorder_bench(
    *,
    seconds: float = 60.0,
    width: int = 1280,
    height: int = 720,
    fps: float = 30.0,
    can_rate_hz: float = 2000.0,
    jpeg_quality: int = 85,
    segment_seconds: float = 60.0,
    output_dir: Path | None = None,
    detector: FrameDetector | None = None,
) -> RecorderBenchReport:
    """Record a synthetic camera and a simulated ECU for ``seconds``; return the figures.

    The ECU sim runs in this process (its CPU counts in ``cpu_s``); segments go to a
    temporary directory (deleted afterwards) unless ``output_dir`` is given. With
    ``detector`` the recorder runs it live (``record --detect``) and the report counts the
    frames it dropped and its CPU time a frame.
    """
    timed = TimedDetector(detector) if detector is not None else None
    channel = f"bench-recorder-{time.monotonic_ns()}"
    rec_bus = can.Bus(interface="virtual", channel=channel)
    ecu_bus = can.Bus(interface="virtual", channel=channel)
    filler = max(0.0, can_rate_hz - _CCVS1_HZ - _AEBS1_HZ)
    camera = SyntheticCamera(width, height, fps)
    with tempfile.TemporaryDirectory(prefix="zsd-bench-recorder-") as tmp:
        out = output_dir if output_dir is not None else Path(tmp)
        cfg = RecorderConfig(
            out,
            vehicle_id="bench",
            segment_seconds=segment_seconds,
            jpeg_quality=jpeg_quality,
            can_channel=channel,
        )
        recorder = Recorder(cfg, camera=lambda: camera, bus=rec_bus, detector=timed)
        ecu = SimulatedTruckEcu(ecu_bus, lambda t: 20.0, filler_rate_hz=filler)
        stop = threading.Event()
        results: list[RecordResult] = []
        thread = threading.Thread(target=lambda: results.append(recorder.run(stop)))
        cpu0, wall0 = _cpu_s(), time.monotonic()
        thread.start()
        ecu.start()
        try:
            # The ECU stops first, so that every frame it sent has arrived when the recorder
            # stops and "sent" and "received" can be compared one to one.
            time.sleep(seconds)
        finally:
            ecu.stop()
            time.sleep(0.5)
            stop.set()
            thread.join()
            wall, cpu = time.monotonic() - wall0, _cpu_s() - cpu0
            rec_bus.shutdown()
            ecu_bus.shutdown()
    if not results:
        raise RecordingError("the recorder benchmark failed; see the recorder's error above")
    sent = ecu.stats
    s = results[0].stats
    return RecorderBenchReport(
        seconds=seconds,
        width=width,
        height=height,
        fps=fps,
        can_rate_hz=can_rate_hz,
        frames_captured=s.frames_captured,
        frames_recorded=s.frames_recorded,
        frames_dropped=s.frames_dropped,
        can_sent=sent.ccvs1 + sent.aebs1 + sent.xbr + sent.obd_answers + sent.filler,
        can_received=s.can_received,
        can_recorded=s.can_recorded,
        can_dropped=s.can_dropped,
        segments=s.segments,
        bytes_written=s.bytes_written,
        wall_s=wall,
        cpu_s=cpu,
        **_detector_figures(timed, s.detector_results, s.detector_skipped),
    )


def _detector_figures(timed: TimedDetector | None, results: int, skipped: int) -> dict[str, Any]:
    if timed is None:
        return {}
    ms = np.array(timed.cpu_ns, np.float64) / 1e6
    p50, p99 = (float(v) for v in np.percentile(ms, [50, 99])) if ms.size else (0.0, 0.0)
    return {
        "detect": True,
        "detector_results": results,
        "detector_dropped": skipped,
        "detector_cpu_ms_p50": p50,
        "detector_cpu_ms_p99": p99,
        "detector_cpu_s": float(ms.sum() / 1e3),
    }
