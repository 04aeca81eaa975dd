"""Truncation and bit flips at seeded offsets of every record kind: nothing damaged passes as good.

The truth comes from the untouched file, read by the MCAP project's own reader; ``recover``
of the damaged copy must never say "nothing lost" unless its output holds exactly what the
original held, and must never write a message, metadata record or attachment that differs
from one of the original's.
"""

from __future__ import annotations

import io
import random
import struct
from collections import Counter
from dataclasses import dataclass

import pytest
from click.testing import CliRunner
from mcap.reader import make_reader

from zsd_replay.cli import main
from zsd_replay.errors import RecordingError
from zsd_replay.recording import RecordingReader, recover
from zsd_replay.recording.recover import RECOVERED_NAME, RecoverOutcome

_OPCODES = {
    0x01: "HEADER", 0x02: "FOOTER", 0x03: "SCHEMA", 0x04: "CHANNEL", 0x05: "MESSAGE",
    0x06: "CHUNK", 0x07: "MESSAGE_INDEX", 0x08: "CHUNK_INDEX", 0x09: "ATTACHMENT",
    0x0A: "ATTACHMENT_INDEX", 0x0B: "STATISTICS", 0x0C: "METADATA", 0x0D: "METADATA_INDEX",
    0x0E: "SUMMARY_OFFSET", 0x0F: "DATA_END",
}  # fmt: skip
_SUMMARY_KINDS = {"SCHEMA", "CHANNEL", "CHUNK_INDEX", "ATTACHMENT_INDEX", "STATISTICS",
                  "METADATA_INDEX", "SUMMARY_OFFSET"}  # fmt: skip


@dataclass(frozen=True)
class Content:
    """What a recording holds, as bytes, independent of how it is laid out."""

    messages: Counter[tuple[str, int, bytes]]
    metadata: tuple[tuple[str, tuple[tuple[str, str], ...]], ...]
    attachments: tuple[tuple[str, bytes], ...]


def content(data: bytes) -> Content:
    """Read ``data`` with the ``mcap`` package's reader (not ours)."""
    reader = make_reader(io.BytesIO(data))
    messages: Counter[tuple[str, int, bytes]] = Counter(
        (channel.topic, message.log_time, bytes(message.data))
        for _, channel, message in reader.iter_messages(log_time_order=False)
    )
    metadata = tuple((m.name, tuple(sorted(m.metadata.items()))) for m in reader.iter_metadata())
    attachments = tuple((a.name, bytes(a.data)) for a in reader.iter_attachments())
    return Content(messages, metadata, attachments)


def records(data: bytes) -> list[tuple[str, int, int]]:
    """(kind, offset, length) of every top-level record; the summary's records are tagged."""
    out = []
    pos = 8
    after_data_end = False
    while pos + 9 <= len(data) - 8:
        opcode, length = struct.unpack_from("<BQ", data, pos)
        kind = _OPCODES.get(opcode, "UNKNOWN")
        if after_data_end and kind in _SUMMARY_KINDS:
            kind = "SUMMARY"
        out.append((kind, pos, 9 + length))
        after_data_end = after_data_end or kind == "DATA_END"
        pos += 9 + length
    return out


KINDS = ["HEADER", "METADATA", "ATTACHMENT", "CHUNK", "MESSAGE_INDEX", "DATA_END", "SUMMARY",
         "FOOTER"]  # fmt: skip


def _recover(data: bytes) -> tuple[RecoverOutcome, Content | None, RecordingReader | None]:
    dst = io.BytesIO()
    try:
        report = recover(io.BytesIO(data), dst)
    except RecordingError:
        return RecoverOutcome.NOTHING_READ, None, None
    if report.outcome is RecoverOutcome.NOTHING_READ:
        return report.outcome, None, None
    fixed = dst.getvalue()
    assert RecordingReader(io.BytesIO(fixed)).report.complete
    return report.outcome, content(fixed), RecordingReader(io.BytesIO(data), scan=True)


def _assert_honest(original: Content, outcome: RecoverOutcome, got: Content | None) -> None:
    if got is None:
        assert outcome is RecoverOutcome.NOTHING_READ
        return
    # Nothing in the output that the original did not hold, byte for byte.
    assert not got.messages - original.messages
    # but the record saying what was lost, which a file rewritten after a loss carries
    told = {m for m in got.metadata if m[0] == RECOVERED_NAME}
    assert set(got.metadata) - told <= set(original.metadata)
    assert bool(told) is (outcome is not RecoverOutcome.NOTHING_LOST)
    assert set(got.attachments) <= set(original.attachments)
    if outcome is RecoverOutcome.NOTHING_LOST:
        assert got == original


def _cases(data: bytes, kind: str, n: int, seed: int) -> list[tuple[int, int]]:
    rng = random.Random(f"{seed}-{kind}")
    spans = [(offset, length) for k, offset, length in records(data) if k == kind]
    assert spans, kind
    out = []
    for _ in range(n):
        offset, length = rng.choice(spans)
        out.append((offset + rng.randrange(length), rng.randrange(8)))
    return out


@pytest.mark.parametrize("kind", KINDS)
def test_a_flipped_bit_in_any_record_kind_is_never_passed_off_as_good(
    small_chunks_file, kind: str
) -> None:
    data, _ = small_chunks_file
    original = content(data)
    for at, bit in _cases(data, kind, 12, seed=16):
        broken = bytearray(data)
        broken[at] ^= 1 << bit
        outcome, got, _ = _recover(bytes(broken))
        _assert_honest(original, outcome, got)
        if kind in ("SUMMARY", "FOOTER"):
            # The summary is rebuilt from the data: damage there loses nothing.
            assert outcome is RecoverOutcome.NOTHING_LOST, (kind, at, bit)
        elif kind in ("METADATA", "ATTACHMENT", "CHUNK", "DATA_END"):
            assert outcome is not RecoverOutcome.NOTHING_LOST, (kind, at, bit)


@pytest.mark.parametrize("kind", KINDS)
def test_truncation_inside_any_record_kind_reports_the_loss(small_chunks_file, kind: str) -> None:
    data, _ = small_chunks_file
    original = content(data)
    data_end = next(o + n for k, o, n in records(data) if k == "DATA_END")
    for at, _ in _cases(data, kind, 6, seed=61):
        outcome, got, _ = _recover(data[:at])
        _assert_honest(original, outcome, got)
        if at < data_end:  # a whole DataEnd is the proof that the writer finished
            assert outcome is not RecoverOutcome.NOTHING_LOST, (kind, at)
        else:
            assert outcome is RecoverOutcome.NOTHING_LOST, (kind, at)


def test_a_flipped_attachment_byte_is_kept_out_and_reported(small_chunks_file, tmp_path) -> None:
    data, _ = small_chunks_file
    _, offset, length = next(r for r in records(data) if r[0] == "ATTACHMENT")
    broken = bytearray(data)
    broken[offset + length - 10] ^= 0x20  # inside the attached config's text
    reader = RecordingReader(io.BytesIO(bytes(broken)))
    assert reader.report.complete  # the summary is whole: only the attachment's CRC tells
    assert reader.damaged_attachments() == ("config.toml",)
    with pytest.raises(RecordingError, match="CRC mismatch"):
        reader.config_text()
    dst = io.BytesIO()
    report = recover(io.BytesIO(bytes(broken)), dst)
    assert report.outcome is RecoverOutcome.SOME_LOST
    assert report.read.lost_by_kind() == {"ATTACHMENT": 1}
    assert report.attachments_written == 0
    assert RecordingReader(io.BytesIO(dst.getvalue())).config_text() is None
    path = tmp_path / "flipped.mcap"
    path.write_bytes(bytes(broken))
    info = CliRunner().invoke(main, ["info", str(path)])
    assert "problem: attachment 'config.toml' is damaged (CRC mismatch)" in info.output


def test_a_flipped_metadata_byte_is_reported_not_dropped_in_silence(small_chunks_file) -> None:
    data, _ = small_chunks_file
    _, offset, length = next(r for r in records(data) if r[0] == "METADATA")
    broken = bytearray(data)
    broken[offset + length - 3] ^= 0x01  # inside a value
    report = recover(io.BytesIO(bytes(broken)), io.BytesIO())
    assert report.outcome is RecoverOutcome.SOME_LOST
    assert report.read.lost_by_kind() == {"METADATA": 1}
    assert any("crc32 does not match" in p for p in report.read.problems)


def test_recover_of_an_intact_file_reports_nothing_lost(small_chunks_file) -> None:
    data, items = small_chunks_file
    report = recover(io.BytesIO(data), io.BytesIO())
    assert report.outcome is RecoverOutcome.NOTHING_LOST
    assert report.read.bytes_unread == 0 and report.read.lost == ()
    assert report.read.data_crc_ok is True
    assert report.messages_written == len(items)


def test_a_damaged_chunk_length_loses_only_that_chunk(small_chunks_file) -> None:
    data, items = small_chunks_file
    chunks = [(o, n) for k, o, n in records(data) if k == "CHUNK"]
    offset, _ = chunks[len(chunks) // 2]
    broken = bytearray(data)
    broken[offset + 1] ^= 0x40  # the chunk's length field: every record after is out of step
    report = recover(io.BytesIO(bytes(broken)), io.BytesIO())
    assert report.outcome is RecoverOutcome.SOME_LOST
    assert report.read.chunks_read == len(chunks) - 1
    assert set(report.read.lost_by_kind()) <= {"CHUNK", "BYTES"}
    assert 0 < len(items) - report.messages_written < len(items) // 4


def test_garbage_after_the_last_chunk_is_counted_once(small_chunks_file) -> None:
    data, _ = small_chunks_file
    data_end = next(o for k, o, _ in records(data) if k == "DATA_END")
    garbage = b"\x42" * 100  # not an opcode: no record starts here
    report = recover(io.BytesIO(data[:data_end] + garbage), io.BytesIO())
    assert report.outcome is RecoverOutcome.SOME_LOST
    assert report.read.bytes_unread == len(garbage)
    assert report.read.lost_by_kind() == {"BYTES": 1}


def test_a_chunk_whose_header_times_are_damaged_is_read_in_log_time_order() -> None:
    from pathlib import Path

    data = (Path(__file__).resolve().parents[2] / "recordings" / "stop_and_go.mcap").read_bytes()
    summary = make_reader(io.BytesIO(data)).get_summary()
    assert summary is not None and len(summary.chunk_indexes) >= 2
    first = summary.chunk_indexes[0]
    # CHUNK: opcode, record length, then message_start_time: outside the chunk's CRC.
    start_at = first.chunk_start_offset + 9
    damaged = bytearray(data)
    struct.pack_into("<Q", damaged, start_at, first.message_end_time + 10**9)
    whole = [(m.topic, m.log_time) for m in RecordingReader(io.BytesIO(data)).messages()]
    reader = RecordingReader(io.BytesIO(bytes(damaged)), scan=True)
    got = [(m.topic, m.log_time) for m in reader.messages()]
    # Filed under its damaged start, the first chunk came after the second: out of order.
    assert got == whole
    assert any("header's log-time span" in n for n in reader.report.notes)
