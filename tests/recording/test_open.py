"""Opening recordings by path: one error line that names the path, a reader that closes."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from zsd_replay.errors import RecordingError, ZsdError
from zsd_replay.recording import (
    RecordingReader,
    camera_message_count,
    open_binary,
    open_recording,
    recover_file,
    topics,
)
from zsd_replay.recording.recover import RecoverOutcome

SAMPLE = Path(__file__).resolve().parents[2] / "recordings" / "static_osd.mcap"


def test_open_recording_reads_a_recording_and_counts_its_frames() -> None:
    with open_recording(SAMPLE) as reader:
        assert isinstance(reader, RecordingReader)
        [camera] = [t for t in reader.summary().topics if t.topic == topics.CAMERA_IMAGE]
        assert camera_message_count(reader) == camera.message_count > 0
        assert camera_message_count(reader, topics.CAMERA_IMAGE) == camera.message_count
        assert camera_message_count(reader, "/no/such/topic") is None


@pytest.mark.parametrize(
    ("make", "needle"),
    [
        (lambda d: d / "missing.mcap", "no such file"),
        (lambda d: d, "is a directory"),
    ],
    ids=["missing", "directory"],
)
def test_a_path_that_cannot_be_opened_is_one_zsd_error(tmp_path: Path, make, needle) -> None:
    path = make(tmp_path)
    with pytest.raises(ZsdError) as info, open_recording(path):
        pass
    assert not isinstance(info.value, RecordingError)
    assert str(info.value) == f"{path}: {needle}"


@pytest.mark.parametrize("content", [b"", b"GIF89a" + bytes(100)], ids=["empty", "not-mcap"])
def test_a_file_that_is_not_a_recording_names_the_path(tmp_path: Path, content: bytes) -> None:
    path = tmp_path / "bad.mcap"
    path.write_bytes(content)
    with (
        pytest.raises(RecordingError, match="^" + re.escape(f"{path}: ")) as info,
        open_recording(path),
    ):
        pass
    assert "\n" not in str(info.value)


def test_an_error_while_reading_names_the_path_and_the_file_is_closed() -> None:
    with pytest.raises(RecordingError) as info, open_recording(SAMPLE) as reader:
        stream = reader._stream
        raise RecordingError("chunk 3: bad CRC")
    assert str(info.value) == f"{SAMPLE}: chunk 3: bad CRC"
    assert stream.closed


def test_an_error_that_names_the_path_already_is_not_named_twice() -> None:
    with pytest.raises(RecordingError) as info, open_recording(SAMPLE):
        raise RecordingError(f"{SAMPLE}: the recording is damaged")
    assert str(info.value) == f"{SAMPLE}: the recording is damaged"


def test_other_errors_pass_unchanged(tmp_path: Path) -> None:
    with pytest.raises(ZsdError, match=r"^--start 'x'$"), open_recording(SAMPLE):
        raise ZsdError("--start 'x'")


def test_open_binary_for_writing_into_a_missing_folder_is_one_error(tmp_path: Path) -> None:
    target = tmp_path / "no" / "out.mcap"
    with pytest.raises(ZsdError, match=r"no such file$"):
        open_binary(target, "wb")
    with open_binary(tmp_path / "out.bin", "wb") as f:
        f.write(b"ok")
    assert (tmp_path / "out.bin").read_bytes() == b"ok"


def test_recover_file_copies_a_whole_recording(tmp_path: Path) -> None:
    out = tmp_path / "fixed.mcap"
    report = recover_file(SAMPLE, out)
    assert report.outcome is RecoverOutcome.NOTHING_LOST
    with open_recording(out) as reader:
        assert reader.report.complete
        assert sum(t.message_count for t in reader.summary().topics) == report.messages_written


def test_recover_file_refuses_to_overwrite_its_input(tmp_path: Path) -> None:
    copy = tmp_path / "rec.mcap"
    copy.write_bytes(SAMPLE.read_bytes())
    with pytest.raises(RecordingError, match="must not be the damaged file itself"):
        recover_file(copy, tmp_path / "." / "rec.mcap")
    assert copy.read_bytes() == SAMPLE.read_bytes()


@pytest.mark.parametrize(
    ("content", "outcome"),
    [(b"GIF89a" + bytes(100), None), (SAMPLE.read_bytes()[:200], RecoverOutcome.NOTHING_READ)],
    ids=["not-mcap", "header-only"],
)
def test_recover_file_leaves_no_output_when_nothing_was_read(
    tmp_path: Path, content: bytes, outcome: RecoverOutcome | None
) -> None:
    broken = tmp_path / "broken.mcap"
    broken.write_bytes(content)
    out = tmp_path / "fixed.mcap"
    if outcome is None:
        with pytest.raises(RecordingError, match="^" + re.escape(f"{broken}: ")):
            recover_file(broken, out)
    else:
        assert recover_file(broken, out).outcome is outcome
    assert not out.exists()
