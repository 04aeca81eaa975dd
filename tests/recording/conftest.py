"""Shared builders: one message of every type, and small recordings written to bytes."""

from __future__ import annotations

import io
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
import pytest

from zsd_replay.recording import RecordingMetadata, RecordingWriter, topics
from zsd_replay.recording import messages as pb

T0 = 1_700_000_000_000_000_000


@dataclass(frozen=True)
class Written:
    topic: str
    message: Any
    log_time: int
    publish_time: int


def jpeg(seed: int, width: int = 64, height: int = 48) -> bytes:
    rng = np.random.default_rng(seed)
    ok, data = cv2.imencode(".jpg", rng.integers(0, 255, (height, width, 3), dtype=np.uint8))
    assert ok
    return bytes(data.tobytes())


def one_of_each(t: int = T0) -> list[Written]:
    image = pb.CompressedImage(frame_id="camera", data=jpeg(1), format="jpeg")
    image.timestamp.FromNanoseconds(t)
    ann = pb.ImageAnnotations()
    ann.timestamp.FromNanoseconds(t)
    circle = ann.circles.add()
    circle.position.x, circle.position.y, circle.diameter = 10.5, 20.25, 4.0
    return [
        Written(topics.CAMERA_IMAGE, image, t + 1, t),
        Written(topics.CAMERA_ANNOTATIONS, ann, t + 2, t),
        Written(
            topics.CAN_RAW,
            pb.CanFrame(
                timestamp=t + 3,
                arbitration_id=0x18FEF100,
                is_extended=True,
                is_fd=True,
                bitrate_switch=True,
                dlc=8,
                data=bytes(range(8)),
                channel="vcan0",
                direction=pb.CanFrame.DIRECTION_RX,
            ),
            t + 4,
            t + 3,
        ),
        Written(
            topics.VEHICLE_SPEED,
            pb.VehicleSpeed(
                timestamp=t + 5,
                speed_kmh=12.5,
                source=pb.SpeedSource.SPEED_SOURCE_CCVS1,
                valid=True,
                raw=3200,
                arbitration_id=0x18FEF100,
            ),
            t + 6,
            t + 5,
        ),
        Written(
            topics.AEB_STATE,
            pb.AebState(
                timestamp=t + 7,
                system_state=7,
                warning_level=3,
                brake_demand=True,
                source_address=42,
            ),
            t + 8,
            t + 7,
        ),
        Written(
            topics.BRAKE_REQUEST,
            pb.BrakeRequest(
                timestamp=t + 9,
                accel_demand_mps2=-3.5,
                ebi_mode=2,
                priority=1,
                control_mode=2,
                urgency=200,
                counter=7,
                checksum=11,
                source_address=42,
                raw_accel=24960,
            ),
            t + 10,
            t + 9,
        ),
        Written(
            topics.DETECTOR_RESULT,
            pb.DetectorResult(
                timestamp=t + 11,
                frame=5,
                log_time=t + 1,
                state=pb.MotionState.MOTION_STATE_STATIC,
                valid=True,
                reason=pb.UnknownReason.UNKNOWN_REASON_NONE,
                mean_displacement_px=0.125,
                sigma_x_px=0.25,
                sigma_y_px=0.5,
                sigma_px=0.559,
                shake_px=0.1,
                keypoints=300,
                matches=250,
                inliers=200,
                tracks=40,
                full_tracks=30,
                roi_px=pb.Roi(x0=1, y0=2, x1=300, y1=200),
                roi_profile="default",
                roi_switched=True,
                clahe_clip=2.0,
                contrast_threshold=0.04,
                edge_threshold=10.0,
                latency_ms=pb.Latency(enhance=1.0, total=9.5),
            ),
            t + 12,
            t + 11,
        ),
        Written(
            topics.DETECTOR_LIVE_RESULT,
            pb.DetectorResult(timestamp=t + 13, frame=6, state=pb.MotionState.MOTION_STATE_UNKNOWN),
            t + 14,
            t + 13,
        ),
        Written(
            topics.GATE_DECISION,
            pb.GateDecision(
                timestamp=t + 15,
                request_log_time=t + 10,
                action=pb.GateDecision.ACTION_SUPPRESS,
                reason="static confirmed for 1.2 s",
                detector_state=pb.MotionState.MOTION_STATE_STATIC,
                detector_log_time=t + 12,
                can_speed_kmh=0.0,
                can_speed_valid=True,
                accel_demand_mps2=-3.5,
            ),
            t + 16,
            t + 15,
        ),
        Written(
            topics.GROUND_TRUTH_LABEL,
            pb.GroundTruthLabel(
                timestamp=t + 17,
                state=pb.MotionState.MOTION_STATE_VIBRATION,
                speed_kmh=0.0,
                scenario="idle_engine",
                confounders=["engine_vibration", "rain"],
                frame=5,
            ),
            t + 18,
            t + 17,
        ),
        Written(
            topics.RECORDER_STATUS,
            pb.RecorderStatus(
                timestamp=t + 19,
                kind=pb.RecorderStatus.KIND_CAMERA_LOST,
                message="/dev/video0 returned no frame",
                counters=pb.RecorderCounters(frames=100, frames_dropped=2, can_frames=5000),
            ),
            t + 20,
            t + 19,
        ),
    ]


METADATA = RecordingMetadata(
    vehicle_id="truck-007", camera_name="blind_spot_right", width=64, height=48, roi_profile="near"
)
CONFIG = '[detector]\nroi_profile = "near"\n'


def write_recording(
    items: list[Written], *, chunk_size: int = 1024 * 1024, compression: str = "zstd"
) -> bytes:
    buf = io.BytesIO()
    with RecordingWriter(
        buf, metadata=METADATA, config_toml=CONFIG, compression=compression, chunk_size=chunk_size
    ) as writer:
        for item in items:
            writer.write(
                item.topic, item.message, log_time=item.log_time, publish_time=item.publish_time
            )
    return buf.getvalue()


def can_and_camera(n_can: int = 400, every: int = 10) -> list[Written]:
    """CAN frames every 1 ms with a JPEG frame every ``every`` CAN frames, in log-time order."""
    items = []
    for i in range(n_can):
        t = T0 + i * 1_000_000
        frame = pb.CanFrame(timestamp=t, arbitration_id=0x100 + i % 7, data=bytes([i % 256] * 8))
        items.append(Written(topics.CAN_RAW, frame, t + 100, t))
        if i % every == 0:
            image = pb.CompressedImage(frame_id="camera", data=jpeg(i, 32, 24), format="jpeg")
            image.timestamp.FromNanoseconds(t)
            items.append(Written(topics.CAMERA_IMAGE, image, t + 200, t))
    return items


@pytest.fixture(scope="session")
def small_chunks_file() -> tuple[bytes, list[Written]]:
    items = can_and_camera()
    return write_recording(items, chunk_size=4096), items
