"""ROS bags read without ROS: the same typed records from every format and writer; every
bad bag (no camera, two cameras, a wrong type, a torn tail) one SourceError line."""

from __future__ import annotations

from pathlib import Path

import can
import cv2
import numpy as np
import pytest

from tests.ros import bags
from zsd_replay.errors import SourceError
from zsd_replay.sources.ros.bag import BagCanFrame, BagImage, BagSpeed, RosBag, is_bag
from zsd_replay.sources.ros.topic_map import parse_topic_map
from zsd_replay.vehicle.j1939 import CCVS1_PGN, build_id, encode_ccvs1

T0 = 1_781_000_000_000_000_000
MS = 1_000_000
CAMERA = "/camera/left/image_raw/compressed"


def _jpeg(level: int) -> bytes:
    return cv2.imencode(".jpg", np.full((48, 64, 3), level, np.uint8))[1].tobytes()


def _ccvs1(kmh: float) -> can.Message:
    return can.Message(
        arbitration_id=build_id(CCVS1_PGN, 0, priority=6),
        is_extended_id=True,
        data=encode_ccvs1(kmh),
    )


def _drive() -> list[bags.Msg]:
    """Three frames, a CCVS1 frame and a twist after each, header stamps 5 ms early."""
    out: list[bags.Msg] = []
    for k in range(3):
        t = T0 + k * 40 * MS
        out.append(bags.compressed(CAMERA, t, _jpeg(50 + k), stamp=t - 5 * MS))
        out.append(bags.can_frame("/can/from_can_bus", t + MS, _ccvs1(k * 1.5), stamp=t - 4 * MS))
        out.append(bags.twist("/vehicle/twist", t + 2 * MS, -0.5 * k, stamp=t - 3 * MS))
        out.append(bags.text("/diagnostics_text", t + 3 * MS, "ok"))
    return out


SPEED_MAP = '[speed]\ntopic = "/vehicle/twist"\nfield = "twist.linear.x"\nscale = 3.6\n'


@pytest.mark.parametrize("kind", bags.KINDS)
def test_every_format_and_writer_gives_the_same_records(tmp_path: Path, kind: str) -> None:
    path = bags.write_bag(tmp_path / "drive", kind, _drive())
    assert is_bag(path)
    with RosBag(path, parse_topic_map(SPEED_MAP)) as bag:
        assert bag.camera_topic == CAMERA
        assert bag.can_topics == ("/can/from_can_bus",)
        records = list(bag.records())
    images = [r for r in records if isinstance(r, BagImage)]
    frames = [r for r in records if isinstance(r, BagCanFrame)]
    speeds = [r for r in records if isinstance(r, BagSpeed)]
    assert [r.log_time for r in images] == [T0, T0 + 40 * MS, T0 + 80 * MS]
    assert [r.publish_time for r in images] == [T0 - 5 * MS, T0 + 35 * MS, T0 + 75 * MS]
    assert [r.data for r in images] == [_jpeg(50), _jpeg(51), _jpeg(52)]
    assert {r.format for r in images} == {"jpeg"} and images[0].frame_id == "cam"
    assert [bytes(f.frame.data) for f in frames] == [bytes(_ccvs1(k * 1.5).data) for k in range(3)]
    assert all(f.frame.is_extended_id and f.frame.arbitration_id == 0x18FEF100 for f in frames)
    assert [f.log_time for f in frames] == [T0 + MS + k * 40 * MS for k in range(3)]
    # a reversing truck's negative speed must not read as standing still: magnitudes
    assert [s.speed_kmh for s in speeds] == pytest.approx([0.0, 1.8, 3.6])
    assert [r.log_time for r in records] == sorted(r.log_time for r in records)


def test_header_time_stamps_each_record_by_its_header(tmp_path: Path) -> None:
    path = bags.write_bag(tmp_path / "drive", "mcap", _drive())
    with RosBag(path, parse_topic_map('time = "header"\n' + SPEED_MAP)) as bag:
        records = list(bag.records())
    firsts = {type(r).__name__: r.log_time for r in reversed(records)}
    assert firsts == {"BagImage": T0 - 5 * MS, "BagCanFrame": T0 - 4 * MS, "BagSpeed": T0 - 3 * MS}
    assert all(r.log_time == r.publish_time for r in records)


@pytest.mark.parametrize(
    ("msg", "field", "scale", "kmh"),
    [
        (bags.odometry("/odom", T0 + MS, 2.0), "twist.twist.linear.x", 3.6, 7.2),
        (bags.vendor_speed("/acme/wheel_speed", T0 + MS, 1.25), "speed_mps", 3.6, 4.5),
    ],
)
def test_speed_from_odometry_or_a_vendor_message(
    tmp_path: Path, msg: bags.Msg, field: str, scale: float, kmh: float
) -> None:
    path = bags.write_bag(tmp_path / "b", "db3", [bags.compressed(CAMERA, T0, _jpeg(9)), msg])
    topic_map = parse_topic_map(
        f'[speed]\ntopic = "{msg.topic}"\nfield = "{field}"\nscale = {scale}\n'
    )
    with RosBag(path, topic_map) as bag:
        [speed] = [r for r in bag.records() if isinstance(r, BagSpeed)]
    assert speed.speed_kmh == pytest.approx(kmh) and speed.log_time == T0 + MS


def test_a_speed_beyond_what_ccvs1_can_carry_is_not_available(tmp_path: Path) -> None:
    # a wrong field or scale (a stamp's seconds as km/h) read 1.7e9 km/h, valid (audit)
    msgs = [bags.compressed(CAMERA, T0, _jpeg(9)), bags.odometry("/odom", T0 + MS, 70.0)]
    path = bags.write_bag(tmp_path / "b", "db3", msgs)
    topic_map = parse_topic_map('[speed]\ntopic = "/odom"\nfield = "twist.twist.linear.x"\n')
    with RosBag(path, topic_map) as bag:  # 70 m/s read as km/h: 70, real
        [speed] = [r for r in bag.records() if isinstance(r, BagSpeed)]
    assert speed.speed_kmh == pytest.approx(70.0)
    topic_map = parse_topic_map(
        '[speed]\ntopic = "/odom"\nfield = "twist.twist.linear.x"\nscale = 3.6\n'
    )
    with RosBag(path, topic_map) as bag:  # 252 km/h: beyond CCVS1's 250.996
        [speed] = [r for r in bag.records() if isinstance(r, BagSpeed)]
    assert speed.speed_kmh is None


@pytest.mark.parametrize("encoding", ["mono8", "bgr8", "rgb8", "bayer_rggb8"])
def test_a_raw_image_topic_becomes_jpeg_frames(tmp_path: Path, encoding: str) -> None:
    channels = 3 if encoding in ("bgr8", "rgb8") else 1
    pixels = np.full((24, 32, channels) if channels == 3 else (24, 32), 90, np.uint8)
    path = bags.write_bag(
        tmp_path / "raw", "bag", [bags.raw_image("/camera/image_raw", T0, pixels, encoding)]
    )
    with RosBag(path) as bag:
        [frame] = list(bag.records())
    assert isinstance(frame, BagImage) and frame.format == "jpeg"
    decoded = cv2.imdecode(np.frombuffer(frame.data, np.uint8), cv2.IMREAD_COLOR)
    assert decoded.shape == (24, 32, 3) and abs(int(decoded[12, 16, 1]) - 90) <= 2


def _one_line(err: pytest.ExceptionInfo[SourceError], *needles: str) -> None:
    message = str(err.value)
    assert "\n" not in message, message
    for needle in needles:
        assert needle in message, message


def test_a_bag_without_a_camera_lists_its_topics(tmp_path: Path) -> None:
    path = bags.write_bag(tmp_path / "nocam", "mcap", [bags.text("/notes", T0, "x")])
    with pytest.raises(SourceError) as err:
        RosBag(path)
    _one_line(err, "nocam.mcap", "no camera topic", "/notes (std_msgs/msg/String)")


def test_two_cameras_ask_to_choose_one(tmp_path: Path) -> None:
    msgs = [
        bags.compressed("/left/compressed", T0, _jpeg(1)),
        bags.compressed("/right/compressed", T0, _jpeg(2)),
    ]
    path = bags.write_bag(tmp_path / "two", "bag", msgs)
    with pytest.raises(SourceError) as err:
        RosBag(path)
    _one_line(
        err,
        "several camera topics (/left/compressed, /right/compressed)",
        "--camera-topic",
        "--topic-map",
    )
    with RosBag(path, parse_topic_map('[camera]\ntopic = "/right/compressed"\n')) as bag:
        assert [r.data for r in bag.records()] == [_jpeg(2)]
    with RosBag(path, camera_topic="/left/compressed") as bag:
        assert [r.data for r in bag.records()] == [_jpeg(1)]


@pytest.mark.parametrize(
    ("topic_map", "needles"),
    [
        (
            '[camera]\ntopic = "/notes"\n',
            ("camera topic '/notes' carries std_msgs/msg/String, not",),
        ),
        ('[camera]\ntopic = "/nowhere"\n', ("camera topic '/nowhere' is not in the bag",)),
        ('[can]\ntopics = ["/notes"]\n', ("can topic '/notes' carries std_msgs/msg/String",)),
        (
            '[speed]\ntopic = "/vehicle/twist"\nfield = "twist.linear.w"\n',
            ("has no field 'w' (has: x, y, z)",),
        ),
        (
            '[speed]\ntopic = "/notes"\nfield = "data"\n',
            ("speed.field 'data' of '/notes' is str, not a number",),
        ),
    ],
)
def test_a_topic_of_the_wrong_type_is_one_line(
    tmp_path: Path, topic_map: str, needles: tuple[str, ...]
) -> None:
    msgs = [*_drive(), bags.text("/notes", T0 + 500 * MS, "x")]
    path = bags.write_bag(tmp_path / "b", "mcap", msgs)
    with pytest.raises(SourceError) as err, RosBag(path, parse_topic_map(topic_map)) as bag:
        list(bag.records())
    _one_line(err, *needles)


def test_an_unknown_image_format_is_one_line(tmp_path: Path) -> None:
    path = bags.write_bag(
        tmp_path / "b", "mcap", [bags.compressed(CAMERA, T0, b"RIFF....WEBP", fmt="webp")]
    )
    with pytest.raises(SourceError) as err, RosBag(path) as bag:
        list(bag.records())
    _one_line(err, CAMERA, "format 'webp' is neither JPEG nor PNG")


@pytest.mark.parametrize("kind", ["mcap", "db3", "bag", "mcap-ros2"])
@pytest.mark.parametrize("keep", [0.5, 0.9])
def test_a_torn_tail_is_one_line(tmp_path: Path, kind: str, keep: float) -> None:
    whole = bags.write_bag(tmp_path / "whole", kind, _drive() * 1)
    data = whole.read_bytes()
    torn = tmp_path / f"torn{whole.suffix}"
    torn.write_bytes(data[: int(len(data) * keep)])
    with pytest.raises(SourceError) as err, RosBag(torn) as bag:
        list(bag.records())
    _one_line(err, str(torn))


def test_a_missing_bag_is_one_line(tmp_path: Path) -> None:
    with pytest.raises(SourceError, match=r"none\.bag: no such bag"):
        RosBag(tmp_path / "none.bag")


def test_a_bag_without_definitions_reads_the_standard_types_and_can_msgs(tmp_path: Path) -> None:
    msgs = [
        bags.compressed(CAMERA, T0, _jpeg(7)),
        bags.can_frame("/can", T0 + MS, _ccvs1(3.0)),
        bags.twist("/vehicle/twist", T0 + 2 * MS, 1.0),
    ]
    path = bags.strip_definitions(bags.write_bag(tmp_path / "humble", "db3", msgs))
    with RosBag(path, parse_topic_map(SPEED_MAP)) as bag:
        kinds = [type(r).__name__ for r in bag.records()]
    assert kinds == ["BagImage", "BagCanFrame", "BagSpeed"]


def test_an_unknown_message_type_is_one_line(tmp_path: Path) -> None:
    msgs = [bags.compressed(CAMERA, T0, _jpeg(7)), bags.vendor_speed("/acme/speed", T0 + MS, 1.0)]
    path = bags.strip_definitions(bags.write_bag(tmp_path / "humble", "db3", msgs))
    topic_map = parse_topic_map('[speed]\ntopic = "/acme/speed"\nfield = "speed_mps"\n')
    with pytest.raises(SourceError) as err:
        RosBag(path, topic_map)
    _one_line(err, "'/acme/speed' carries acme_msgs/msg/WheelSpeed, whose definition is neither")


@pytest.mark.parametrize("kind", ["mcap", "db3", "bag"])
def test_random_can_frames_come_back_as_written(tmp_path: Path, kind: str) -> None:
    rng = np.random.default_rng(17)
    frames = []
    for _ in range(200):
        extended = bool(rng.integers(2))
        dlc = int(rng.integers(0, 9))
        frames.append(
            can.Message(
                arbitration_id=int(rng.integers(0, 1 << 29 if extended else 1 << 11)),
                is_extended_id=extended,
                is_remote_frame=bool(rng.integers(8) == 0),
                is_error_frame=bool(rng.integers(16) == 0),
                dlc=dlc,
                data=rng.integers(0, 256, dlc, dtype=np.uint8).tobytes(),
                check=False,
            )
        )
    msgs = [bags.compressed(CAMERA, T0, _jpeg(1))]
    msgs += [bags.can_frame("/can", T0 + (k + 1) * MS, f) for k, f in enumerate(frames)]
    path = bags.write_bag(tmp_path / "can", kind, msgs)
    with RosBag(path) as bag:
        got = [r.frame for r in bag.records() if isinstance(r, BagCanFrame)]

    def key(m: can.Message) -> tuple[object, ...]:
        flags = (m.is_extended_id, m.is_remote_frame, m.is_error_frame)
        return (m.arbitration_id, *flags, m.dlc, bytes(m.data))

    assert [key(m) for m in got] == [key(m) for m in frames]
