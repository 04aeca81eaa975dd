"""A synthetic clip written as a recording: the same topics as one made on a truck.

Frames go out as JPEG ``foxglove.CompressedImage``; the CAN model's signals as the raw
frames a truck would carry (J1939 CCVS1, AEBS1 and XBR; OBD-II PID 0x0D requests and
answers) and, decoded from those very frames, as speed, AEB state and brake requests; the
truth per frame on the label topic; the clip's spec and its brake events as metadata.
"""

from __future__ import annotations

import heapq
import json
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

import can
import cv2

from zsd_replay.atomic import atomic_binary
from zsd_replay.errors import RecordingError, ZsdError
from zsd_replay.recording import RecordingMetadata, RecordingWriter
from zsd_replay.recording.convert import motion_state_to_proto
from zsd_replay.recording.messages import GroundTruthLabel, MotionState
from zsd_replay.synth.can_model import AebsMessage, Signal, SpeedMessage, SpeedSource
from zsd_replay.synth.clip import ClipSpec, SynthFrame, SynthRecording, generate_clip, held_out
from zsd_replay.synth.mounts import Mount
from zsd_replay.vehicle import j1939, obd2
from zsd_replay.vehicle.decode import CanDecoder
from zsd_replay.vehicle.mapping import can_frame_to_proto, vehicle_record_to_protos

__all__ = [
    "SYNTH_EPOCH_NS",
    "TRUTH_ATTACHMENT",
    "SynthWriteReport",
    "write_benchmark_set",
    "write_synth_file",
    "write_synth_recording",
]

SYNTH_EPOCH_NS = 1_781_000_000 * 1_000_000_000
"""Where a synthetic recording's clock starts (2026-06-09 10:13:20 UTC), the same each time."""
TRUTH_ATTACHMENT = "synth_truth.json"
"""Attachment with the clip's spec and its brake events (absolute log times)."""

_TRUCK_SA = 0x00  # engine ECU, sends CCVS1
_AEB_SA = 0x2A  # AEB controller, sends AEBS1 and XBR
_BRAKES_DA = 0x0B  # brake controller, the XBR's destination
_OBD_REQUEST_LEAD_NS = 5_000_000  # a request goes out this long before its answer


@dataclass(frozen=True, slots=True)
class SynthWriteReport:
    """What was written."""

    frames: int
    can_frames: int
    brake_events: int
    false_braking_events: int


def _frames_for(signal: Signal) -> list[can.Message]:
    """The raw CAN frames that carry one signal sample."""
    if isinstance(signal, SpeedMessage):
        if signal.source is SpeedSource.CCVS1:
            data = j1939.encode_ccvs1(signal.speed_kmh if signal.valid else None)
            cid = j1939.build_id(j1939.CCVS1_PGN, _TRUCK_SA, priority=6)
            return [can.Message(arbitration_id=cid, data=data, is_extended_id=True)]
        kmh = max(0, min(255, int(signal.speed_kmh)))
        return [obd2.build_speed_request(), obd2.build_speed_response(kmh)]
    if isinstance(signal, AebsMessage):
        data = j1939.encode_aebs1(j1939.AebsState(signal.system_state, signal.warning_level))
        cid = j1939.build_id(j1939.AEBS1_PGN, _AEB_SA, priority=6)
        return [can.Message(arbitration_id=cid, data=data, is_extended_id=True)]
    cid = j1939.build_id(j1939.XBR_PGN, _AEB_SA, priority=3, destination_address=_BRAKES_DA)
    data = j1939.encode_xbr(signal.accel_mps2, can_id=cid)
    return [can.Message(arbitration_id=cid, data=data, is_extended_id=True)]


def _timed_can(signals: tuple[Signal, ...], start: int) -> Iterator[tuple[int, can.Message]]:
    for signal in signals:
        t = start + signal.log_time
        frames = _frames_for(signal)
        if len(frames) == 2:  # OBD-II: the request, then the answer
            yield max(start, t - _OBD_REQUEST_LEAD_NS), frames[0]
            yield t, frames[1]
        else:
            yield t, frames[0]


def _truth_json(rec: SynthRecording, start: int) -> bytes:
    spec = rec.spec
    events = [
        {
            "start_ns": start + e.start_ns,
            "end_ns": start + e.end_ns,
            "system_state": e.system_state,
            "false_braking": e.false_braking,
            "max_true_speed_kmh": e.max_true_speed_kmh,
            "launch_ns": None if e.launch_ns is None else start + e.launch_ns,
        }
        for e in rec.brake_events
    ]
    # What the detector must say of each frame a fault acts on, for the gate's tests.
    expected = [
        {
            "frame": lab.frame_index,
            "log_time": start + lab.log_time,
            "state": lab.expected.value,
            "reason": lab.expected_reason,
        }
        for lab in rec.labels
        if lab.expected is not None
    ]
    can = rec.can
    faults = {
        "faults": [f.value for f in spec.faults],
        "can_dropouts_ns": [
            [start + round(d.start_s * 1e9), start + round(d.end_s * 1e9)] for d in can.dropouts
        ],
        "can_stuck_from_ns": None
        if can.stuck_from_s is None
        else start + round(can.stuck_from_s * 1e9),
        "ccvs1_not_available_ns": None
        if can.ccvs1_not_available is None
        else [start + round(t * 1e9) for t in can.ccvs1_not_available],
        "ccvs1": can.ccvs1,
        "obd2_period_ms": can.obd2_period_ms,
        "expected": expected,
    }
    body = {
        "clip": spec.name,
        "scenario": spec.scenario,
        "seed": spec.seed,
        "seconds": spec.seconds,
        "size": list(spec.size),
        "fps": spec.fps,
        "confounders": [c.value for c in spec.confounders],
        "brake_events": events,
    }
    if spec.faults:
        body.update(faults)
    if spec.mount is not Mount.BLIND_SPOT:
        # Only beside the default, so that a blind-spot clip's file stays as it was.
        body["mount"] = spec.mount.value
        body["exposure_ms"] = 1000.0 * spec.exposure_s
        body["readout_ms"] = 1000.0 * spec.readout_s
    if held_out(spec.seed):
        body["held_out"] = True
    return json.dumps(body, indent=1, sort_keys=True).encode()


def write_synth_recording(
    rec: SynthRecording,
    stream: BinaryIO,
    *,
    jpeg_quality: int = 85,
    start_time: int = SYNTH_EPOCH_NS,
    config_toml: str | None = None,
) -> SynthWriteReport:
    """Write ``rec`` as a recording to ``stream``, in log-time order; deterministic."""
    if not 1 <= jpeg_quality <= 100:
        raise RecordingError(f"jpeg_quality {jpeg_quality!r}: must be in [1, 100]")
    spec = rec.spec
    meta = RecordingMetadata(
        vehicle_id="synthetic",
        camera_name="blind_spot_sim"
        if spec.mount is Mount.BLIND_SPOT
        else f"{spec.mount.value}_sim",
        width=spec.size[0],
        height=spec.size[1],
        roi_profile="default",
        recording_id=spec.name,
    )
    decoder = CanDecoder()
    can_frames = 0
    frames = 0
    with RecordingWriter(
        stream, metadata=meta, config_toml=config_toml, start_time=start_time
    ) as out:
        out.add_attachment(
            TRUTH_ATTACHMENT,
            _truth_json(rec, start_time),
            media_type="application/json",
            log_time=start_time,
        )
        camera: Iterator[tuple[int, int, SynthFrame | None, can.Message | None]] = (
            (start_time + f.log_time, 1, f, None) for f in rec.frames()
        )
        bus: Iterator[tuple[int, int, SynthFrame | None, can.Message | None]] = (
            (t, 0, None, m) for t, m in _timed_can(rec.signals, start_time)
        )
        # CAN before a frame at the same time: the frame then sees it, as on the truck.
        for t, _order, frame, msg in heapq.merge(bus, camera, key=lambda x: (x[0], x[1])):
            if msg is not None:
                msg.timestamp = t / 1e9
                out.write_can_frame(can_frame_to_proto(msg, timestamp=t), log_time=t)
                for record in decoder.decode(msg):
                    for tm in vehicle_record_to_protos(
                        record, timestamp=t, arbitration_id=msg.arbitration_id, data=bytes(msg.data)
                    ):
                        out.write(tm.topic, tm.message, log_time=t, publish_time=t)
                can_frames += 1
                continue
            assert frame is not None
            ok, jpeg = cv2.imencode(".jpg", frame.image, [cv2.IMWRITE_JPEG_QUALITY, jpeg_quality])
            if not ok:  # pragma: no cover - OpenCV encodes any uint8 BGR image
                raise RecordingError(f"frame {frame.frame_index}: JPEG encoding failed")
            out.write_image(jpeg.tobytes(), log_time=t, publish_time=t)
            label = frame.label
            out.write_ground_truth(
                GroundTruthLabel(
                    timestamp=t,
                    state=motion_state_to_proto(label.state),
                    speed_kmh=label.speed_kmh,
                    scenario=label.scenario,
                    confounders=[c.value for c in label.confounders],
                    frame=label.frame_index,
                    faults=[f.value for f in label.faults],
                    expected_state=motion_state_to_proto(label.expected)
                    if label.expected is not None
                    else MotionState.MOTION_STATE_UNSPECIFIED,
                    expected_reason=label.expected_reason,
                ),
                log_time=t,
            )
            frames += 1
    return SynthWriteReport(
        frames=frames,
        can_frames=can_frames,
        brake_events=len(rec.brake_events),
        false_braking_events=sum(e.false_braking for e in rec.brake_events),
    )


def write_synth_file(spec: ClipSpec, path: Path, *, jpeg_quality: int = 85) -> SynthWriteReport:
    """Simulate ``spec`` and write it as a recording at ``path``."""
    with atomic_binary(path) as stream:
        return write_synth_recording(generate_clip(spec), stream, jpeg_quality=jpeg_quality)


def write_benchmark_set(
    specs: Sequence[ClipSpec],
    outdir: Path,
    *,
    jpeg_quality: int = 85,
    on_clip: Callable[[ClipSpec], None] | None = None,
) -> list[Path]:
    """Write each of ``specs`` as ``outdir/NAME.mcap`` (``outdir`` is created); their paths.

    ``on_clip`` sees each spec once its recording is written.
    """
    try:
        outdir.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ZsdError(f"{outdir}: cannot create: {err.strerror or err}") from err
    paths = []
    for spec in specs:
        paths.append(outdir / f"{spec.name}.mcap")
        write_synth_file(spec, paths[-1], jpeg_quality=jpeg_quality)
        if on_clip is not None:
            on_clip(spec)
    return paths
