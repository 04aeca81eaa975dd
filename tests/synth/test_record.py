"""A synthetic clip written as a recording: topics, CAN frames that decode, truth, determinism."""

from __future__ import annotations

import hashlib
import io
import json

import pytest

from zsd_replay.errors import ZsdError
from zsd_replay.recording import RecordingReader, open_recording
from zsd_replay.recording import topics as t
from zsd_replay.synth import ClipSpec, generate
from zsd_replay.synth.record import (
    SYNTH_EPOCH_NS,
    TRUTH_ATTACHMENT,
    write_benchmark_set,
    write_synth_file,
    write_synth_recording,
)
from zsd_replay.vehicle import CanDecoder
from zsd_replay.vehicle.j1939 import WheelSpeed


@pytest.fixture(scope="module")
def idle_bytes() -> bytes:
    out = io.BytesIO()
    write_synth_recording(generate("idle", seed=3, seconds=1.0, size=(160, 128)), out)
    return out.getvalue()


def test_it_has_every_topic_a_truck_recording_has(idle_bytes):
    reader = RecordingReader(io.BytesIO(idle_bytes))
    counts = {ti.topic: ti.message_count for ti in reader.summary().topics}
    assert counts[t.CAMERA_IMAGE] == 25
    assert counts[t.GROUND_TRUTH_LABEL] == 25
    assert counts[t.VEHICLE_SPEED] >= 50  # CCVS1 at 50 Hz plus OBD-II answers
    assert counts[t.AEB_STATE] == 20  # AEBS1 every 50 ms
    assert counts[t.CAN_RAW] > counts[t.VEHICLE_SPEED]  # OBD requests too
    assert reader.summary().start_time == SYNTH_EPOCH_NS
    meta = reader.metadata()
    assert meta is not None and (meta.width, meta.height) == (160, 128)


def test_raw_frames_decode_to_the_recorded_speeds(idle_bytes):
    reader = RecordingReader(io.BytesIO(idle_bytes))
    import can

    decoder = CanDecoder()
    decoded = []
    for m in reader.messages([t.CAN_RAW]):
        msg = can.Message(
            arbitration_id=m.message.arbitration_id,
            data=m.message.data,
            is_extended_id=m.message.is_extended,
        )
        decoded += [r.speed_kmh for r in decoder.decode(msg) if isinstance(r, WheelSpeed)]
    speeds = [m.message for m in reader.messages([t.VEHICLE_SPEED])]
    ccvs1 = [s.speed_kmh for s in speeds if s.source == 1]
    assert decoded == ccvs1 and set(ccvs1) == {0.0}  # idle: the truck stands


def test_labels_and_truth_attachment(idle_bytes):
    reader = RecordingReader(io.BytesIO(idle_bytes))
    labels = [m.message for m in reader.messages([t.GROUND_TRUTH_LABEL])]
    assert {lb.state for lb in labels} == {2}  # vibration
    assert [lb.frame for lb in labels] == list(range(25))
    truth = json.loads(reader.attachment_data(TRUTH_ATTACHMENT))
    assert truth["scenario"] == "idle" and truth["seed"] == 3
    for e in truth["brake_events"]:
        assert e["start_ns"] >= SYNTH_EPOCH_NS and e["false_braking"] is True


def test_same_seed_same_bytes_other_seed_other_bytes(idle_bytes):
    again = io.BytesIO()
    write_synth_recording(generate("idle", seed=3, seconds=1.0, size=(160, 128)), again)
    other = io.BytesIO()
    write_synth_recording(generate("idle", seed=4, seconds=1.0, size=(160, 128)), other)
    digest = hashlib.sha256(idle_bytes).hexdigest()
    assert hashlib.sha256(again.getvalue()).hexdigest() == digest
    assert hashlib.sha256(other.getvalue()).hexdigest() != digest


def test_a_file_holds_the_bytes_of_the_stream(tmp_path, idle_bytes):
    spec = ClipSpec("idle", seed=3, seconds=1.0, size=(160, 128))
    report = write_synth_file(spec, tmp_path / "idle.mcap")
    assert (tmp_path / "idle.mcap").read_bytes() == idle_bytes
    assert report.frames == 25


def test_a_benchmark_set_is_one_recording_per_spec_in_order(tmp_path):
    specs = [
        ClipSpec("static", seed=1, seconds=0.4, size=(96, 80)),
        ClipSpec("creep", seed=2, seconds=0.4, size=(96, 80)),
    ]
    seen = []
    paths = write_benchmark_set(specs, tmp_path / "set" / "new", on_clip=seen.append)
    assert seen == specs
    assert paths == [tmp_path / "set" / "new" / f"{s.name}.mcap" for s in specs]
    for path in paths:
        with open_recording(path) as reader:
            counts = {ti.topic: ti.message_count for ti in reader.summary().topics}
        assert counts[t.CAMERA_IMAGE] == 10


def test_a_set_that_cannot_create_its_folder_is_one_error(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with pytest.raises(ZsdError, match="cannot create"):
        write_benchmark_set([ClipSpec("static", seconds=0.4, size=(96, 80))], blocker / "set")
