from __future__ import annotations

import io
import json
from pathlib import Path

import pytest
from click.testing import CliRunner
from mcap.writer import Writer as McapWriter

from tests.recording.conftest import T0, Written, jpeg, write_recording
from zsd_replay.cli import main
from zsd_replay.errors import RecordingError
from zsd_replay.recording import RecordingReader, camera_topics, recording_info, topics
from zsd_replay.recording import messages as pb

FRAME = 33_333_333
CAN = 10_000_000


def _timed_recording() -> list[Written]:
    """Camera at 30 Hz with two frames missing; CAN at 100 Hz starting 2 ms before the camera."""
    items = []
    for i in range(30):
        if i in (10, 11):
            continue
        t = T0 + i * FRAME
        image = pb.CompressedImage(data=jpeg(i, 16, 16), format="jpeg")
        items.append(Written(topics.CAMERA_IMAGE, image, t, t))
    for i in range(100):
        t = T0 - 2_000_000 + i * CAN
        items.append(Written(topics.CAN_RAW, pb.CanFrame(timestamp=t), t, t))
    return sorted(items, key=lambda w: w.log_time)


def test_info_computes_rates_gaps_and_camera_can_offset() -> None:
    info = recording_info(RecordingReader(io.BytesIO(write_recording(_timed_recording()))))
    by_topic = {t.topic: t for t in info.topics}
    camera, can = by_topic[topics.CAMERA_IMAGE], by_topic[topics.CAN_RAW]
    assert camera.message_count == 28
    assert camera.median_period_ns == FRAME
    assert camera.largest_gap_ns == 3 * FRAME
    assert camera.largest_gap_at == T0 + 12 * FRAME
    assert camera.gaps == 0  # 3 periods is not more than 3x the median
    assert camera.rate_hz == pytest.approx(27 / (29 * FRAME / 1e9))
    assert can.rate_hz == pytest.approx(100.0)
    assert can.gaps == 0
    assert info.camera_can is not None
    assert info.camera_can.first_offset_ns == 2_000_000
    # each frame's nearest CAN frame: CAN runs every 10 ms from -2 ms
    expected = sorted(
        min(
            (T0 + i * FRAME) - (T0 - 2_000_000 + k * CAN)
            for k in range(100)
            if abs((T0 + i * FRAME) - (T0 - 2_000_000 + k * CAN)) <= CAN // 2
        )
        for i in range(30)
        if i not in (10, 11)
    )
    assert info.camera_can.median_nearest_offset_ns == int((expected[13] + expected[14]) / 2)
    assert info.duration_ns == info.end_time - info.start_time  # type: ignore[operator]
    assert info.metadata is not None and info.metadata.vehicle_id == "truck-007"


def test_info_counts_gaps_longer_than_three_periods() -> None:
    items = [Written(topics.CAN_RAW, pb.CanFrame(), T0 + i * CAN, T0) for i in range(20)]
    items += [Written(topics.CAN_RAW, pb.CanFrame(), T0 + (25 + i) * CAN, T0) for i in range(5)]
    items += [Written(topics.CAN_RAW, pb.CanFrame(), T0 + (40 + i) * CAN, T0) for i in range(5)]
    info = recording_info(RecordingReader(io.BytesIO(write_recording(items))))
    (can,) = info.topics
    assert can.gaps == 2
    assert can.largest_gap_ns == 11 * CAN


def test_two_sources_sharing_stamps_on_one_topic_are_no_gaps() -> None:
    # CCVS1 and a bag's twist both on /vehicle/speed at 10 Hz with the same stamps: the
    # median step was 0 and every 100 ms step counted as a gap ("gaps>3x 19"; audit)
    speed = pb.VehicleSpeed(speed_kmh=1.0, valid=True)
    items = [Written(topics.VEHICLE_SPEED, speed, T0 + i * 10 * CAN, T0) for i in range(20)]
    info = recording_info(RecordingReader(io.BytesIO(write_recording(items + items))))
    (stats,) = info.topics
    assert stats.message_count == 40
    assert stats.median_period_ns == 10 * CAN and stats.gaps == 0


def test_info_cli_prints_text_and_json(tmp_path: Path) -> None:
    path = tmp_path / "rec.mcap"
    path.write_bytes(write_recording(_timed_recording()))
    runner = CliRunner()
    text = runner.invoke(main, ["info", str(path)])
    assert text.exit_code == 0, text.output
    assert "/camera/image" in text.output and "truck-007" in text.output
    js = runner.invoke(main, ["info", str(path), "--json"])
    assert js.exit_code == 0, js.output
    data = json.loads(js.output)
    assert data["camera_can"]["first_offset_ns"] == 2_000_000
    assert {t["topic"] for t in data["topics"]} == {topics.CAMERA_IMAGE, topics.CAN_RAW}
    assert data["report"]["complete"] is True
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"")
    failed = runner.invoke(main, ["info", str(bad)])
    assert failed.exit_code == 1
    assert f"{bad}: empty file" in failed.output


def _foreign_file() -> bytes:
    """An MCAP from another writer: a camera on its own topic, a JSON channel, no chunks."""
    from mcap_protobuf.writer import Writer as ProtobufWriter

    buf = io.BytesIO()
    writer = ProtobufWriter(buf)
    image = pb.CompressedImage(data=jpeg(3, 16, 16), format="jpeg", frame_id="front")
    for i in range(3):
        writer.write_message("/front/compressed", image, log_time=T0 + i, publish_time=T0 + i)
    writer.finish()
    return buf.getvalue()


def test_reads_a_foreign_file_and_finds_its_camera_by_schema() -> None:
    reader = RecordingReader(io.BytesIO(_foreign_file()))
    assert reader.metadata() is None
    assert reader.config_text() is None
    assert camera_topics(reader.summary()) == ("/front/compressed",)
    got = list(reader.messages(topics=reader.camera_topics()))
    assert len(got) == 3 and got[0].message.frame_id == "front"


def test_unchunked_file_with_json_channel() -> None:
    buf = io.BytesIO()
    writer = McapWriter(buf, use_chunking=False)
    writer.start()
    schema = writer.register_schema("Speed", "jsonschema", b"{}")
    channel = writer.register_channel("/speed_json", "json", schema)
    for i in range(4):
        writer.add_message(channel, log_time=T0 + 10 - i, data=b'{"v": 1}', publish_time=T0)
    writer.finish()
    reader = RecordingReader(io.BytesIO(buf.getvalue()))
    assert [m.log_time for m in reader.raw_messages()] == [T0 + 7, T0 + 8, T0 + 9, T0 + 10]
    with pytest.raises(RecordingError, match="message encoding 'json'"):
        list(reader.messages())
    info = recording_info(reader)
    assert info.topics[0].message_count == 4
    assert info.camera_can is None
