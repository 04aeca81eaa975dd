"""A segment recorded with no camera (the recorder waiting for it, or a camera lost for longer
than a segment) replays as CAN only: no frame, and every brake message in it passes.

Before, each command refused it ("no foxglove.CompressedImage camera topic"), and a fleet
batch counted the stretch a camera was down, the one whose brakes matter most to a safety
engineer, as a failed recording.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from tests.recgen import write_recording
from zsd_replay.cli import main
from zsd_replay.recording import RecordingMetadata, RecordingReader, RecordingWriter
from zsd_replay.recording import topics as t
from zsd_replay.recording.messages import GateDecision, RecorderStatus

BRAKES = range(10, 40)  # an AEBS1 demand on with each of these frames' times, CAN at 0 km/h


@pytest.fixture(scope="module")
def can_only(tmp_path_factory: pytest.TempPathFactory) -> Path:
    frames = [np.zeros((8, 8), np.uint8)] * 50  # times only: no frame is written
    path = tmp_path_factory.mktemp("canonly") / "canonly.mcap"
    return write_recording(path, frames, speed=lambda i: 0.0, brake_frames=BRAKES, camera=False)


def _run(*args: str) -> tuple[int, str, str]:
    result = CliRunner().invoke(main, list(args))
    return result.exit_code, result.stdout, result.stderr


def test_replay_decides_every_brake_message_and_passes_each(can_only: Path, tmp_path: Path) -> None:
    out = tmp_path / "r.mcap"
    code, stdout, stderr = _run("replay", str(can_only), "-o", str(out), "--json")
    assert code == 0, stderr
    report = json.loads(stdout)
    assert report["camera_topic"] is None and report["frames"] == 0
    assert report["gate"]["decisions"] == len(BRAKES)
    assert report["gate"]["suppressions"] == 0
    with out.open("rb") as f:
        reader = RecordingReader(f)
        decisions = [m.message for m in reader.messages([t.GATE_DECISION])]
    # recorded where the decision changes: the demand's first message, and one per change
    assert decisions
    assert all(d.action == GateDecision.ACTION_PASS and d.reason == "no_result" for d in decisions)
    code, stdout, _ = _run("replay", str(can_only))
    assert "camera none (CAN only: every brake message passes)" in stdout
    assert f"gate: {len(BRAKES)} brake requests, 0 suppressed" in stdout


def test_a_window_of_a_can_only_recording_is_replayed_not_refused(can_only: Path) -> None:
    # a window with no camera frame is refused in a recording that has a camera; here no
    # window could have one, and its brake messages are what is asked for
    code, stdout, stderr = _run("replay", str(can_only), "--start", "0.8", "--end", "1.2", "--json")
    assert code == 0, stderr
    assert 0 < json.loads(stdout)["gate"]["decisions"] < len(BRAKES)


def test_a_camera_topic_asked_for_is_still_required(can_only: Path) -> None:
    code, _, stderr = _run("replay", str(can_only), "--camera-topic", "/camera/image")
    assert code == 1
    assert "is not a foxglove.CompressedImage camera topic" in stderr


def test_batch_replays_it_beside_a_recording_with_a_camera(can_only: Path, tmp_path: Path) -> None:
    whole = Path(__file__).parents[2] / "recordings" / "idle_false_brake.mcap"
    out = tmp_path / "batch"
    code, stdout, stderr = _run(
        "batch", str(can_only), str(whole), "-o", str(out), "--workers", "1", "--report",
        str(tmp_path / "report"),
    )  # fmt: skip
    assert code == 0, stdout + stderr
    assert "2 replayed, 0 failed" in stdout
    with (out / "batch.csv").open() as f:
        rows = {r["name"]: r for r in csv.DictReader(f)}
    assert rows["canonly"]["error"] == "" and rows["canonly"]["frames"] == "0"
    assert int(rows["idle_false_brake"]["frames"]) > 0
    index = (tmp_path / "report" / "index.html").read_text()
    # first in the report: a stretch the camera was away is the worst case, said as such
    assert "no camera frame in the recording (CAN only: every brake message passed)" in index


def test_events_and_view_show_its_brakes(can_only: Path, tmp_path: Path) -> None:
    code, stdout, stderr = _run("events", str(can_only), "--json")
    assert code == 0, stderr
    [event] = json.loads(stdout)["events"]
    assert event["kind"] == "brake_at_standstill"
    rrd = tmp_path / "v.rrd"
    code, _, stderr = _run("view", str(can_only), "--save", str(rrd))
    assert code == 0, stderr
    assert rrd.stat().st_size > 0


def test_check_keeps_its_expected_output(can_only: Path, tmp_path: Path) -> None:
    folder = tmp_path / "recs"
    folder.mkdir()
    (folder / can_only.name).write_bytes(can_only.read_bytes())
    code, stdout, stderr = _run("check", str(folder), "--update")
    assert code == 0, stdout + stderr
    code, stdout, stderr = _run("check", str(folder))
    assert code == 0, stdout + stderr
    assert stdout.count(": ok") == 2  # both profiles


def test_calibrate_still_needs_a_camera(can_only: Path, tmp_path: Path) -> None:
    code, _, stderr = _run("calibrate", str(can_only), "-o", str(tmp_path / "v.toml"))
    assert code == 1
    assert "no foxglove.CompressedImage camera topic" in stderr


def test_a_segment_holding_only_the_recorders_status_replays_empty(tmp_path: Path) -> None:
    # the recorder's last segment at a stop, or its first before the bus: status alone
    path = tmp_path / "status.mcap"
    meta = RecordingMetadata(vehicle_id="v", camera_name="c", width=0, height=0, roi_profile="")
    with path.open("wb") as f, RecordingWriter(f, metadata=meta) as w:
        w.write_status(RecorderStatus(timestamp=1, message="stopped"), log_time=1)
    code, stdout, stderr = _run("replay", str(path), "--json")
    assert code == 0, stderr
    assert json.loads(stdout)["frames"] == 0


@pytest.mark.parametrize("topic", ["/vehicle/speed", "/recorder/status"])
def test_another_tools_file_on_our_topic_names_is_still_refused(tmp_path: Path, topic: str) -> None:
    from google.protobuf import descriptor_pb2, timestamp_pb2
    from mcap.writer import Writer

    path = tmp_path / "foreign.mcap"
    fds = descriptor_pb2.FileDescriptorSet()
    timestamp_pb2.DESCRIPTOR.CopyToProto(fds.file.add())
    with path.open("wb") as f:
        w = Writer(f)
        w.start(profile="", library="other-tool")
        schema = w.register_schema(
            name="google.protobuf.Timestamp", encoding="protobuf", data=fds.SerializeToString()
        )
        channel = w.register_channel(topic=topic, message_encoding="protobuf", schema_id=schema)
        for i in range(5):
            data = timestamp_pb2.Timestamp(seconds=i).SerializeToString()
            w.add_message(channel_id=channel, log_time=10**18 + i, publish_time=0, data=data)
        w.finish()
    code, _, stderr = _run("replay", str(path))
    assert code == 1 and "no foxglove.CompressedImage camera topic" in stderr


def test_rate_paces_a_can_only_replay_by_its_messages(can_only: Path) -> None:
    import time

    start = time.monotonic()
    code, _, stderr = _run("replay", str(can_only), "--rate", "4")
    assert code == 0, stderr
    assert time.monotonic() - start >= 1.98 / 4 * 0.9  # it took 0.03 s whatever the rate
