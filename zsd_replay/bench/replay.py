"""Replay throughput benchmark: frames/s and x real time, in process, on a pool and on Ray.

The recordings are synthetic (``zsd_replay.synth``, the ``stop_and_go`` scenario at 25 fps)
written as recordings (``synth.record``), so the figures include JPEG decoding, the speed join
and the results sinks as a fleet replay does. Timings are wall time on this machine; they
belong here, never in a test.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from zsd_replay.bench.machine import MachineInfo, describe_machine
from zsd_replay.config import load_profile
from zsd_replay.recording import RecordingReader
from zsd_replay.replay.batch import BatchEngine, batch_replay, ray_session
from zsd_replay.replay.session import run_replay
from zsd_replay.synth.clip import generate
from zsd_replay.synth.record import write_synth_recording

__all__ = ["ReplayBenchCase", "ReplayBenchReport", "format_replay_bench", "run_replay_bench"]


@dataclass(frozen=True, slots=True)
class ReplayBenchCase:
    """One timed run: how many recordings on how many workers of which engine."""

    name: str
    engine: str
    workers: int
    recordings: int
    frames: int
    recorded_seconds: float
    wall_seconds: float

    @property
    def frames_per_second(self) -> float:
        """Frames replayed per wall second, over every recording."""
        return self.frames / self.wall_seconds

    @property
    def x_real_time(self) -> float:
        """Recorded seconds replayed per wall second."""
        return self.recorded_seconds / self.wall_seconds

    def to_json(self) -> dict[str, Any]:
        """The JSON form."""
        return {
            "name": self.name,
            "engine": self.engine,
            "workers": self.workers,
            "recordings": self.recordings,
            "frames": self.frames,
            "recorded_seconds": self.recorded_seconds,
            "wall_seconds": round(self.wall_seconds, 4),
            "frames_per_second": round(self.frames_per_second, 3),
            "x_real_time": round(self.x_real_time, 4),
        }


@dataclass(frozen=True, slots=True)
class ReplayBenchReport:
    """Every case of one run, with the machine and the recordings it used."""

    machine: MachineInfo
    profile: str
    size: tuple[int, int]
    fps: float
    seconds: float
    cases: list[ReplayBenchCase] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        """The JSON form."""
        return {
            "machine": self.machine.to_json(),
            "profile": self.profile,
            "size": list(self.size),
            "fps": self.fps,
            "seconds_per_recording": self.seconds,
            "cases": [c.to_json() for c in self.cases],
        }


def run_replay_bench(
    *,
    seconds: float = 4.0,
    size: tuple[int, int] = (704, 576),
    recordings: int = 4,
    profile: str = "default",
    engines: Sequence[str] = ("pool", "ray"),
    workdir: Path | None = None,
    on_case: Callable[[str], None] | None = None,
) -> ReplayBenchReport:
    """Time replays of synthetic ``stop_and_go`` recordings (25 fps, ``size``).

    Cases: one recording in process; one recording on 1 pool worker against two recordings
    on 2 (parallel recordings); ``recordings`` recordings on 1 and 2 workers of each engine
    (batch scaling). Ray's start-up is outside the timed region; worker start-up is inside.
    """
    cfg = load_profile(profile)
    fps = 25.0
    tell = on_case or (lambda _name: None)
    with tempfile.TemporaryDirectory(prefix="zsd-bench-replay-", dir=workdir) as tmp:
        root = Path(tmp)
        paths: list[Path] = []
        frames_of: dict[Path, int] = {}
        for seed in range(max(2, recordings)):
            tell(f"writing synthetic recording {seed + 1}/{max(2, recordings)}")
            path = root / f"stop_and_go-s{seed}.mcap"
            rec = generate("stop_and_go", seed=seed, seconds=seconds, size=size, fps=fps)
            with path.open("wb") as dst:
                frames_of[path] = write_synth_recording(rec, dst).frames
            paths.append(path)
        report = ReplayBenchReport(describe_machine(), cfg.name, size, fps, seconds)

        def add(name: str, engine: str, workers: int, chosen: list[Path], wall: float) -> None:
            frames = sum(frames_of[p] for p in chosen)
            report.cases.append(
                ReplayBenchCase(name, engine, workers, len(chosen), frames, frames / fps, wall)
            )

        tell("in process: 1 recording")
        with paths[0].open("rb") as src:
            start = time.perf_counter()
            run_replay(RecordingReader(src), cfg)
            add("in process", "none", 1, paths[:1], time.perf_counter() - start)

        def batch(name: str, engine: str, workers: int, chosen: list[Path]) -> None:
            tell(f"{name}: {len(chosen)} recordings on {workers} {engine} workers")
            out = root / f"out-{engine}-{workers}-{len(chosen)}"
            start = time.perf_counter()
            report_ = batch_replay(chosen, out, config=cfg, workers=workers, engine=engine)
            wall = time.perf_counter() - start
            if report_.failed:  # pragma: no cover - the recordings are our own
                raise RuntimeError(f"benchmark replay failed: {report_.failed[0].error}")
            add(name, engine, workers, chosen, wall)

        batch("parallel recordings", "pool", 1, paths[:1])
        batch("parallel recordings", "pool", 2, paths[:2])
        for engine in engines:
            kind = BatchEngine(engine)
            for workers in (1, 2):
                if kind is BatchEngine.RAY:
                    tell(f"starting a local Ray cluster of {workers} CPUs")
                    with ray_session("local", workers):
                        batch("batch scaling", engine, workers, paths[:recordings])
                else:
                    batch("batch scaling", engine, workers, paths[:recordings])
    return report


def format_replay_bench(report: ReplayBenchReport) -> str:
    """A table of the cases: frames/s, x real time and speed-up over 1 worker."""
    w, h = report.size
    lines = [
        f"machine: {report.machine.one_line()}",
        f"recordings: synthetic stop_and_go, {w}x{h} at {report.fps:g} fps, "
        f"{report.seconds:g} s each; profile {report.profile}",
        "",
        f"{'case':<20} {'engine':<6} {'workers':>7} {'recs':>5} {'frames':>7} {'wall s':>8} "
        f"{'frames/s':>9} {'x real':>7} {'speed-up':>8}",
    ]
    base: dict[tuple[str, str], float] = {}
    for c in report.cases:
        if c.workers == 1:
            base[(c.name, c.engine)] = c.frames_per_second
        one = base.get((c.name, c.engine))
        speedup = f"{c.frames_per_second / one:.2f}x" if one else "-"
        lines.append(
            f"{c.name:<20} {c.engine:<6} {c.workers:>7} {c.recordings:>5} {c.frames:>7} "
            f"{c.wall_seconds:>8.2f} {c.frames_per_second:>9.2f} {c.x_real_time:>7.3f} "
            f"{speedup:>8}"
        )
    return "\n".join(lines)
