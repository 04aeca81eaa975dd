"""kill -9 a real `zsd-replay record` at seeded random moments and print the loss per kill.

Usage: python scripts/killtest.py [--kills 20] [--seed 0] [--workdir DIR]
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import tempfile
from pathlib import Path

from zsd_replay.recorder.killtest import kill_series


def _clip(path: Path, seconds: int) -> Path:
    ffmpeg = shutil.which("ffmpeg")
    if ffmpeg is None:
        raise SystemExit("killtest: ffmpeg is needed to make the camera clip")
    subprocess.run(
        [ffmpeg, "-loglevel", "error", "-y", "-f", "lavfi", "-i",
         "testsrc2=size=320x240:rate=25", "-t", str(seconds), "-c:v", "mpeg4", str(path)],
        check=True,
    )  # fmt: skip
    return path


def main() -> None:
    """Run the kills and print one line each, then the totals."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kills", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--max-delay", type=float, default=4.0)
    parser.add_argument("--workdir", type=Path)
    args = parser.parse_args()
    work = args.workdir or Path(tempfile.mkdtemp(prefix="killtest-"))
    work.mkdir(parents=True, exist_ok=True)
    clip = _clip(work / "clip.avi", 30)
    print(f"{'kill':>4} {'delay s':>8} {'loss s':>7} {'messages':>9} {'segments':>8} "
          f"{'open':>4} {'empty':>5} reported  recovery")  # fmt: skip
    results = kill_series(clip, work, args.kills, seed=args.seed, max_delay_s=args.max_delay)
    for i, r in enumerate(results):
        said = (
            "; ".join(p for seg in r.recovered for p in seg.problems if "was not closed" not in p)
            or "clean cut at a chunk boundary"
        )
        print(f"{i:>4} {r.delay_s:>8.3f} {r.loss_s:>7.3f} {r.messages:>9} {r.segments:>8} "
              f"{r.open_segments:>4} {r.empty_segments:>5} {r.reported!s:>8}  "
              f"{said[:90]}")  # fmt: skip
    losses = [r.loss_s for r in results]
    within = sum(1 for x in losses if x <= 0.5)
    print(
        f"kills {len(results)}: loss median {statistics.median(losses):.3f} s, "
        f"max {max(losses):.3f} s; {within} of {len(results)} at most 0.5 s; "
        f"{sum(r.reported for r in results)} reported as lost; "
        f"{sum(r.empty_segments for r in results)} empty segments"
    )
    print(f"work folder: {work}")


if __name__ == "__main__":
    main()
