from __future__ import annotations

import io

import pytest

from tests.recording.conftest import CONFIG, METADATA, T0, one_of_each, write_recording
from zsd_replay.errors import RecordingError
from zsd_replay.recording import RecordingReader, RecordingWriter, read_messages, topics
from zsd_replay.recording import messages as pb
from zsd_replay.recording.metadata import config_hash


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_every_message_type_round_trips(compression: str) -> None:
    items = one_of_each()
    data = write_recording(items, compression=compression)
    read = list(read_messages(io.BytesIO(data)))
    assert [(r.topic, r.log_time, r.publish_time) for r in read] == [
        (w.topic, w.log_time, w.publish_time) for w in items
    ]
    for got, want in zip(read, items, strict=True):
        assert type(got.message) is type(want.message)
        assert got.message == want.message
        assert got.schema_name == want.message.DESCRIPTOR.full_name
    # every schema of the package is covered
    assert {w.message.DESCRIPTOR.full_name for w in items} == set(pb.MESSAGE_CLASSES)


def test_metadata_and_config_round_trip() -> None:
    reader = RecordingReader(io.BytesIO(write_recording(one_of_each())))
    meta = reader.metadata()
    assert meta is not None
    assert meta.vehicle_id == METADATA.vehicle_id
    assert (meta.width, meta.height) == (64, 48)
    assert meta.config_hash == config_hash(CONFIG)
    assert reader.config_text() == CONFIG
    assert reader.report.complete
    assert not reader.report.data_lost


def test_messages_come_in_log_time_order_with_topic_and_time_filters() -> None:
    items = list(reversed(one_of_each()))  # written newest first
    data = write_recording(items, chunk_size=200)  # several chunks overlapping in time
    reader = RecordingReader(io.BytesIO(data))
    assert reader.summary().chunk_count > 2
    times = [m.log_time for m in reader.messages()]
    assert times == sorted(times)
    sub = list(reader.messages(topics=[topics.CAN_RAW, topics.VEHICLE_SPEED], start=T0 + 5))
    assert [m.topic for m in sub] == [topics.VEHICLE_SPEED]
    window = list(reader.messages(start=T0 + 2, end=T0 + 8))
    assert [m.log_time for m in window] == [T0 + 2, T0 + 4, T0 + 6]


def test_typed_conveniences_stamp_publish_time_with_the_device_time() -> None:
    buf = io.BytesIO()
    with RecordingWriter(buf, metadata=METADATA) as writer:
        writer.write_image(b"\xff\xd8jpeg", log_time=T0 + 5, publish_time=T0)
        writer.write_can_frame(pb.CanFrame(timestamp=T0 + 1, arbitration_id=1), log_time=T0 + 6)
        writer.write_detector_result(
            pb.DetectorResult(timestamp=T0 + 2), log_time=T0 + 7, live=True
        )
    read = list(read_messages(io.BytesIO(buf.getvalue())))
    assert [(m.topic, m.publish_time) for m in read] == [
        (topics.CAMERA_IMAGE, T0),
        (topics.CAN_RAW, T0 + 1),
        (topics.DETECTOR_LIVE_RESULT, T0 + 2),
    ]
    image = read[0].message
    assert image.timestamp.ToNanoseconds() == T0
    assert image.format == "jpeg"
    assert image.data == b"\xff\xd8jpeg"


def test_writer_rejects_a_second_type_on_a_topic_and_negative_times() -> None:
    with RecordingWriter(io.BytesIO(), metadata=METADATA) as writer:
        writer.write(topics.CAN_RAW, pb.CanFrame(), log_time=1, publish_time=1)
        with pytest.raises(RecordingError, match=r"carries 'zsd\.CanFrame'"):
            writer.write(topics.CAN_RAW, pb.VehicleSpeed(), log_time=2, publish_time=2)
        with pytest.raises(RecordingError, match="non-negative"):
            writer.write(topics.CAN_RAW, pb.CanFrame(), log_time=-1, publish_time=0)


def test_writer_rejects_a_config_hash_that_does_not_match() -> None:
    from dataclasses import replace

    with pytest.raises(RecordingError, match="config_hash"):
        RecordingWriter(
            io.BytesIO(), metadata=replace(METADATA, config_hash="00"), config_toml=CONFIG
        )
    with pytest.raises(RecordingError, match="compression 'gzip'"):
        RecordingWriter(io.BytesIO(), metadata=METADATA, compression="gzip")


def test_detector_result_converts_to_proto_and_back() -> None:
    from zsd_replay.detector.result import (
        DetectorResult,
        Latency,
        MotionState,
        Roi,
        UnknownReason,
    )
    from zsd_replay.recording.convert import detector_result_from_proto, detector_result_to_proto

    result = DetectorResult(
        frame=3,
        log_time=T0,
        state=MotionState.VIBRATION,
        valid=False,
        reason=UnknownReason.FEW_TRACKS,
        mean_displacement_px=0.1,
        sigma_x_px=0.2,
        sigma_y_px=0.3,
        sigma_px=0.36,
        keypoints=10,
        matches=9,
        inliers=8,
        tracks=7,
        full_tracks=6,
        roi_px=Roi(1, 2, 3, 4),
        roi_profile="far",
        roi_switched=False,
        clahe_clip=2.5,
        contrast_threshold=0.03,
        edge_threshold=12.0,
        shake_px=0.7,
        latency=Latency(enhance=1.5, total=3.0),
    )
    message = detector_result_to_proto(result, timestamp=T0 - 5)
    assert message.timestamp == T0 - 5
    back = detector_result_from_proto(pb.DetectorResult.FromString(message.SerializeToString()))
    assert back == result
    assert back.latency == result.latency
    # the proto mirrors every scalar of to_json()
    fields = set(pb.DetectorResult.DESCRIPTOR.fields_by_name)
    assert set(result.to_json()) <= fields


def test_a_detector_result_survives_its_proto_with_every_field() -> None:
    """Each field set away from its default comes back, so none is left out of convert."""
    from tests.factories import make_result
    from zsd_replay.detector import MotionState
    from zsd_replay.recording.convert import (
        detector_result_from_proto,
        detector_result_to_proto,
    )

    result = make_result(
        MotionState.VIBRATION,
        40_000_000,
        shake_px=0.31,
        last_motion_px=1.2,
        onset_excess_px=-0.4,
        onset_envelope_px=2.5,
        window_motion_px=2.2,
        return_gap_px=-0.15,
        returned=True,
        onset_held=True,
        roi_switched=True,
    )
    back = detector_result_from_proto(detector_result_to_proto(result, timestamp=1))
    assert back == result


@pytest.mark.parametrize("return_margin", [0.26, None])
def test_the_thresholds_a_result_was_decided_on_survive_its_proto(return_margin) -> None:
    """thresholds is compare=False on the result, so it is checked on its own."""
    from tests.factories import make_result
    from zsd_replay.detector import MotionState, Thresholds
    from zsd_replay.recording.convert import detector_result_from_proto, detector_result_to_proto

    th = Thresholds(
        mean=2.3,
        sigma=0.3,
        shake=0.12,
        stuck=0.2,
        per_interval=0.575,
        onset=0.29,
        onset_excess=0.14,
        onset_envelope_share=0.4,
        return_margin=return_margin,
        min_tracks=4,
        steady_moving=True,
        steady_without_tracks=False,
    )
    result = make_result(MotionState.STATIC, 40_000_000, thresholds=th)
    back = detector_result_from_proto(detector_result_to_proto(result, timestamp=1))
    assert back.thresholds == th
    # A result written without them reads back without them.
    bare = detector_result_from_proto(
        detector_result_to_proto(make_result(MotionState.STATIC, 0), timestamp=1)
    )
    assert bare.thresholds is None
