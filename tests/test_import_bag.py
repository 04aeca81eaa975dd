"""``zsd-replay import BAG``: ROS 1 and rosbag2 bags into our recording format, with the
same topics, schemas and metadata as a video import; a bad bag is one line."""

from __future__ import annotations

import json
from pathlib import Path

import can
import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from tests.recording.test_recover import _rerun, rerun_env  # noqa: F401  (fixture)
from tests.ros import bags
from zsd_replay.cli import main
from zsd_replay.recording import RecordingReader, topics
from zsd_replay.recording import messages as pb
from zsd_replay.sources.bag_importer import TOPIC_MAP_ATTACHMENT
from zsd_replay.vehicle.j1939 import (
    AEBS1_PGN,
    CCVS1_PGN,
    AebsState,
    build_id,
    encode_aebs1,
    encode_ccvs1,
)

RECORDING = Path(__file__).resolve().parent.parent / "recordings" / "idle_false_brake.mcap"
T0 = 1_781_000_000_000_000_000
MS = 1_000_000
TOPIC_MAP = """\
[camera]
topic = "/camera/front/compressed"

[speed]
topic = "/vehicle/twist"
field = "twist.linear.x"
scale = 3.6
"""


def _frame(k: int) -> bytes:
    rng = np.random.default_rng(k)
    image = rng.integers(0, 255, (96, 128, 3), dtype=np.uint8)
    return cv2.imencode(".jpg", image)[1].tobytes()


def _bag_messages() -> list[bags.Msg]:
    out: list[bags.Msg] = []
    for k in range(5):
        t = T0 + k * 40 * MS
        out.append(bags.compressed("/camera/front/compressed", t, _frame(k), stamp=t - MS))
        ccvs1 = can.Message(
            arbitration_id=build_id(CCVS1_PGN, 0, priority=6), is_extended_id=True,
            data=encode_ccvs1(2.0 * k),
        )  # fmt: skip
        out.append(bags.can_frame("/can/from_can_bus", t + MS, ccvs1, stamp=t + MS))
        out.append(bags.twist("/vehicle/twist", t + 2 * MS, 0.5 * k))
    aebs = can.Message(
        arbitration_id=build_id(AEBS1_PGN, 0x2A, priority=3), is_extended_id=True,
        data=encode_aebs1(AebsState(7, 3)),
    )  # fmt: skip
    out.append(bags.can_frame("/can/from_can_bus", T0 + 100 * MS, aebs))
    out.append(bags.compressed("/camera/rear/compressed", T0, _frame(99)))
    return out


def _schemas(reader: RecordingReader) -> dict[str, str]:
    return {t.topic: t.schema_name for t in reader.summary().topics}


@pytest.mark.parametrize("kind", bags.KINDS)
def test_import_a_bag_of_every_format(tmp_path: Path, kind: str) -> None:
    bag = bags.write_bag(tmp_path / "drive", kind, _bag_messages())
    topic_map = tmp_path / "truck17.toml"
    topic_map.write_text(TOPIC_MAP)
    labels = tmp_path / "labels.csv"
    labels.write_text("frame,state\n0,static\n4,moving\n")
    out = tmp_path / "rec.mcap"
    result = CliRunner().invoke(
        main,
        ["import", str(bag), "--topic-map", str(topic_map), "--labels", str(labels),
         "--vehicle-id", "truck17", "-o", str(out)],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    assert (
        "5 frames (128x96 at 25 fps), 6 CAN frames, 11 vehicle messages, 2 labels" in result.output
    )
    reader = RecordingReader(out.open("rb"))
    assert reader.report.complete
    assert _schemas(reader) == {
        topics.CAMERA_IMAGE: "foxglove.CompressedImage",
        topics.CAN_RAW: "zsd.CanFrame",
        topics.VEHICLE_SPEED: "zsd.VehicleSpeed",
        topics.AEB_STATE: "zsd.AebState",
        topics.GROUND_TRUTH_LABEL: "zsd.GroundTruthLabel",
    }
    meta = reader.metadata()
    assert meta is not None and (meta.vehicle_id, meta.width, meta.height) == ("truck17", 128, 96)
    assert meta.camera_name == "cam" and meta.roi_profile == "default"
    assert reader.attachment_data(TOPIC_MAP_ATTACHMENT).decode() == TOPIC_MAP
    msgs = list(reader.messages())
    images = [m for m in msgs if m.topic == topics.CAMERA_IMAGE]
    assert [bytes(m.message.data) for m in images] == [_frame(k) for k in range(5)]
    assert [m.log_time for m in images] == [T0 + k * 40 * MS for k in range(5)]
    assert [m.publish_time for m in images] == [T0 + k * 40 * MS - MS for k in range(5)]
    speeds = [m.message for m in msgs if m.topic == topics.VEHICLE_SPEED]
    ccvs1 = [s.speed_kmh for s in speeds if s.source == pb.SpeedSource.SPEED_SOURCE_CCVS1]
    twist = [s.speed_kmh for s in speeds if s.source == pb.SpeedSource.SPEED_SOURCE_IMPORT]
    assert ccvs1 == [0.0, 2.0, 4.0, 6.0, 8.0]
    assert twist == pytest.approx([0.0, 1.8, 3.6, 5.4, 7.2])
    [aeb] = [m for m in msgs if m.topic == topics.AEB_STATE]
    assert aeb.log_time == T0 + 100 * MS and aeb.message.brake_demand
    frames = [m.message for m in msgs if m.topic == topics.CAN_RAW]
    assert {f.channel for f in frames} == {"/can/from_can_bus"}
    gt = [m for m in msgs if m.topic == topics.GROUND_TRUTH_LABEL]
    assert [(m.message.frame, m.log_time) for m in gt] == [(0, T0), (4, T0 + 160 * MS)]


def _ros2_copy_of(recording: Path, out: Path) -> Path:
    """A rosbag2 MCAP of the recording's JPEG frames and raw CAN frames, as a fleet's
    ROS 2 truck would have recorded them (ros2_socketcan's can_msgs/msg/Frame)."""
    reader = RecordingReader(recording.open("rb"))
    msgs: list[bags.Msg] = []
    for m in reader.messages([topics.CAMERA_IMAGE, topics.CAN_RAW]):
        if m.topic == topics.CAMERA_IMAGE:
            jpeg = bytes(m.message.data)
            msgs.append(
                bags.compressed(
                    "/camera/image_raw/compressed", m.log_time, jpeg, stamp=m.publish_time
                )
            )
        else:
            f = m.message
            frame = can.Message(
                arbitration_id=f.arbitration_id, is_extended_id=f.is_extended, dlc=f.dlc,
                data=bytes(f.data), is_remote_frame=f.is_remote, is_error_frame=f.is_error,
            )  # fmt: skip
            msgs.append(bags.can_frame("/from_can_bus", m.log_time, frame, stamp=f.timestamp))
    return bags.write_bag(out, "mcap", msgs)


def _digest(runner: CliRunner, path: Path) -> str:
    result = runner.invoke(main, ["replay", str(path), "--json"])
    assert result.exit_code == 0, result.output
    return str(json.loads(result.output)["digest"])


@pytest.mark.slow
def test_a_ros2_mcap_of_a_recording_replays_to_the_same_digest(tmp_path: Path) -> None:
    bag = _ros2_copy_of(RECORDING, tmp_path / "idle_false_brake_ros2")
    out = tmp_path / "imported.mcap"
    runner = CliRunner()
    result = runner.invoke(main, ["import", str(bag), "-o", str(out)])
    assert result.exit_code == 0, result.output
    original = RecordingReader(RECORDING.open("rb"))
    imported = RecordingReader(out.open("rb"))
    for topic in (
        topics.CAMERA_IMAGE,
        topics.VEHICLE_SPEED,
        topics.AEB_STATE,
        topics.BRAKE_REQUEST,
    ):
        want = [(m.log_time, m.message.SerializeToString()) for m in original.messages([topic])]
        got = [(m.log_time, m.message.SerializeToString()) for m in imported.messages([topic])]
        if topic == topics.CAMERA_IMAGE:  # the frame id is the bag's, the bytes and times ours
            want = [(t, pb.CompressedImage.FromString(d).data) for t, d in want]
            got = [(t, pb.CompressedImage.FromString(d).data) for t, d in got]
        assert got == want, topic
    want = _digest(runner, RECORDING)
    assert _digest(runner, out) == want
    # read directly, the bag replays as its import does
    assert _digest(runner, bag) == want
    # and checks against the expected outputs kept for the recording
    for profile in ("default", "paper"):
        expected = RECORDING.with_name(f"{RECORDING.stem}.{profile}.expected.tsv")
        bag.with_name(f"{bag.stem}.{profile}.expected.tsv").write_text(expected.read_text())
    checked = runner.invoke(main, ["check", str(bag)])
    assert checked.exit_code == 0, checked.output


def _one_line(result: object, *needles: str) -> None:
    output = result.output  # type: ignore[attr-defined]
    assert result.exit_code == 1, output  # type: ignore[attr-defined]
    lines = output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("zsd-replay: error: "), output
    for needle in needles:
        assert needle in lines[0], output


def test_bad_bags_fail_in_one_line(tmp_path: Path) -> None:
    jpeg = _frame(0)
    nocam = bags.write_bag(tmp_path / "nocam", "db3", [bags.text("/notes", T0, "x")])
    twocams = bags.write_bag(tmp_path / "twocams", "bag", _bag_messages())
    wrongtype = tmp_path / "wrongtype.toml"
    wrongtype.write_text('[camera]\ntopic = "/notes"\n')
    mixed = bags.write_bag(
        tmp_path / "mixed",
        "mcap",
        [bags.compressed("/cam", T0, jpeg), bags.text("/notes", T0, "x")],
    )
    whole = bags.write_bag(tmp_path / "whole", "mcap", _bag_messages())
    torn = tmp_path / "torn.mcap"
    torn.write_bytes(whole.read_bytes()[: whole.stat().st_size * 2 // 3])
    badmap = tmp_path / "bad.toml"
    badmap.write_text('[speed]\ntopic = "/vehicle/twist"\nfield = "twist.linear.x"\nscale = -1\n')
    notabag = tmp_path / "folder"
    notabag.mkdir()
    log = tmp_path / "bus.asc"
    log.write_text("")
    vendor = bags.strip_definitions(
        bags.write_bag(
            tmp_path / "vendor", "db3",
            [bags.compressed("/cam", T0, jpeg), bags.vendor_speed("/acme/speed", T0, 1.0)],
        )
    )  # fmt: skip
    vendormap = tmp_path / "vendor.toml"
    vendormap.write_text('[speed]\ntopic = "/acme/speed"\nfield = "speed_mps"\n')
    out = tmp_path / "rec.mcap"
    cases = [
        (
            [str(vendor), "--topic-map", str(vendormap)],
            ("acme_msgs/msg/WheelSpeed, whose definition is neither",),
        ),
        ([str(nocam)], ("nocam.db3", "no camera topic", "/notes (std_msgs/msg/String)")),
        ([str(twocams)], ("several camera topics", "choose one with --camera-topic")),
        (
            [str(mixed), "--topic-map", str(wrongtype)],
            ("carries std_msgs/msg/String, not sensor_msgs/msg/CompressedImage",),
        ),
        ([str(torn)], ("torn.mcap (rosbag2 MCAP): cannot be read",)),
        ([str(whole), "--topic-map", str(badmap)], ("bad.toml: speed.scale = -1",)),
        ([str(notabag)], ("folder: a folder, but not a rosbag2 bag",)),
        ([str(RECORDING)], ("idle_false_brake.mcap: an MCAP file but not a ROS bag",)),
        ([str(whole), "--can", str(log)], ("not --can",)),
        ([str(whole), "--topic-map", str(tmp_path / "none.toml")], ("none.toml: cannot read",)),
    ]
    for args, needles in cases:
        result = CliRunner().invoke(main, ["import", *args, "-o", str(out)])
        _one_line(result, *needles)
        assert not out.exists(), args
    # once chosen, the two-camera bag imports
    result = CliRunner().invoke(
        main, ["import", str(twocams), "--camera-topic", "/camera/rear/compressed", "-o", str(out)]
    )
    assert result.exit_code == 0 and "1 frames (128x96" in result.output, result.output


def test_commands_read_a_bag_directly(tmp_path: Path) -> None:
    bag = bags.write_bag(tmp_path / "drive", "mcap-ros2", _bag_messages())
    one = bags.write_bag(tmp_path / "one", "bag", _bag_messages()[:-1])  # no rear camera
    topic_map = tmp_path / "truck17.toml"
    topic_map.write_text(TOPIC_MAP)
    runner = CliRunner()
    info = runner.invoke(main, ["info", str(one), "--json"])
    assert info.exit_code == 0, info.output
    names = {t["topic"] for t in json.loads(info.output)["topics"]}
    assert {topics.CAMERA_IMAGE, topics.CAN_RAW, topics.AEB_STATE} <= names
    events = runner.invoke(main, ["events", str(one), "--json"])
    assert events.exit_code == 0, events.output
    evaluated = runner.invoke(main, ["eval", str(one), "--json"])
    # read, and found to have no labels (a bag has none): nothing to score is an error
    assert evaluated.exit_code == 1, evaluated.output
    assert "no labelled recording among the 1 given" in evaluated.output
    batch = runner.invoke(main, ["batch", str(one), "-o", str(tmp_path / "batch"), "--json"])
    assert batch.exit_code == 0, batch.output
    assert json.loads(batch.output)["frames"] == 5
    # two cameras: the topic map chooses, for every command that reads the bag
    for command in (["info"], ["events"], ["view", "--save", str(tmp_path / "bag.rrd")]):
        chosen = runner.invoke(main, [*command, str(bag), "--topic-map", str(topic_map)])
        assert chosen.exit_code == 0, (command, chosen.output)
    assert (tmp_path / "bag.rrd").stat().st_size > 0
    _one_line(runner.invoke(main, ["replay", str(bag)]), "several camera topics", "--camera-topic")
    results = tmp_path / "results.mcap"
    result = runner.invoke(
        main,
        ["replay", str(bag), "--topic-map", str(topic_map), "-o", str(results), "--copy-inputs",
         "--json"],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    assert json.loads(result.output)["frames"] == 5
    copied = RecordingReader(results.open("rb"))
    sources = {m.message.source for m in copied.messages([topics.VEHICLE_SPEED])}
    # the topic map's twist came through beside the CCVS1 speed
    assert sources == {pb.SpeedSource.SPEED_SOURCE_CCVS1, pb.SpeedSource.SPEED_SOURCE_IMPORT}
    assert len(list(copied.messages([topics.DETECTOR_RESULT]))) == 5
    rear = runner.invoke(
        main, ["replay", str(bag), "--camera-topic", "/camera/rear/compressed", "--json"]
    )
    assert rear.exit_code == 0 and json.loads(rear.output)["frames"] == 1, rear.output
    ours = tmp_path / "ours.mcap"
    made = runner.invoke(main, ["import", str(bag), "--topic-map", str(topic_map), "-o", str(ours)])
    assert made.exit_code == 0, made.output
    refused = runner.invoke(main, ["replay", str(ours), "--topic-map", str(topic_map)])
    _one_line(refused, "ours.mcap: --topic-map is for ROS bags")


def test_a_bag_is_told_from_our_recording_by_its_header(tmp_path: Path) -> None:
    from zsd_replay.sources.ros.kind import is_ros_bag

    assert not is_ros_bag(RECORDING)
    for kind in bags.KINDS:
        assert is_ros_bag(bags.write_bag(tmp_path / kind, kind, _bag_messages()[:1])), kind
    other = tmp_path / "other.mcap"
    other.write_bytes(b"not an mcap file at all")
    assert not is_ros_bag(other)


@pytest.mark.parametrize("kind", ["mcap-ros2", "bag"])
def test_replay_copy_inputs_keeps_the_bags_channels_as_they_are(
    tmp_path: Path,
    kind: str,
    rerun_env: dict[str, str],  # noqa: F811
) -> None:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    bag = bags.write_bag(tmp_path / "drive", kind, _bag_messages())
    topic_map = tmp_path / "truck17.toml"
    topic_map.write_text(TOPIC_MAP)
    results = tmp_path / "results.mcap"
    result = CliRunner().invoke(
        main,
        ["replay", str(bag), "--topic-map", str(topic_map), "-o", str(results), "--copy-inputs"],
    )
    assert result.exit_code == 0, result.output
    reader = make_reader(results.open("rb"))
    summary = reader.get_summary()
    assert summary is not None
    channels = {
        c.topic: (c.message_encoding, summary.schemas[c.schema_id])
        for c in summary.channels.values()
    }
    ros = "ros1" if kind == "bag" else "cdr"
    encoding, schema = channels["/camera/front/compressed"]
    assert encoding == ros and schema.encoding == ("ros1msg" if kind == "bag" else "ros2msg")
    assert schema.name == (
        "sensor_msgs/CompressedImage" if kind == "bag" else "sensor_msgs/msg/CompressedImage"
    )
    assert {"/camera/rear/compressed", "/can/from_can_bus", "/vehicle/twist"} <= set(channels)
    assert channels[topics.DETECTOR_RESULT][0] == "protobuf"
    assert channels[topics.CAMERA_IMAGE][1].name == "foxglove.CompressedImage"
    ours = RecordingReader(results.open("rb"))
    assert len(list(ours.messages([topics.DETECTOR_RESULT]))) == 5
    assert ours.metadata() is not None and ours.config_text() is not None
    if kind == "mcap-ros2":  # an independent reader decodes the copied ROS 2 messages
        decoded = make_reader(results.open("rb"), decoder_factories=[DecoderFactory()])
        frames = [
            bytes(m.data)
            for _, _, _, m in decoded.iter_decoded_messages(topics=["/camera/front/compressed"])
        ]
        assert frames == [_frame(k) for k in range(5)]
    if kind == "bag":
        return  # rerun's MCAP importer decodes ROS 2 messages, not ROS 1 (Foxglove does both)
    # rerun shows the bag's own camera channel as images too
    rrd = tmp_path / "results.rrd"
    converted = _rerun(rerun_env, "mcap", "convert", str(results), "-o", str(rrd))
    assert converted.returncode == 0, converted.stderr
    printed = _rerun(rerun_env, "rrd", "print", str(rrd)).stdout
    rows = [
        line
        for line in printed.splitlines()
        if "- /camera/front/compressed -" in line and "EncodedImage:blob" in line
    ]
    assert sum(int(line.split(" with ")[1].split()[0]) for line in rows) == 5


def test_check_and_eval_take_the_topic_map_of_a_two_camera_bag(tmp_path: Path) -> None:
    """Without the map the bag's two cameras cannot be told apart; with it check passes."""
    bag = bags.write_bag(tmp_path / "drive", "mcap-ros2", _bag_messages())
    topic_map = tmp_path / "truck17.toml"
    topic_map.write_text(TOPIC_MAP)
    runner = CliRunner()
    _one_line(runner.invoke(main, ["check", str(bag), "--update"]), "several camera topics")
    made = runner.invoke(main, ["check", str(bag), "--update", "--topic-map", str(topic_map)])
    assert made.exit_code == 0, made.output
    checked = runner.invoke(main, ["check", str(bag), "--topic-map", str(topic_map), "--json"])
    assert checked.exit_code == 0, checked.output
    assert {c["status"] for c in json.loads(checked.output)["checks"]} == {"ok"}
    evaluated = runner.invoke(main, ["eval", str(bag), "--topic-map", str(topic_map), "--json"])
    assert evaluated.exit_code == 1, evaluated.output
    assert "no labelled recording among the 1 given" in evaluated.output


@pytest.mark.parametrize("kind", ["db3", "mcap"])
def test_a_file_of_a_bag_folder_is_an_input_too(tmp_path: Path, kind: str) -> None:
    # The folder alone was compared: `import BAG -o BAG/BAG.db3` wrote a recording over the
    # bag's data, exit 0, and the bag could not be read again (audit)
    bag = bags.write_bag(tmp_path / f"drive_{kind}", kind, _bag_messages()).parent
    before = {p.name: p.read_bytes() for p in bag.iterdir()}
    assert len(before) == 2  # the storage file and metadata.yaml
    runner = CliRunner()
    for name in before:
        out = str(bag / name)
        result = runner.invoke(main, ["import", str(bag), "-o", out])
        _one_line(result, out, "writing it would destroy")
    assert {p.name: p.read_bytes() for p in bag.iterdir()} == before


def test_a_bag_import_on_a_terminal_counts_its_frames(tmp_path: Path) -> None:
    # its frame count is not known ahead: the bar read "importing [---] 0/0" and never moved
    from tests.terminal import on_terminal

    bag = bags.write_bag(tmp_path / "drive", "db3", _bag_messages()).parent
    topic_map = tmp_path / "truck17.toml"
    topic_map.write_text(TOPIC_MAP)
    out = str(tmp_path / "x.mcap")
    code, said = on_terminal("import", str(bag), "-o", out, "--topic-map", str(topic_map))
    assert code == 0, said
    assert b"importing: 5 frames" in said and b"0/0" not in said
