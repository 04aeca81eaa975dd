from __future__ import annotations

import io

import pytest
from mcap.reader import make_reader

from tests.recording.conftest import Written
from zsd_replay.errors import RecordingError
from zsd_replay.recording import RecordingReader
from zsd_replay.recording.reader import MAGIC


def _chunks(data: bytes) -> list[tuple[int, int, int]]:
    """(start offset, end offset, last log time) per chunk, from mcap's own reader."""
    summary = make_reader(io.BytesIO(data)).get_summary()
    assert summary is not None
    return [
        (c.chunk_start_offset, c.chunk_start_offset + c.chunk_length, c.message_end_time)
        for c in summary.chunk_indexes
    ]


CUTS = ["mid_first_chunk", "mid_chunk_30", "mid_chunk_60", "after_chunk", "mid_last_chunk",
        "in_summary", "before_footer"]  # fmt: skip


def _cut_at(kind: str, data: bytes) -> tuple[int, bool]:
    """A truncation point and whether a chunk record is torn there."""
    chunks = _chunks(data)
    if kind == "mid_first_chunk":
        start, end, _ = chunks[0]
        return (start + end) // 2, True
    if kind.startswith("mid_chunk_"):
        start, end, _ = chunks[len(chunks) * int(kind.rsplit("_", 1)[1]) // 100]
        return start + 20, True
    if kind == "after_chunk":
        return chunks[len(chunks) // 2][1], False
    if kind == "mid_last_chunk":
        start, end, _ = chunks[-1]
        return end - 3, True
    if kind == "in_summary":
        assert len(data) - 200 > chunks[-1][1]
        return len(data) - 200, False
    return len(data) - 10, False


@pytest.fixture(params=CUTS)
def torn(request: pytest.FixtureRequest, small_chunks_file: tuple[bytes, list[Written]]):
    data, items = small_chunks_file
    cut, chunk_torn = _cut_at(request.param, data)
    whole_end = max((e_t for _, end, e_t in _chunks(data) if end <= cut), default=-1)
    expected = [w for w in items if w.log_time <= whole_end]
    closed = request.param in ("in_summary", "before_footer")  # cut after DataEnd
    return data[:cut], expected, chunk_torn, closed


def test_torn_file_reads_every_whole_chunk_and_reports_the_loss(torn) -> None:
    data, expected, chunk_torn, closed = torn
    reader = RecordingReader(io.BytesIO(data))
    report = reader.report
    got = list(reader.messages())
    assert [(m.topic, m.log_time) for m in got] == [(w.topic, w.log_time) for w in expected]
    assert [m.message for m in got] == [w.message for w in expected]
    assert not report.complete
    assert report.messages_recovered == len(expected)
    assert report.chunks_lost == (1 if chunk_torn else 0)
    # A writer that did not reach DataEnd lost its unwritten chunk, whatever the cut.
    assert report.data_lost == (not closed)
    assert (report.lost_by_kind() == {"CHUNK": 1}) == chunk_torn
    assert report.bytes_unread > 0 or not chunk_torn
    assert reader.metadata() is not None  # written before the first chunk
    assert reader.summary().message_count == len(expected)


def test_a_corrupt_chunk_in_the_middle_is_skipped_by_a_scan(small_chunks_file) -> None:
    data, items = small_chunks_file
    chunks = _chunks(data)
    _, end, _ = chunks[len(chunks) // 2]
    broken = bytearray(data)
    broken[end - 5] ^= 0xFF  # inside the compressed data
    with pytest.raises(RecordingError, match="corrupt"):
        list(RecordingReader(io.BytesIO(bytes(broken))).messages())
    reader = RecordingReader(io.BytesIO(bytes(broken)), scan=True)
    assert reader.report.chunks_lost == 1
    assert reader.report.data_lost
    got = list(reader.messages())
    assert 0 < len(got) < len(items)
    assert {m.log_time for m in got} < {w.log_time for w in items}


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (b"", "empty file"),
        (b"hello, this is not a recording", "not an MCAP file"),
        (MAGIC[:5], "truncated MCAP file"),
        (MAGIC, "no header record"),
        (MAGIC + b"\x01\x40\x00\x00\x00\x00\x00\x00\x00abc", "header record is torn"),
        (b"\x89PNG\r\n\x1a\n" + bytes(100), "not an MCAP file"),
    ],
    ids=["empty", "text", "short_magic", "magic_only", "torn_header", "png"],
)
def test_bad_input_raises_recording_error(data: bytes, message: str) -> None:
    with pytest.raises(RecordingError, match=message):
        RecordingReader(io.BytesIO(data))
