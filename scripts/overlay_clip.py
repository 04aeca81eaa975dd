#!/usr/bin/env python3
"""Lay a truck's parts (visor, hood, burned-in text, pillar) over a video: H.264 out, by ffmpeg.

    scripts/overlay_clip.py IN.mp4 OUT.mp4 [--parts visor,hood,osd] [--texture 1.7]

Then `zsd-replay import OUT.mp4 -o OUT.mcap` and replay or eval it (README, "Profiles").
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

from zsd_replay.synth.overlay import ALL_PARTS, PARTS, lay_parts, read_video, write_h264


def main() -> int:
    """Read the video, lay the parts over it, encode it; the exit status."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("source")
    ap.add_argument("output")
    ap.add_argument(
        "--parts", default=",".join(PARTS), help=f"of {','.join(ALL_PARTS)} (default %(default)s)"
    )
    ap.add_argument("--texture", type=float, default=1.7, help="grain, grey levels")
    args = ap.parse_args()
    frames, fps = read_video(Path(args.source))
    if not frames:
        print(f"overlay_clip: {args.source}: no frames", file=sys.stderr)
        return 1
    h, w = frames[0].shape[:2]
    parts = [p for p in args.parts.split(",") if p]
    try:
        write_h264(
            lay_parts(frames, parts, fps=fps, texture_std=args.texture),
            Path(args.output),
            size=(w, h),
            fps=fps,
        )
    except (ValueError, subprocess.CalledProcessError) as exc:
        print(f"overlay_clip: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
