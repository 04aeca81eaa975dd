"""Small MCAP recordings built from generated frames, for replay tests."""

from __future__ import annotations

import io
from collections.abc import Callable, Iterable
from pathlib import Path

import cv2
import numpy as np
from mcap.reader import make_reader

from zsd_replay.recording import RecordingMetadata, RecordingWriter
from zsd_replay.recording.messages import AebState, GroundTruthLabel, SpeedSource, VehicleSpeed

START = 1_781_000_000_000_000_000  # 2026-06-09, an anchored wall clock in ns
PERIOD = 40_000_000  # 25 fps


def write_recording(
    path: Path,
    frames: Iterable[np.ndarray],
    *,
    speed: Callable[[int], float] | None = None,
    brake_frames: Iterable[int] = (),
    label: Callable[[int], int] | None = None,
    quality: int = 95,
    unreadable: Iterable[int] = (),
    camera: bool = True,
) -> Path:
    """Write frames at 25 fps, CAN speed every 20 ms, AEBS1 states, labels per frame.

    The frames numbered in ``unreadable`` are written as bytes that decode to no image.
    Without ``camera`` no frame is written and the camera is 0 x 0, as a recorder writes
    a segment while it waits for its camera: ``frames`` only set the times of the rest.
    """
    brakes = set(brake_frames)
    bad = set(unreadable)
    frames = list(frames)
    h, w = frames[0].shape[:2] if camera else (0, 0)
    meta = RecordingMetadata(
        vehicle_id="test-truck", camera_name="blind_spot", width=w, height=h, roi_profile="default"
    )
    with path.open("wb") as f, RecordingWriter(f, metadata=meta, start_time=START) as rec:
        for i, img in enumerate(frames):
            ts = START + i * PERIOD
            if speed is not None:
                for half in (0, 1):
                    st = ts + half * PERIOD // 2
                    rec.write_vehicle_speed(
                        VehicleSpeed(
                            timestamp=st,
                            speed_kmh=speed(i),
                            source=SpeedSource.SPEED_SOURCE_CCVS1,
                            valid=True,
                        ),
                        log_time=st,
                    )
            if camera:
                ok, jpeg = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, quality])
                assert ok
                data = b"\xff\xd8" + bytes(98) if i in bad else jpeg.tobytes()
                rec.write_image(data, log_time=ts, publish_time=ts)
            if label is not None:
                rec.write_ground_truth(
                    GroundTruthLabel(timestamp=ts, state=label(i), frame=i), log_time=ts
                )
            if brakes:  # AEBS1 with every frame: 3 ready, 7 emergency braking
                braking = i in brakes
                rec.write_aeb_state(
                    AebState(
                        timestamp=ts + 1, system_state=7 if braking else 3, brake_demand=braking
                    ),
                    log_time=ts + 1,
                )
    return path


def last_chunk(data: bytes) -> tuple[int, int]:
    """Where a whole recording's last chunk starts in ``data``, and its length (bytes)."""
    summary = make_reader(io.BytesIO(data)).get_summary()
    assert summary is not None and summary.chunk_indexes
    last = summary.chunk_indexes[-1]
    return last.chunk_start_offset, last.chunk_length
