#!/usr/bin/env python3
"""Lay a truck's parts (visor, hood, burned-in text) over a video: H.264 out, by ffmpeg.

    scripts/overlay_clip.py IN.mp4 OUT.mp4 [--parts visor,hood,osd] [--texture 1.7]

Then `zsd-replay import OUT.mp4 -o OUT.mcap` and replay or eval it (README, "Profiles").
"""

from __future__ import annotations

import argparse
import subprocess
import sys

import cv2

from zsd_replay.synth.overlay import PARTS, lay_parts


def main() -> int:
    """Read the video, lay the parts over it, encode it; the exit status."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("source")
    ap.add_argument("output")
    ap.add_argument("--parts", default=",".join(PARTS))
    ap.add_argument("--texture", type=float, default=1.7, help="grain, grey levels")
    args = ap.parse_args()
    cap = cv2.VideoCapture(args.source)
    fps = cap.get(cv2.CAP_PROP_FPS) or 25.0
    frames = []
    while True:
        ok, frame = cap.read()
        if not ok:
            break
        frames.append(frame)
    if not frames:
        print(f"overlay_clip: {args.source}: no frames", file=sys.stderr)
        return 1
    h, w = frames[0].shape[:2]
    ffmpeg = subprocess.Popen(
        ["ffmpeg", "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "bgr24",
         "-s", f"{w}x{h}", "-r", f"{fps:g}", "-i", "-", "-c:v", "libx264",
         "-pix_fmt", "yuv420p", "-crf", "23", args.output],
        stdin=subprocess.PIPE,
    )  # fmt: skip
    assert ffmpeg.stdin is not None
    parts = [p for p in args.parts.split(",") if p]
    for out in lay_parts(frames, parts, fps=fps, texture_std=args.texture):
        ffmpeg.stdin.write(out.tobytes())
    ffmpeg.stdin.close()
    return ffmpeg.wait()


if __name__ == "__main__":
    sys.exit(main())
