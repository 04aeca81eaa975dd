"""kill -9 of a real ``zsd-replay record`` process, and what the restart's recovery keeps.

Each kill starts the recorder on a video file and a virtual CAN bus with the simulated truck
ECU, waits until its first segment exists, waits a seeded random time more, sends SIGKILL
and then recovers the left ``.open`` segment the way a restart does. The loss is the log
time between the last message kept and the kill (the recorder stamps messages on the wall
clock anchored at its start, the same clock the kill is timed on).
"""

from __future__ import annotations

import io
import os
import random
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from zsd_replay.errors import RecordingError, ZsdError
from zsd_replay.recorder.segments import OPEN_SUFFIX, RecoveredSegment, recover_open_segments
from zsd_replay.recording import RecordingReader

__all__ = ["KillResult", "kill_once", "kill_series"]

_NS = 1_000_000_000


@dataclass(frozen=True, slots=True)
class KillResult:
    """One kill: when, what was on disk, what recovery kept and reported."""

    delay_s: float
    """Seconds after the first segment file appeared."""
    segments: int
    open_segments: int
    empty_segments: int
    """Segments with not even a header on disk (0 bytes)."""
    messages: int
    loss_s: float
    """Kill time minus the newest log time kept (includes the gap to the next message)."""
    recovered: tuple[RecoveredSegment, ...]

    @property
    def reported(self) -> bool:
        """Every recovered open segment says something was lost (exit 3, or 1: nothing read).

        A segment opened at a rotation and killed before its first flush holds a header and
        no message: it is kept as ``.broken`` with "nothing read", never called whole.
        """
        return all(r.outcome is not None and r.outcome.exit_code != 0 for r in self.recovered)


def _record_command(clip: Path, out: Path, channel: str, segment_seconds: float) -> list[str]:
    return [
        sys.executable, "-m", "zsd_replay", "record", "--camera", str(clip),
        "--can-interface", "virtual", "--can-channel", channel, "--simulate-ecu-kmh", "25",
        "--vehicle-id", "kill9", "--segment-seconds", str(segment_seconds), "-o", str(out),
    ]  # fmt: skip


def kill_once(
    clip: Path,
    out: Path,
    delay_s: float,
    *,
    segment_seconds: float = 2.0,
    start_timeout_s: float = 60.0,
) -> KillResult:
    """Start ``record`` into ``out``, SIGKILL it ``delay_s`` after its first segment appears."""
    out.mkdir(parents=True, exist_ok=True)
    channel = f"kill9-{os.getpid()}-{out.name}"
    proc = subprocess.Popen(
        _record_command(clip, out, channel, segment_seconds),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    try:
        deadline = time.monotonic() + start_timeout_s
        while not any(out.glob(f"*.mcap{OPEN_SUFFIX}")):
            if proc.poll() is not None:
                err = proc.stderr.read().decode(errors="replace") if proc.stderr else ""
                raise ZsdError(f"record exited {proc.returncode} before a segment: {err[-300:]}")
            if time.monotonic() > deadline:
                raise ZsdError(f"record wrote no segment in {start_timeout_s:g} s")
            time.sleep(0.01)
        time.sleep(delay_s)
        kill_ns = time.time_ns()
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(30)
        if proc.stderr is not None:
            proc.stderr.close()
    opened = list(out.glob(f"*.mcap{OPEN_SUFFIX}"))
    empty = sum(1 for p in opened if p.stat().st_size == 0)
    recovered = tuple(recover_open_segments(out))
    newest = 0
    messages = 0
    segments = sorted(out.glob("*.mcap"))
    for path in segments:
        try:
            with path.open("rb") as stream:
                summary = RecordingReader(io.BytesIO(stream.read())).summary()
        except RecordingError:
            continue
        messages += summary.message_count
        newest = max(newest, summary.end_time or 0)
    loss = (kill_ns - newest) / _NS if newest else float("inf")
    return KillResult(delay_s, len(segments), len(opened), empty, messages, loss, recovered)


def kill_series(
    clip: Path,
    workdir: Path,
    kills: int,
    *,
    seed: int = 0,
    max_delay_s: float = 4.0,
    segment_seconds: float = 2.0,
) -> list[KillResult]:
    """``kills`` kills at seeded random moments, ``[0, max_delay_s)`` s after the first segment."""
    rng = random.Random(seed)
    results = []
    for i in range(kills):
        delay = rng.uniform(0.0, max_delay_s)
        results.append(
            kill_once(clip, workdir / f"kill{i:02d}", delay, segment_seconds=segment_seconds)
        )
    return results
