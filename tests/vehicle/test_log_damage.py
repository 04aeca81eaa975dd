"""Malformed CAN logs: the good part is kept, bad lines are counted and quoted, never decoded."""

from __future__ import annotations

import itertools
import subprocess
from pathlib import Path
from typing import Any

import can
import pytest
from click.testing import CliRunner

from zsd_replay.cli import main
from zsd_replay.config import load_config
from zsd_replay.errors import CanError, ConfigError
from zsd_replay.recording import RecordingReader, topics
from zsd_replay.vehicle import CanDecoder
from zsd_replay.vehicle.j1939 import CCVS1_PGN, build_id, encode_ccvs1
from zsd_replay.vehicle.sources import SkippedFrames, read_log

FFMPEG = "/usr/bin/ffmpeg"
CCVS1_ID = build_id(CCVS1_PGN, 0, priority=6)
T0 = 1_700_000_000.0

# What went wrong in the logs of the issue, one line each.
BAD_LINES = {
    "nan timestamp": f"(nan) can0 {CCVS1_ID:08X}#0000200000000000",
    "huge timestamp": f"(1e30) can0 {CCVS1_ID:08X}#0000200000000000",
    "37-bit id": "(1700000000.500000) can0 1FFFFFFFFF#0000200000000000",
    "12-byte classic frame": f"(1700000000.600000) can0 {CCVS1_ID:08X}#000020000000000000000000",
    "garbage": "this is not a candump line",
}


def _import(video: Path, log: Path, out: Path, *extra: str) -> Any:
    """``zsd-replay import VIDEO --can LOG -o OUT [EXTRA...]``, in process."""
    return CliRunner().invoke(
        main, ["import", str(video), "--can", str(log), "-o", str(out), *extra]
    )


def _candump(path: Path, good: int, bad: list[str], *, every: int = 40) -> None:
    lines = []
    for k in range(good):
        data = encode_ccvs1(10.0).hex().upper()
        lines.append(f"({T0 + k * 0.01:.6f}) can0 {CCVS1_ID:08X}#{data}")
        if k % every == every - 1 and bad:
            lines.append(bad.pop(0))
    lines.extend(bad)
    path.write_text("\n".join(lines) + "\n")


def test_malformed_candump_lines_are_skipped_counted_and_quoted(tmp_path: Path) -> None:
    path = tmp_path / "bad.log"
    _candump(path, 200, list(BAD_LINES.values()))
    skipped = SkippedFrames()
    frames = list(read_log(path, skipped=skipped))
    assert len(frames) == 200
    assert skipped.count == len(BAD_LINES)
    assert len(skipped.examples) == 3
    assert "line 41: '(nan)" in skipped.examples[0] and "not finite" in skipped.examples[0]
    assert "out of range" in skipped.examples[1]
    assert "more than 29 bits" in skipped.examples[2]
    assert "5 malformed lines or frames skipped" in skipped.summary()


@pytest.mark.parametrize("name", sorted(BAD_LINES))
def test_each_bad_line_is_one_can_error_when_strict(tmp_path: Path, name: str) -> None:
    path = tmp_path / "bad.log"
    _candump(path, 50, [BAD_LINES[name]], every=20)
    with pytest.raises(CanError, match=r"line 21") as info:
        list(read_log(path))
    assert "\n" not in str(info.value)


def test_a_malformed_asc_line_keeps_the_header_and_every_other_frame(tmp_path: Path) -> None:
    path = tmp_path / "log.asc"
    with can.Logger(str(path)) as log:
        for k in range(30):
            log.on_message_received(
                can.Message(
                    timestamp=T0 + k * 0.01, arbitration_id=CCVS1_ID, data=encode_ccvs1(5.0)
                )
            )
    lines = path.read_text().splitlines()
    first_frame = next(i for i, line in enumerate(lines) if "Rx" in line)
    lines.insert(first_frame + 10, "   0.100000 1  18FEF100x       Rx   d 8 ZZ 00 00")
    lines.insert(first_frame + 5, "   0.050000 1  18FEF100x       Rx   d 8 00 00 00 00 00 00 00")
    path.write_text("\n".join(lines) + "\n")
    skipped = SkippedFrames()
    frames = list(read_log(path, skipped=skipped))
    assert len(frames) == 30 and skipped.count == 2
    # The restarted reader still knows the header: times are relative to the same start.
    spacing = [round(b.timestamp - a.timestamp, 6) for a, b in itertools.pairwise(frames)]
    assert set(spacing) == {0.01}


@pytest.mark.parametrize("suffix", [".asc", ".log", ".trc", ".csv"])
def test_an_empty_text_log_has_no_frame_and_no_malformed_line(tmp_path: Path, suffix: str) -> None:
    # An empty TRC was "1 malformed lines ...: line 0: ''", an empty .log or .asc nothing.
    path = tmp_path / f"empty{suffix}"
    path.write_text("")
    skipped = SkippedFrames()
    assert list(read_log(path, skipped=skipped)) == []
    assert (skipped.count, skipped.examples, skipped.rest_unreadable) == (0, [], "")
    assert list(read_log(path)) == []  # and no CanError when strict


def test_a_blank_line_after_a_trc_header_is_no_malformed_line(tmp_path: Path) -> None:
    path = tmp_path / "bus.trc"
    with can.Logger(str(path)) as log:
        for k in range(5):
            log.on_message_received(
                can.Message(timestamp=T0 + k * 0.01, arbitration_id=CCVS1_ID, data=bytes(8))
            )
    lines = path.read_text().splitlines()
    first = next(i for i, line in enumerate(lines) if not line.startswith(";"))
    path.write_text("\n".join([*lines[:first], "", *lines[first:], "", ""]) + "\n")
    skipped = SkippedFrames()
    assert len(list(read_log(path, skipped=skipped))) == 5
    assert skipped.count == 0, skipped.summary()
    assert len(list(read_log(path))) == 5
    # A line that is not a frame is still one.
    path.write_text("\n".join([*lines[:first], "garbage", *lines[first:]]) + "\n")
    skipped = SkippedFrames()
    assert len(list(read_log(path, skipped=skipped))) == 5 and skipped.count == 1


@pytest.mark.parametrize("suffix", [".asc", ".log", ".trc", ".csv"])
def test_import_of_an_empty_text_log_only_says_it_has_no_frame(
    tmp_path: Path, video: Path, suffix: str
) -> None:
    log = tmp_path / f"empty{suffix}"
    log.write_text("")
    for strict in ([], ["--strict"]):
        result = _import(video, log, tmp_path / "o.mcap", *strict)
        assert result.exit_code == 0, result.output
        [warning] = result.stderr.splitlines()
        assert "not one CAN frame could be read" in warning, result.stderr


def test_an_impossible_frame_is_never_decoded_into_a_speed() -> None:
    decoder = CanDecoder()
    good = can.Message(arbitration_id=CCVS1_ID, data=encode_ccvs1(25.0))
    assert decoder.decode(good)
    long_classic = can.Message(arbitration_id=CCVS1_ID, data=encode_ccvs1(25.0) + bytes(4))
    wide_id = can.Message(arbitration_id=CCVS1_ID | (1 << 33), data=encode_ccvs1(25.0))
    nan_time = can.Message(timestamp=float("nan"), arbitration_id=CCVS1_ID, data=bytes(8))
    for msg in (long_classic, wide_id, nan_time):
        assert decoder.decode(msg) == ()


def test_a_frame_after_2261_is_skipped_not_a_traceback(tmp_path: Path, video: Path) -> None:
    # 9.3e9 s is past what the messages' int64 nanoseconds hold (9.22e9 s): import
    # stopped with protobuf's "ValueError: Value out of range" and a traceback.
    log = tmp_path / "late.log"
    _candump(log, 30, [f"(9300000000.000000) can0 {CCVS1_ID:08X}#{encode_ccvs1(5.0).hex()}"])
    out = tmp_path / "out.mcap"
    result = _import(video, log, out)
    assert result.exit_code == 0, result.output
    assert "30 CAN frames" in result.stdout
    assert "1 malformed lines or frames skipped; first: line 31" in result.stderr
    assert "out of range" in result.stderr
    strict = _import(video, log, out, "--strict")
    assert strict.exit_code == 1 and strict.output.count("\n") == 1, strict.output
    assert strict.output.startswith("zsd-replay: error:") and "line 31" in strict.output


def test_a_torn_j1939_line_is_kept_raw_counted_and_never_a_speed(
    tmp_path: Path, video: Path
) -> None:
    log = tmp_path / "torn.log"
    # The last line of a candump cut mid-write: a CCVS1 of 6 bytes, bytes 2-3 reading 4.5 km/h.
    _candump(log, 30, [f"(1700000001.000000) can0 {CCVS1_ID:08X}#FF8004FFFFFF"])
    out = tmp_path / "out.mcap"
    result = _import(video, log, out)
    assert result.exit_code == 0, result.output
    assert "31 CAN frames, 31 vehicle messages" in result.stdout
    assert "1 malformed lines or frames skipped; first: frame 31:" in result.stderr
    assert "J1939 CCVS1 frame 0x18fef100 has 6 data bytes, not 8: recorded raw" in result.stderr
    reader = RecordingReader(out.open("rb"))
    raw = [m.message for m in reader.messages([topics.CAN_RAW])]
    assert len(raw) == 31 and bytes(raw[-1].data) == bytes.fromhex("FF8004FFFFFF")
    speeds = [m.message for m in reader.messages([topics.VEHICLE_SPEED])]
    assert {s.speed_kmh for s in speeds[:-1]} == {10.0} and all(s.valid for s in speeds[:-1])
    assert not speeds[-1].valid  # "not available", a doubt the gate passes at: never 4.5 km/h
    strict = _import(video, log, out, "--strict")
    assert strict.exit_code == 1 and strict.output.count("\n") == 1, strict.output
    assert "frame 31" in strict.output and "has 6 data bytes, not 8" in strict.output


@pytest.fixture(scope="module")
def video(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("import") / "clip.mp4"
    subprocess.run(
        [FFMPEG, "-loglevel", "error", "-y", "-f", "lavfi", "-i", "testsrc2=size=160x120:rate=10",
         "-frames:v", "20", "-c:v", "mpeg4", str(path)],
        check=True,
    )  # fmt: skip
    return path


def test_import_keeps_the_good_frames_and_warns_unless_strict(tmp_path: Path, video: Path) -> None:
    log = tmp_path / "bad.log"
    _candump(log, 200, list(BAD_LINES.values()))
    out = tmp_path / "out.mcap"
    result = _import(video, log, out)
    assert result.exit_code == 0, result.output
    assert "200 CAN frames" in result.stdout
    assert "warning" in result.stderr and "5 malformed lines or frames skipped" in result.stderr
    counts = {t.topic: t.message_count for t in RecordingReader(out.open("rb")).summary().topics}
    assert counts[topics.CAN_RAW] == 200 and counts[topics.VEHICLE_SPEED] == 200
    strict_out = tmp_path / "strict.mcap"
    strict = _import(video, log, strict_out, "--strict")
    assert strict.exit_code == 1
    assert strict.output.count("\n") == 1 and "line 41" in strict.output
    assert not strict_out.exists()


def test_a_config_that_is_not_utf8_is_one_config_error(tmp_path: Path) -> None:
    path = tmp_path / "latin1.toml"
    path.write_bytes("[detector]\n# réglage\n".encode("latin-1"))
    with pytest.raises(ConfigError, match="not UTF-8") as info:
        load_config(path)
    assert "\n" not in str(info.value)
    result = CliRunner().invoke(main, ["detect", "x.mp4", "--config", str(path)])
    assert result.exit_code == 1
    assert result.output.startswith("zsd-replay: error:") and "not UTF-8" in result.output


def test_a_log_spanning_more_than_a_recording_can_hold_skips_the_frames_beyond(
    tmp_path: Path, video: Path
) -> None:
    # Frames at -5e9 s and +5e9 s: each within what a message holds, 1e10 s apart, past the
    # int64 nanoseconds of a recording's readers; it imported, and `info` raised (review)
    log = tmp_path / "span.csv"
    with can.CSVWriter(str(log)) as writer:
        for t in (-5e9, -5e9 + 0.05, 5e9):
            writer.on_message_received(
                can.Message(timestamp=t, arbitration_id=CCVS1_ID, data=encode_ccvs1(5.0))
            )
    out = tmp_path / "out.mcap"
    result = _import(video, log, out)
    assert result.exit_code == 0, result.output
    assert "2 CAN frames" in result.stdout
    assert "more than 292 years after the log's earliest frame" in result.stderr
    info = CliRunner().invoke(main, ["info", str(out)])
    assert info.exit_code == 0, info.output
