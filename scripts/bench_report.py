"""Time the fleet report over a made-up batch of many long recordings; print the figures.

Usage: python scripts/bench_report.py [--recordings 1000] [--minutes 10] [--events 3] [--seed 0]

Writes a batch folder as ``batch`` leaves it (``batch.csv`` and one ``NAME.triage.json``
per recording: 25 fps, a seeded state timeline, ``--events`` events on average each with
a real thumbnail from ``recordings/``, 1 % of the recordings failed as damaged), then
times ``write_fleet_report`` on it and prints the seconds and the report's size. Replaying
a thousand ten-minute recordings would take a day here; the report reads only these files,
so their contents, not their origin, is what is timed.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from zsd_replay.gate.events import EventKind
from zsd_replay.recording import RecordingReader
from zsd_replay.replay.batch import CSV_NAME, TABLE_COLUMNS, BatchRow
from zsd_replay.replay.review import clock_time
from zsd_replay.replay.triage import (
    HISTOGRAMS,
    STRIP_BINS,
    STRIP_CODES,
    Triage,
    thumbnail,
    triage_path,
)
from zsd_replay.report.fleet import write_fleet_report

START = 1_781_000_000_000_000_000
NS = 1_000_000_000
STATES = ("static", "vibration", "moving", "unknown")
ROOT = Path(__file__).resolve().parents[1]


def _thumbs() -> list[str]:
    """Thumbnails of a few real frames of the sample recordings."""
    out = []
    for path in sorted((ROOT / "recordings").glob("*.mcap")):
        with path.open("rb") as f:
            reader = RecordingReader(f)
            start = reader.summary().start_time or 0
            for k in range(3):
                jpeg = thumbnail(reader, "/camera/image", start + k * 400_000_000)
                if jpeg is None:  # not on a frame time: take the first frame at or after it
                    msgs = reader.messages(["/camera/image"], start + k * 400_000_000)
                    jpeg = thumbnail(reader, "/camera/image", next(iter(msgs)).log_time)
                if jpeg is not None:
                    out.append(jpeg)
    return out


def _triage(i: int, rng: np.random.Generator, minutes: float, events: float, thumbs: list[str]):
    frames = int(minutes * 60 * 25)
    start = START + i * 700 * NS
    end = start + int(minutes * 60 * NS)
    runs = rng.integers(0, 4, size=STRIP_BINS // 8)
    strip = "".join(STRIP_CODES[STATES[s]] * 8 for s in runs)
    shares = rng.dirichlet(np.ones(4))
    states = {s: int(frames * shares[k]) for k, s in enumerate(STATES)}
    kinds = [k.value for k in EventKind]
    entries = []
    for n in range(int(rng.poisson(events))):
        t0 = start + int(rng.uniform(0, minutes * 60 - 5) * NS)
        t1 = t0 + int(rng.uniform(0.2, 4.0) * NS)
        entries.append(
            {
                "start_ns": t0,
                "end_ns": t1,
                "kind": kinds[int(rng.integers(0, len(kinds)))],
                "evidence": {"frames": 10},
                "start_s": (t0 - start) / NS,
                "end_s": (t1 - start) / NS,
                "start_utc": clock_time(t0),
                "end_utc": clock_time(t1),
                "summary": f"event {n}",
                "frame": (t0 - start) * 25 // NS,
                "figures": {
                    "state": "vibration",
                    "reason": "",
                    "mean_displacement_px": 0.6,
                    "sigma_px": 0.2,
                    "shake_px": 0.3,
                    "last_motion_px": 0.4,
                    "onset_excess_px": 0.0,
                    "return_gap_px": 0.0,
                    "full_tracks": 120,
                },
                "thresholds": {
                    "mean": 2.05,
                    "sigma": 0.3,
                    "shake": 0.12,
                    "onset": 0.26,
                    "return_margin": 0.26,
                    "min_tracks": 10,
                },
                "thumbnail_jpeg": thumbs[int(rng.integers(0, len(thumbs)))],
            }
        )
    by_kind = {k: sum(1 for e in entries if e["kind"] == k) for k in kinds}
    hists = {
        name: {s: [int(v) for v in rng.integers(0, 500, size=bins)] for s in STATES}
        for name, (_w, bins) in HISTOGRAMS.items()
    }
    return Triage(
        name=f"truck{i % 40:02d}_{i:04d}",
        path=f"/fleet/2026-12-14/truck{i % 40:02d}_{i:04d}.mcap",
        vehicle=f"truck{i % 40:02d}",
        camera="blind_spot",
        profile="default",
        config_digest="0" * 64,
        digest=f"{i:064x}",
        start_ns=start,
        end_ns=end,
        frames=frames,
        states=states,
        brake_messages=int(rng.integers(0, 200)),
        held_back=int(rng.integers(0, 20)),
        events=tuple(entries),
        strip=strip,
        histograms=hists,
        events_by_kind=by_kind,
    )


def main() -> None:
    """Write the made-up batch, time the report over it, print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--recordings", type=int, default=1000)
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--events", type=float, default=3.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--keep", type=Path, help="Write the batch and report here and keep them.")
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    thumbs = _thumbs()
    with tempfile.TemporaryDirectory(prefix="zsd-bench-report-") as tmp:
        base = args.keep or Path(tmp)
        batch, report = base / "batch", base / "report"
        batch.mkdir(parents=True, exist_ok=True)
        rows = []
        for i in range(args.recordings):
            t = _triage(i, rng, args.minutes, args.events, thumbs)
            if i % 100 == 99:  # 1 %: the batch could not replay it
                rows.append(BatchRow(t.name, t.path, error=f"{t.path}: torn chunk at 1234"))
                continue
            triage_path(batch, t.name).write_text(json.dumps(t.to_json()), encoding="utf-8")
            rows.append(BatchRow(t.name, t.path, frames=t.frames, states=dict(t.states)))
        with (batch / CSV_NAME).open("w", encoding="utf-8", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=TABLE_COLUMNS)
            writer.writeheader()
            for row in rows:
                writer.writerow(row.to_json())
        start = time.perf_counter()
        cpu = time.process_time()
        result = write_fleet_report(batch, report)
        wall, cpu = time.perf_counter() - start, time.process_time() - cpu
        events = sum(len(r.triage.events) for r in result.rows if r.triage is not None)
        size = sum(p.stat().st_size for p in report.rglob("*") if p.is_file())
        triage_size = sum(p.stat().st_size for p in batch.glob("*.triage.json"))
        print(
            f"{args.recordings} recordings x {args.minutes:g} min, {events} events, "
            f"{result.damaged} damaged: report in {wall:.2f} s wall, {cpu:.2f} s CPU; "
            f"index.html {result.index.stat().st_size / 1e6:.2f} MB, whole report "
            f"{size / 1e6:.2f} MB ({len(list(report.rglob('*.jpg')))} thumbnails); "
            f"triage files {triage_size / 1e6:.2f} MB; load average {os.getloadavg()[0]:.1f}"
        )


if __name__ == "__main__":
    main()
