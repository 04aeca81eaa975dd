"""``zsd-replay import``: video + CAN log + labels into one recording; bad input in one line."""

from __future__ import annotations

import math
import subprocess
from pathlib import Path

import can
import pytest
from click.testing import CliRunner

from tests.recording.test_recover import _rerun, rerun_env  # noqa: F401  (fixture)
from zsd_replay.cli import main
from zsd_replay.errors import CanError
from zsd_replay.recording import RecordingReader, topics
from zsd_replay.recording import messages as pb
from zsd_replay.sources.importer import _can_envelopes
from zsd_replay.vehicle.decode import CanDecoder
from zsd_replay.vehicle.j1939 import (
    AEBS1_PGN,
    CCVS1_PGN,
    AebsState,
    build_id,
    encode_aebs1,
    encode_ccvs1,
)
from zsd_replay.vehicle.sources import SkippedFrames, read_log

FFMPEG = "/usr/bin/ffmpeg"
FPS, FRAMES = 10, 12
LOG_T0 = 1_700_000_000.0  # the log's own (absolute) time of its first frame


@pytest.fixture(scope="module")
def video(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("import") / "clip.mp4"
    subprocess.run(
        [FFMPEG, "-loglevel", "error", "-y", "-f", "lavfi", "-i",
         f"testsrc2=size=160x120:rate={FPS}", "-frames:v", str(FRAMES), "-c:v", "mpeg4",
         str(path)],
        check=True,
    )  # fmt: skip
    return path


def _write_log(path: Path) -> list[float]:
    speeds = [10.0 + 0.5 * k for k in range(20)]
    with can.Logger(str(path)) as log:
        for k, speed in enumerate(speeds):
            log.on_message_received(
                can.Message(
                    timestamp=LOG_T0 + k * 0.05,
                    arbitration_id=build_id(CCVS1_PGN, 0, priority=6),
                    is_extended_id=True,
                    data=encode_ccvs1(speed),
                )
            )
        log.on_message_received(
            can.Message(
                timestamp=LOG_T0 + 0.5,
                arbitration_id=build_id(AEBS1_PGN, 0x2A, priority=3),
                is_extended_id=True,
                data=encode_aebs1(AebsState(7, 3)),
            )
        )
    return speeds


@pytest.mark.parametrize("suffix", [".blf", ".asc", ".log", ".mf4"])
def test_import_video_can_log_and_labels(tmp_path: Path, video: Path, suffix: str) -> None:
    log = tmp_path / f"bus{suffix}"
    speeds = _write_log(log)
    labels = tmp_path / "labels.csv"
    labels.write_text("frame,state,speed_kmh\n0,static,0\n3,moving,12.5\n11,vibration,\n")
    out = tmp_path / "rec.mcap"
    result = CliRunner().invoke(
        main,
        ["import", str(video), "--can", str(log), "--labels", str(labels),
         "--can-offset", "0.25", "-o", str(out)],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    reader = RecordingReader(out.open("rb"))
    assert reader.report.complete
    msgs = list(reader.messages())
    images = [m for m in msgs if m.topic == topics.CAMERA_IMAGE]
    assert [m.log_time for m in images] == [round(i * 1e9 / FPS) for i in range(FRAMES)]
    can_times = [m.log_time for m in msgs if m.topic == topics.CAN_RAW]
    assert can_times[:3] == [250_000_000, 300_000_000, 350_000_000]
    got = [m.message for m in msgs if m.topic == topics.VEHICLE_SPEED]
    assert [s.speed_kmh for s in got] == speeds
    assert all(s.source == pb.SpeedSource.SPEED_SOURCE_CCVS1 for s in got)
    if suffix != ".asc":  # ASC stores times relative to its start, not absolute
        assert got[0].timestamp == pytest.approx(LOG_T0 * 1e9, abs=1e3)
    [aeb] = [m for m in msgs if m.topic == topics.AEB_STATE]
    assert aeb.log_time == 750_000_000 and aeb.message.brake_demand
    gt = [m for m in msgs if m.topic == topics.GROUND_TRUTH_LABEL]
    assert [(m.message.frame, m.message.state) for m in gt] == [
        (0, pb.MotionState.MOTION_STATE_STATIC),
        (3, pb.MotionState.MOTION_STATE_MOVING),
        (11, pb.MotionState.MOTION_STATE_VIBRATION),
    ]
    assert gt[1].log_time == images[3].log_time and gt[1].message.speed_kmh == 12.5
    # an empty speed is not known, never 0 km/h (eval counts such a moving frame at speed)
    assert gt[0].message.speed_kmh == 0.0 and math.isnan(gt[2].message.speed_kmh)


def test_negative_offset_puts_can_before_the_video(tmp_path: Path, video: Path) -> None:
    log = tmp_path / "bus.blf"
    _write_log(log)
    out = tmp_path / "rec.mcap"
    args = ["import", str(video), "--can", str(log), "--can-offset", "-0.5", "-o", str(out)]
    assert CliRunner().invoke(main, args).exit_code == 0
    msgs = list(RecordingReader(out.open("rb")).messages())
    assert next(m for m in msgs if m.topic == topics.CAN_RAW).log_time == 0
    assert next(m for m in msgs if m.topic == topics.CAMERA_IMAGE).log_time == 500_000_000


def test_a_log_out_of_time_order_keeps_every_frame_placed_from_its_earliest(
    tmp_path: Path, video: Path
) -> None:
    log = tmp_path / "bus.log"
    speeds = _write_log(log)
    # A first line later than the rest: its frames before it were dropped (1 CAN frame).
    late = f"({LOG_T0 + 5:.6f}) can0 {build_id(CCVS1_PGN, 0, priority=6):08X}#FF0005FFFFFFFFFF"
    log.write_text(late + "\n" + log.read_text())
    out = tmp_path / "rec.mcap"
    args = ["import", str(video), "--can", str(log), "--can-offset", "0.25", "-o", str(out)]
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 0, result.output
    assert "22 CAN frames" in result.stdout, result.output
    # Said: its earliest frame is 5 s before its first line, which a wrong stamp would be too
    assert result.stderr.count("\n") == 1
    assert "its times count from its earliest frame, frame 2 at" in result.stderr
    msgs = list(RecordingReader(out.open("rb")).messages())
    can_times = [m.log_time for m in msgs if m.topic == topics.CAN_RAW]
    # The earliest frame is at --can-offset, as the first one of a log in order is.
    assert can_times[:2] == [250_000_000, 300_000_000] and can_times[-1] == 5_250_000_000
    got = [m.message.speed_kmh for m in msgs if m.topic == topics.VEHICLE_SPEED]
    assert got == [*speeds, 5.0]
    strict = CliRunner().invoke(main, [*args, "--strict"])
    assert strict.exit_code == 1 and strict.output.count("\n") == 1, strict.output
    assert "5.000 s before its first" in strict.output


def test_one_stamp_far_before_the_rest_is_said_for_it_moves_every_frame(
    tmp_path: Path, video: Path
) -> None:
    # An RTC not yet set, a converter's 0.0: the whole log moved 54 years from the video,
    # exit 0 and nothing said (review)
    log = tmp_path / "bus.log"
    _write_log(log)
    lines = log.read_text().splitlines(keepends=True)
    bad = f"(0.000000) can0 {build_id(CCVS1_PGN, 0, priority=6):08X}#FF0005FFFFFFFFFF\n"
    log.write_text("".join([*lines[:3], bad, *lines[3:]]))
    result = CliRunner().invoke(
        main, ["import", str(video), "--can", str(log), "-o", str(tmp_path / "r.mcap")]
    )
    assert result.exit_code == 0, result.output
    assert "frame 4 at 0.000000 s" in result.stderr and "away from the video" in result.stderr


def test_a_frame_before_the_earliest_one_found_is_counted_or_fails_strict(tmp_path: Path) -> None:
    # What a log that changed between the two readings of an import gives.
    log = tmp_path / "bus.log"
    _write_log(log)
    frames = read_log(log)
    decoder = CanDecoder()
    skipped = SkippedFrames()
    envelopes = _can_envelopes(
        frames, decoder, 0, [0, 0], earliest=LOG_T0 + 0.1, skipped=skipped, source=str(log)
    )
    raw = [e.log_time for e in envelopes if e.topic == topics.CAN_RAW]
    assert raw[:2] == [0, 50_000_000] and len(raw) == 21 - 2
    assert skipped.count == 2 and "frame 1: '(1700000000.000000) 18FEF100#" in skipped.examples[0]
    assert "before the log's earliest frame" in skipped.examples[0]
    strict = _can_envelopes(
        read_log(log), decoder, 0, [0, 0], earliest=LOG_T0 + 0.1, skipped=None, source=str(log)
    )
    with pytest.raises(CanError, match=r"bus\.log' frame 1: .*before the log's earliest frame"):
        list(strict)


def test_a_cut_blf_is_warned_about_and_fails_strict(tmp_path: Path, video: Path) -> None:
    whole = tmp_path / "whole.blf"
    _write_log(whole)
    log = tmp_path / "cut.blf"
    log.write_bytes(whole.read_bytes()[:-40])  # inside its one container's data
    out = tmp_path / "rec.mcap"
    result = CliRunner().invoke(main, ["import", str(video), "--can", str(log), "-o", str(out)])
    # Before: 'N CAN frames', exit 0 and not a word, also under --strict.
    assert result.exit_code == 0, result.output
    [warning] = result.stderr.splitlines()
    assert warning.startswith(f"zsd-replay: warning: {log}: the rest is unreadable: after frame")
    assert "breaks off inside the container" in warning
    assert "of the 21 objects its header counts" in warning
    strict = CliRunner().invoke(main, ["import", str(video), "--can", str(log), "-o",
                                       str(tmp_path / "strict.mcap"), "--strict"])  # fmt: skip
    assert strict.exit_code == 1 and strict.output.count("\n") == 1, strict.output
    assert "breaks off inside the container" in strict.output
    assert not (tmp_path / "strict.mcap").exists()
    log.write_bytes(b"")
    empty = CliRunner().invoke(main, ["import", str(video), "--can", str(log), "-o", str(out)])
    assert empty.exit_code == 1 and empty.output.count("\n") == 1, empty.output
    assert empty.output.endswith("(Vector BLF): the file is empty\n")


def test_can_offset_without_a_can_log_is_a_usage_error(tmp_path: Path, video: Path) -> None:
    out = tmp_path / "rec.mcap"
    args = ["import", str(video), "--can-offset", "-0.5", "-o", str(out)]
    result = CliRunner().invoke(main, args)
    # Before: exit 0, and the offset, meant for a log, started the video 0.5 s in.
    assert result.exit_code == 2, result.output
    assert result.stderr.count("\n") == 1 and "no --can is given" in result.stderr
    assert "import --help')" in result.stderr  # the command's own help
    assert not out.exists()


def test_rerun_converts_an_imported_recording_to_images(
    tmp_path: Path,
    video: Path,
    rerun_env: dict[str, str],  # noqa: F811
) -> None:
    out = tmp_path / "rec.mcap"
    assert CliRunner().invoke(main, ["import", str(video), "-o", str(out)]).exit_code == 0
    rrd = tmp_path / "rec.rrd"
    converted = _rerun(rerun_env, "mcap", "convert", str(out), "-o", str(rrd))
    assert converted.returncode == 0, converted.stderr
    printed = _rerun(rerun_env, "rrd", "print", str(rrd))
    rows = [
        line
        for line in printed.stdout.splitlines()
        if f"- {topics.CAMERA_IMAGE} -" in line and "EncodedImage:blob" in line
    ]
    assert sum(int(line.split(" with ")[1].split()[0]) for line in rows) == FRAMES


BAD_LABELS = {
    "bad_state": ("frame,state\n0,flying\n", "'flying'"),
    "missing_column": ("frame,speed_kmh\n0,3\n", "'state'"),
    "bad_frame": ("frame,state\nx,static\n", "'x'"),
    "beyond_the_video": ("frame,state\n99,static\n", "frame 99"),
    # Accepted in silence before: the later 'frame' won, 0 labels, the extra cell ignored.
    "column_twice": ("frame,state,frame\n0,static,5\n", ":1: labels CSV has column 'frame' twice"),
    "no_row": ("frame,state,speed_kmh\n\n", "a header but no label"),
    "extra_cell": ("frame,state\n0,moving\n1,moving,extra\n", ":3: 3 cells, but the header"),
    "empty": ("", "labels CSV is empty"),
}


@pytest.mark.parametrize("case", sorted(BAD_LABELS))
def test_bad_labels_fail_in_one_line(tmp_path: Path, video: Path, case: str) -> None:
    text, needle = BAD_LABELS[case]
    labels = tmp_path / "labels.csv"
    labels.write_text(text)
    out = tmp_path / "rec.mcap"
    result = CliRunner().invoke(
        main, ["import", str(video), "--labels", str(labels), "-o", str(out)]
    )
    assert result.exit_code == 1
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], result.output
    assert not out.exists()


def test_labels_of_excel_csv_utf8_with_a_byte_order_mark_are_read(
    tmp_path: Path, video: Path
) -> None:
    labels = tmp_path / "labels.csv"
    # Excel's "CSV UTF-8"; a trailing comma is an empty cell, no extra one.
    labels.write_bytes(b"\xef\xbb\xbfframe,state\r\n0,moving\r\n4,static,\r\n")
    out = tmp_path / "rec.mcap"
    args = ["import", str(video), "--labels", str(labels), "-o", str(out)]
    result = CliRunner().invoke(main, args)
    # Before: "lacks column(s) ['frame'] (has ['\ufeffframe', 'state'])".
    assert result.exit_code == 0, result.output
    assert "2 labels" in result.stdout
    gt = list(RecordingReader(out.open("rb")).messages([topics.GROUND_TRUTH_LABEL]))
    assert [(m.message.frame, m.message.state) for m in gt] == [
        (0, pb.MotionState.MOTION_STATE_MOVING),
        (4, pb.MotionState.MOTION_STATE_STATIC),
    ]


def test_bad_inputs_fail_in_one_line(tmp_path: Path, video: Path) -> None:
    unknown = tmp_path / "bus.xyz"
    unknown.write_text("1 2 3\n")
    notvideo = tmp_path / "notes.mp4"
    notvideo.write_text("not a video")
    out = tmp_path / "rec.mcap"
    cases = [
        (["import", str(video), "--can", str(unknown)], "unsupported CAN log format"),
        (["import", str(video), "--can", str(tmp_path / "none.blf")], "none.blf"),
        (["import", str(tmp_path / "none.mp4")], "none.mp4"),
        (["import", str(notvideo)], "notes.mp4"),
    ]
    for args, needle in cases:
        result = CliRunner().invoke(main, [*args, "-o", str(out)])
        assert result.exit_code == 1, (args, result.output)
        lines = result.output.strip().splitlines()
        assert len(lines) == 1 and needle in lines[0], (args, result.output)
        assert not out.exists()


REAL = Path(__file__).resolve().parent / "data" / "dashcam_highway_1280x720.mp4"


@pytest.mark.parametrize("command", ["import", "detect"])
def test_a_video_cut_short_is_said_and_a_whole_one_is_not(tmp_path: Path, command: str) -> None:
    cut = tmp_path / "cut.mp4"
    cut.write_bytes(REAL.read_bytes()[: REAL.stat().st_size * 2 // 5])
    for video, short in ((cut, True), (REAL, False)):
        args = [command, str(video)]
        args += ["-o", str(tmp_path / "out.mcap")] if command == "import" else ["--jsonl", "-"]
        result = CliRunner().invoke(main, args)
        assert result.exit_code == 0, result.output
        said = "frames its container declares could be decoded" in result.stderr
        assert said is short, result.stderr  # before: 'N frames' and nothing more
