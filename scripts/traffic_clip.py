#!/usr/bin/env python3
"""A still camera over a busy road from real footage: H.264 out, by ffmpeg, and its labels.

    scripts/traffic_clip.py OUT.mp4 [--source CLIP] [--seed N] [--seconds S] [--shake PX]
                            [--cover FRACTION] [--donor CLIP ...]

One frame of the source clip held still, real texture cut from the other frames (and from
the donor clips: by default both clips of ../shared/data) crossing it (synth/traffic.py).
Writes OUT.csv beside it (`frame,state`: static, or vibration with a shake), then
`zsd-replay import OUT.mp4 --labels OUT.csv --can CAN -o OUT.mcap` (README, "Evaluation").
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

from zsd_replay.errors import ZsdError
from zsd_replay.synth.overlay import U8Array, read_video, write_h264
from zsd_replay.synth.traffic import TrafficSpec, compose_traffic

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
CLIPS = (DATA / "dashcam_lanes_960x540.mp4", DATA / "dashcam_highway_1280x720.mp4")


def main() -> int:
    """Read the clips, compose the traffic, encode it, write the labels; the exit status."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("output", type=Path)
    ap.add_argument("--source", type=Path, default=CLIPS[0], help="the background's clip")
    ap.add_argument("--donor", type=Path, action="append", help="clips to cut movers from")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--shake", type=float, default=0.0, help="idling shake peak, px (0: none)")
    ap.add_argument("--cover", type=float, default=0.33, help="most of the image covered")
    ap.add_argument("--noise", type=float, default=1.5, help="sensor noise, grey levels")
    ap.add_argument("--crf", type=int, default=23, help="H.264 quality (lower: better)")
    args = ap.parse_args()
    donors_paths = args.donor if args.donor is not None else [c for c in CLIPS if c.is_file()]
    try:
        for path in (args.source, *donors_paths):
            if not path.is_file():
                raise ZsdError(f"{str(path)!r}: no such video")
        source, fps = read_video(args.source)
        if not source:
            raise ZsdError(f"{str(args.source)!r}: no frames")
        donors: list[U8Array] = []
        for path in donors_paths:
            if path.resolve() != args.source.resolve():
                donors.extend(read_video(path)[0][::2])  # every other frame: memory
        spec = TrafficSpec(
            frames=max(1, round(args.seconds * fps)),
            fps=fps,
            shake_px=args.shake,
            cover=args.cover,
            noise_std=args.noise,
            seed=args.seed,
        )
        h, w = source[0].shape[:2]
        states: list[str] = []

        def images() -> Iterator[U8Array]:
            for frame in compose_traffic(source, donors, spec):
                states.append(frame.state)
                yield frame.image

        write_h264(
            images(),
            args.output,
            size=(w, h),
            fps=fps,
            crf=args.crf,
        )
    except (ZsdError, subprocess.CalledProcessError, OSError) as exc:
        print(f"traffic_clip: {exc}", file=sys.stderr)
        return 1
    rows = "".join(f"{i},{s}\n" for i, s in enumerate(states))
    args.output.with_suffix(".csv").write_text("frame,state\n" + rows, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
