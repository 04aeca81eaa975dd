"""Render cost of the simulator per camera mount: milliseconds a frame, printed (never asserted).

Run on one core: ``taskset -c 0 python scripts/bench_synth.py``. Per mount, a standing
clip and a moving one (40-90 km/h) among props with traffic, at 704x576; wall-clock and
process CPU per frame (p50 and p90), set-up excluded.
"""

from __future__ import annotations

import argparse
import time

import cv2
import numpy as np

from zsd_replay.synth import ClipSpec, generate_clip
from zsd_replay.synth.confounders import parse_confounders
from zsd_replay.synth.mounts import Mount


def main() -> None:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--frames", type=int, default=20)
    parser.add_argument("--size", default="704x576")
    args = parser.parse_args()
    w, h = (int(v) for v in args.size.split("x"))
    cv2.setNumThreads(1)
    print("| mount | clip | wall p50 ms | wall p90 ms | CPU p50 ms | CPU p90 ms |")
    print("|---|---|---|---|---|---|")
    for mount in Mount:
        for scenario, conf in (
            ("idle", ()),
            ("idle", ("depth", "traffic")),
            ("highway", ("depth", "traffic")),
        ):
            spec = ClipSpec(
                scenario,
                seed=0,
                seconds=args.frames / 25.0,
                size=(w, h),
                confounders=parse_confounders(conf),
                mount=mount,
            )
            rec = generate_clip(spec)
            wall, cpu = [], []
            for i in range(len(rec)):
                t0, c0 = time.perf_counter(), time.process_time()
                rec.frame(i)
                wall.append(1000 * (time.perf_counter() - t0))
                cpu.append(1000 * (time.process_time() - c0))
            name = spec.name.replace("-s0", "")
            p = [float(np.percentile(a, q)) for a in (wall, cpu) for q in (50, 90)]
            print(f"| {mount.value} | {name} | " + " | ".join(f"{v:.1f}" for v in p) + " |")


if __name__ == "__main__":
    main()
