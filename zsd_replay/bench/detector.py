"""Latency benchmark of the detector: per stage and end to end, p50 / p95 / p99."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from zsd_replay.bench.machine import MachineInfo, describe_machine
from zsd_replay.config import load_profile
from zsd_replay.detector import ZeroSpeedDetector

__all__ = ["BenchCase", "BenchReport", "StageFigures", "bench_frames", "run_bench"]

STAGES = (
    "enhance",
    "roi",
    "features",
    "matching",
    "tracks",
    "statistics",
    "decision",
    "total",
    "cpu",
)
"""The detector's own stages, then ``cpu``: the thread's CPU time for the frame, which other
processes on a shared machine inflate far less than the wall-clock ``total``."""
SIZES: tuple[tuple[int, int], ...] = ((704, 576), (1280, 720))


@dataclass(frozen=True, slots=True)
class StageFigures:
    """Latency of one stage in ms: mean, standard deviation and percentiles."""

    mean: float
    std: float
    p50: float
    p95: float
    p99: float

    @classmethod
    def of(cls, values: Sequence[float]) -> StageFigures:
        """Figures of a sample of latencies."""
        a = np.asarray(values, np.float64)
        p50, p95, p99 = (float(v) for v in np.percentile(a, [50, 95, 99]))
        return cls(float(a.mean()), float(a.std()), p50, p95, p99)


@dataclass(frozen=True, slots=True)
class BenchCase:
    """One profile at one resolution."""

    profile: str
    width: int
    height: int
    frames: int
    stages: dict[str, StageFigures]

    def to_json(self) -> dict[str, Any]:
        """The JSON form."""
        return {
            "profile": self.profile,
            "width": self.width,
            "height": self.height,
            "frames": self.frames,
            "latency_ms": {
                k: {"mean": v.mean, "std": v.std, "p50": v.p50, "p95": v.p95, "p99": v.p99}
                for k, v in self.stages.items()
            },
        }


@dataclass(frozen=True, slots=True)
class BenchReport:
    """Every case of one run, with the machine it ran on."""

    machine: MachineInfo
    cases: list[BenchCase] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        """The JSON form."""
        return {"machine": self.machine.to_json(), "cases": [c.to_json() for c in self.cases]}


def bench_frames(
    width: int, height: int, count: int, *, seed: int = 0, px_per_frame: float = 1.5
) -> Iterator[npt.NDArray[np.uint8]]:
    """A textured scene sliding ``px_per_frame`` with a little noise: typical SIFT load."""
    rng = np.random.default_rng(seed)
    margin = int(px_per_frame * count) + 16
    h, w = height + 32, width + margin
    tex = np.zeros((h, w), np.float32)
    for s in (2, 4, 8, 16, 32):
        n = rng.normal(0.0, 1.0, (h // s + 2, w // s + 2)).astype(np.float32)
        tex += cv2.resize(n, (w + 2 * s, h + 2 * s), interpolation=cv2.INTER_CUBIC)[:h, :w] * s**0.5
    tex = (tex - tex.min()) / (tex.max() - tex.min()) * 255.0
    for i in range(count):
        m = np.array([[1.0, 0.0, -px_per_frame * i - 8.0], [0.0, 1.0, -16.0]], np.float32)
        f = cv2.warpAffine(tex, m, (width, height), flags=cv2.INTER_LINEAR)
        noisy = np.asarray(f, np.float32) + rng.normal(0.0, 1.5, (height, width)).astype(np.float32)
        gray = np.clip(noisy, 0, 255).astype(np.uint8)
        yield np.asarray(cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR), np.uint8)


def run_bench(
    *,
    profiles: Sequence[str] = ("paper", "default"),
    sizes: Sequence[tuple[int, int]] = SIZES,
    frames: int = 60,
    warmup: int = 5,
    on_case: Callable[[str, int, int], None] | None = None,
) -> BenchReport:
    """Run every profile at every size on the same generated frames."""
    report = BenchReport(describe_machine())
    for width, height in sizes:
        clip = list(bench_frames(width, height, frames + warmup))
        for name in profiles:
            if on_case is not None:
                on_case(name, width, height)
            det = ZeroSpeedDetector(load_profile(name))
            samples: dict[str, list[float]] = {k: [] for k in STAGES}
            for i, image in enumerate(clip):
                cpu0 = time.thread_time_ns()
                r = det.process(image, i * 40_000_000)
                cpu = (time.thread_time_ns() - cpu0) / 1e6
                if i >= warmup:
                    for k, v in r.latency.as_dict().items():
                        samples[k].append(v)
                    samples["cpu"].append(cpu)
            stages = {k: StageFigures.of(v) for k, v in samples.items()}
            report.cases.append(BenchCase(name, width, height, frames, stages))
    return report
