"""Read a recording in log-time order, also one whose writer died before the summary."""

from __future__ import annotations

import heapq
import io
import struct
import zlib
from array import array
from collections.abc import Callable, Collection, Iterator, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, BinaryIO

import lz4.frame  # type: ignore[import-untyped]
import numpy as np
import numpy.typing as npt
import zstandard
from google.protobuf.message import DecodeError
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import (
    AttachmentIndex,
    Channel,
    ChunkIndex,
    Header,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
)
from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap_protobuf.decoder import DecoderFactory

from zsd_replay.errors import RecordingError
from zsd_replay.recording.damage import (
    LostRecord,
    attachment_crc_ok,
    find_chunk,
    metadata_crc_ok,
    torn_chunk,
)
from zsd_replay.recording.messages import MESSAGE_CLASSES, CompressedImage, ProtoMessage
from zsd_replay.recording.metadata import CONFIG_ATTACHMENT, METADATA_NAME, RecordingMetadata

__all__ = [
    "MAGIC",
    "AttachmentInfo",
    "ChannelInfo",
    "RawMessage",
    "ReadReport",
    "RecordedMessage",
    "RecordingReader",
    "RecordingSummary",
    "TopicInfo",
    "camera_topics",
    "read_messages",
]

MAGIC = b"\x89MCAP0\r\n"
"""The eight bytes that open and close every MCAP file."""

_RECORD = struct.Struct("<BQ")
_MESSAGE = struct.Struct("<HIQQ")
_CHUNK_HEAD = struct.Struct("<QQQI")
_FOOTER_SIZE = 9 + 20  # opcode, length, summary_start, summary_offset_start, crc
_CAMERA_SCHEMA = CompressedImage.DESCRIPTOR.full_name


@dataclass(frozen=True, slots=True)
class RecordedMessage:
    """One decoded message of a recording."""

    topic: str
    schema_name: str
    log_time: int
    publish_time: int
    message: Any


@dataclass(frozen=True, slots=True)
class RawMessage:
    """One undecoded message of a recording, as stored."""

    channel_id: int
    topic: str
    schema_name: str
    log_time: int
    publish_time: int
    sequence: int
    data: bytes


@dataclass(frozen=True, slots=True)
class ChannelInfo:
    """A channel with its schema, enough to copy it into another file."""

    id: int
    topic: str
    message_encoding: str
    metadata: Mapping[str, str]
    schema_id: int
    schema_name: str
    schema_encoding: str
    schema_data: bytes


@dataclass(frozen=True, slots=True)
class TopicInfo:
    """A topic, its schema and how many messages it holds."""

    topic: str
    schema_name: str
    message_encoding: str
    message_count: int


@dataclass(frozen=True, slots=True)
class RecordingSummary:
    """What a recording holds: topics with counts, and the span of log times."""

    topics: tuple[TopicInfo, ...]
    message_count: int
    start_time: int | None
    end_time: int | None
    chunk_count: int
    profile: str
    library: str


@dataclass(frozen=True, slots=True)
class AttachmentInfo:
    """An attachment's name, type, times and size."""

    name: str
    media_type: str
    log_time: int
    create_time: int
    size: int


@dataclass(frozen=True, slots=True)
class ReadReport:
    """How a recording was read and what of it could not be."""

    complete: bool
    """Read through a valid footer and summary; nothing to recover."""
    data_section_closed: bool
    """The writer wrote the end of the data section (it called ``finish()``)."""
    bytes_total: int
    bytes_unread: int
    """Bytes after the last whole record (a torn tail)."""
    chunks_read: int
    chunks_lost: int
    """Chunks torn or failing decompression or CRC."""
    messages_recovered: int
    messages_orphaned: int
    """Messages whose channel definition was lost with a chunk."""
    torn_record: str
    """Name of the record type cut off at the tail (``"CHUNK"``...), ``""`` if none."""
    problems: tuple[str, ...]
    lost: tuple[LostRecord, ...] = ()
    """Every record left out because it is torn, fails its checksum or does not parse."""
    notes: tuple[str, ...] = ()
    """What was kept but could not be verified, and indexes that were rebuilt."""
    data_crc_ok: bool | None = None
    """The data section's CRC (``DataEnd``) matched, did not, or was absent (``None``)."""

    @property
    def data_lost(self) -> bool:
        """Whether recorded data was lost, not only indexes and summary that can be rebuilt.

        A writer that did not finish lost what it had not yet written, which no reader can
        count, so an unclosed data section counts as a loss too.
        """
        return (
            not self.data_section_closed
            or self.chunks_lost > 0
            or self.messages_orphaned > 0
            or self.data_crc_ok is False
            or any(r.kind in _DATA_RECORDS for r in self.lost)
        )

    def lost_by_kind(self) -> dict[str, int]:
        """How many records of each kind were left out."""
        out: dict[str, int] = {}
        for record in self.lost:
            out[record.kind] = out.get(record.kind, 0) + 1
        return out

    @property
    def messages_lost(self) -> tuple[int, bool]:
        """Messages seen lost (lost chunks, orphans) and whether that count is exact."""
        total = self.messages_orphaned
        exact = self.data_section_closed
        for record in self.lost:
            if record.kind == "CHUNK":
                total += record.messages or 0
                exact = exact and record.exact and record.messages is not None
            elif record.kind in ("BYTES", "MESSAGE"):
                exact = False
        return total, exact


_DATA_RECORDS = frozenset(
    {"CHUNK", "MESSAGE", "SCHEMA", "CHANNEL", "ATTACHMENT", "METADATA", "UNKNOWN", "BYTES"}
)
_RESYNC_WINDOW = 4 * 1024 * 1024


@dataclass(frozen=True, slots=True)
class _Ref:
    """Where a chunk (or a loose message) is, its log-time span and its channels if known."""

    offset: int
    length: int
    opcode: int
    start: int
    end: int
    channels: frozenset[int] | None


@dataclass(frozen=True, slots=True)
class _AttachmentRef:
    info: AttachmentInfo
    offset: int
    length: int


class _TornError(Exception):
    """Fewer bytes than a record declares."""


def _body(data: bytes) -> ReadDataStream:
    return ReadDataStream(io.BytesIO(data))


_MAX_CHUNK = 1 << 31  # a chunk's declared size beyond this is damage, not data


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    if size > _MAX_CHUNK:
        raise RecordingError(f"chunk declares {size} uncompressed bytes: not plausible")
    if compression == "zstd":
        out: bytes = zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    elif compression == "lz4":
        out = lz4.frame.decompress(data)
    elif compression == "":
        out = data
    else:
        raise RecordingError(f"chunk compression {compression!r} is not supported")
    if len(out) != size:
        raise RecordingError(f"chunk decompressed to {len(out)} bytes, expected {size}")
    return out


def _chunk_records(body: bytes) -> tuple[bytes, int, int]:
    """Decompress a chunk record body; return (records, start, end); raise on corruption."""
    start, end, size, crc = _CHUNK_HEAD.unpack_from(body, 0)
    (comp_len,) = struct.unpack_from("<I", body, 28)
    try:
        compression = bytes(body[32 : 32 + comp_len]).decode("utf-8")
    except UnicodeDecodeError as err:
        raise RecordingError(f"chunk compression name is not UTF-8: {err}") from err
    pos = 32 + comp_len
    (data_len,) = struct.unpack_from("<Q", body, pos)
    data = body[pos + 8 : pos + 8 + data_len]
    if len(data) != data_len:
        raise RecordingError(f"chunk data is {len(data)} bytes, header says {data_len}")
    try:
        records = _decompress(compression, data, size)
    except (zstandard.ZstdError, RuntimeError) as err:
        raise RecordingError(f"chunk does not decompress ({compression}): {err}") from err
    if crc and zlib.crc32(records) != crc:
        raise RecordingError("chunk CRC mismatch")
    return records, start, end


def _unread(lost: list[LostRecord], tail: int, size: int) -> int:
    """Bytes not read: those skipped to find a chunk again, and a torn tail from ``tail`` on."""
    skipped = sum(r.length for r in lost if r.kind == "BYTES" and r.offset < tail)
    return skipped + (size - tail)


def _index_matches(body: bytes, positions: Mapping[int, tuple[int, int]]) -> bool:
    """Whether a MESSAGE_INDEX record body names only messages its chunk holds."""
    try:
        (channel_id, size) = struct.unpack_from("<HI", body, 0)
        if size % 16 or 6 + size != len(body):
            return False
        for at in range(6, 6 + size, 16):
            log_time, offset = struct.unpack_from("<QQ", body, at)
            if positions.get(offset) != (channel_id, log_time):
                return False
    except struct.error:
        return False
    return True


def _iter_records(data: bytes) -> Iterator[tuple[int, int, int]]:
    """Yield (opcode, body offset, body length) per record; raise ``_TornError`` at a tear."""
    pos = 0
    n = len(data)
    while pos < n:
        if pos + 9 > n:
            raise _TornError
        opcode, length = _RECORD.unpack_from(data, pos)
        if pos + 9 + length > n:
            raise _TornError
        yield opcode, pos + 9, length
        pos += 9 + length


@dataclass(slots=True)
class _SummaryRecords:
    """The records of a summary section, by kind."""

    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    stats: Statistics | None = None
    chunk_indexes: list[ChunkIndex] = field(default_factory=list)
    metadata_indexes: list[MetadataIndex] = field(default_factory=list)
    attachment_indexes: list[AttachmentIndex] = field(default_factory=list)

    @classmethod
    def parse(cls, summary: bytes) -> _SummaryRecords | None:
        """Every record of ``summary``; None when one is torn or does not parse."""
        out = cls()
        try:
            for op, pos, size in _iter_records(summary):
                body = _body(summary[pos : pos + size])
                if op == Opcode.SCHEMA:
                    schema = Schema.read(body)
                    out.schemas[schema.id] = schema
                elif op == Opcode.CHANNEL:
                    channel = Channel.read(body)
                    out.channels[channel.id] = channel
                elif op == Opcode.STATISTICS:
                    out.stats = Statistics.read(body)
                elif op == Opcode.CHUNK_INDEX:
                    out.chunk_indexes.append(ChunkIndex.read(body))
                elif op == Opcode.METADATA_INDEX:
                    out.metadata_indexes.append(MetadataIndex.read(body))
                elif op == Opcode.ATTACHMENT_INDEX:
                    out.attachment_indexes.append(AttachmentIndex.read(body))
        except (_TornError, McapError, struct.error, UnicodeDecodeError):
            return None
        return out


class RecordingReader:
    """Reads a recording from a seekable binary stream; never closes it.

    A file with a valid footer and summary is read through its indexes. Any other MCAP
    file (writer killed, torn tail, corrupt chunk), or any file with ``scan=True``, is read
    record by record: what is whole is read, and ``report`` says what was lost.

    A chunk that fails its CRC behind an intact summary is found only when it is read
    (an error then). ``verify=True`` checks every chunk at open and, finding one, reads the
    file record by record instead: for what shows what is readable (``events``, ``view``,
    ``info``, ``batch``). It costs one decompression of the file.
    """

    def __init__(self, stream: BinaryIO, *, scan: bool = False, verify: bool = False) -> None:
        self._stream = stream
        self._clear()
        self._decoders: dict[int, Callable[[bytes], Any]] = {}
        try:
            self._size = stream.seek(0, io.SEEK_END)
            stream.seek(0)
            head = stream.read(8)
        except (OSError, io.UnsupportedOperation) as err:
            raise RecordingError(f"cannot read the stream (it must be seekable): {err}") from err
        if self._size == 0:
            raise RecordingError("empty file, not an MCAP recording")
        if head != MAGIC[: len(head)]:
            raise RecordingError(f"not an MCAP file: it starts with {head!r}, not {MAGIC!r}")
        if len(head) < len(MAGIC):
            raise RecordingError(f"truncated MCAP file: only {self._size} bytes, no header")
        header_pos = len(MAGIC)
        raw = self._read_at(header_pos, 9)
        opcode, length = _RECORD.unpack(raw) if len(raw) == 9 else (None, 0)
        if opcode != Opcode.HEADER:
            raise RecordingError("truncated or corrupt MCAP file: no header record after magic")
        body = self._read_at(header_pos + 9, length)
        if len(body) != length:
            raise RecordingError("truncated MCAP file: the header record is torn")
        try:
            header = Header.read(_body(body))
        except (McapError, struct.error, UnicodeDecodeError) as err:
            raise RecordingError(f"corrupt MCAP header record: {err}") from err
        self._header = header
        self._data_start = header_pos + 9 + length
        if not scan and self._read_summary() and (not verify or self._chunks_whole()):
            self._report = ReadReport(
                complete=True,
                data_section_closed=True,
                bytes_total=self._size,
                bytes_unread=0,
                chunks_read=len(self._refs),
                chunks_lost=0,
                messages_recovered=sum(self._counts.values()),
                messages_orphaned=0,
                torn_record="",
                problems=(),
            )
        else:
            self._clear()  # what the summary gave, if anything: the scan finds it again
            self._report = self._scan()
        self._refs.sort(key=lambda r: (r.start, r.offset))

    def _clear(self) -> None:
        self._schemas: dict[int, Schema] = {}
        self._channels: dict[int, Channel] = {}
        self._refs: list[_Ref] = []
        self._header_times_wrong: list[int] = []  # chunks whose header's span is not theirs
        self._metadata: list[tuple[str, Mapping[str, str]]] = []
        self._attachments: list[_AttachmentRef] = []
        self._unverified: list[tuple[str, int, int, int]] = []
        self._counts: dict[int, int] = {}
        self._start: int | None = None
        self._end: int | None = None

    def _chunks_whole(self) -> bool:
        """Whether every chunk the summary lists reads and passes its CRC."""
        for ref in self._refs:
            if ref.opcode != Opcode.CHUNK:
                continue
            try:
                _, body = self._read_record(ref.offset, ref.opcode)
                _chunk_records(body)
            except (RecordingError, struct.error, UnicodeDecodeError):
                return False
        return True

    # -- low-level I/O -------------------------------------------------------------------

    def _read_at(self, offset: int, length: int) -> bytes:
        # A damaged length field may ask for exabytes: never ask for more than the file has.
        length = max(0, min(length, self._size - offset))
        try:
            self._stream.seek(offset)
            return self._stream.read(length)
        except (OSError, OverflowError) as err:
            raise RecordingError(f"cannot read {length} bytes at byte {offset}: {err}") from err

    def _read_record(self, offset: int, expected: int | None = None) -> tuple[int, bytes]:
        head = self._read_at(offset, 9)
        if len(head) != 9:
            raise RecordingError(f"record at byte {offset} is torn")
        opcode, length = _RECORD.unpack(head)
        if expected is not None and opcode != expected:
            raise RecordingError(
                f"expected a {Opcode(expected).name} record at byte {offset}, found opcode "
                f"{opcode:#04x}"
            )
        body = self._read_at(offset + 9, length)
        if len(body) != length:
            raise RecordingError(f"record at byte {offset} is torn")
        return opcode, body

    # -- the indexed path ----------------------------------------------------------------

    def _summary_bytes(self) -> tuple[bytes, bool] | None:
        """The summary section behind an intact footer and whether its CRC vouches for it.

        None without one (a torn tail, no summary) or when its CRC does not match.
        """
        if self._size < self._data_start + _FOOTER_SIZE + len(MAGIC):
            return None
        footer_pos = self._size - len(MAGIC) - _FOOTER_SIZE
        tail = self._read_at(footer_pos, _FOOTER_SIZE + len(MAGIC))
        if tail[-8:] != MAGIC:
            return None
        opcode, length = _RECORD.unpack_from(tail, 0)
        if opcode != Opcode.FOOTER or length != 20:
            return None
        summary_start, _, crc = struct.unpack_from("<QQI", tail, 9)
        if summary_start == 0 or not self._data_start <= summary_start <= footer_pos:
            return None
        summary = self._read_at(summary_start, footer_pos - summary_start)
        if crc and zlib.crc32(tail[:25], zlib.crc32(summary)) != crc:
            return None
        return summary, bool(crc)

    def _summary_definitions(self) -> tuple[dict[int, Schema], dict[int, Channel]]:
        """The schemas and channels of a summary whose CRC matches; empty without one."""
        found = self._summary_bytes()
        if found is None or not found[1]:
            return {}, {}  # no summary, or none a checksum vouches for
        records = _SummaryRecords.parse(found[0])
        return (records.schemas, records.channels) if records is not None else ({}, {})

    def _read_summary(self) -> bool:
        """Load schemas, channels, chunk indexes... from the summary; False when unusable."""
        found = self._summary_bytes()
        records = _SummaryRecords.parse(found[0]) if found is not None else None
        if records is None:
            return False
        schemas, channels, stats = records.schemas, records.channels, records.stats
        chunk_indexes = records.chunk_indexes
        metadata_indexes = records.metadata_indexes
        attachment_indexes = records.attachment_indexes
        if stats is None or (stats.message_count > 0 and not chunk_indexes):
            return False  # no statistics, or unchunked messages: read record by record
        try:
            metadata: list[tuple[str, Mapping[str, str]]] = []
            for index in metadata_indexes:
                _, body_bytes = self._read_record(index.offset, Opcode.METADATA)
                record = Metadata.read(_body(body_bytes))
                if metadata_crc_ok(record.name, record.metadata) is False:
                    return False  # the scan reports it
                metadata.append((record.name, MappingProxyType(dict(record.metadata))))
        except (RecordingError, McapError, struct.error, UnicodeDecodeError):
            return False
        self._schemas = schemas
        self._channels = channels
        self._metadata = metadata
        self._attachments = [
            _AttachmentRef(
                AttachmentInfo(a.name, a.media_type, a.log_time, a.create_time, a.data_size),
                a.offset,
                a.length,
            )
            for a in attachment_indexes
        ]
        self._refs = [
            _Ref(
                offset=c.chunk_start_offset,
                length=c.chunk_length,
                opcode=Opcode.CHUNK,
                start=c.message_start_time,
                end=c.message_end_time,
                channels=frozenset(c.message_index_offsets) or None,
            )
            for c in chunk_indexes
        ]
        self._counts = dict(stats.channel_message_counts)
        if stats.message_count > 0:
            self._start = stats.message_start_time
            self._end = stats.message_end_time
        return True

    # -- the record-by-record path -------------------------------------------------------

    def _note_message(self, channel_id: int, log_time: int) -> None:
        self._counts[channel_id] = self._counts.get(channel_id, 0) + 1
        if self._start is None or log_time < self._start:
            self._start = log_time
        if self._end is None or log_time > self._end:
            self._end = log_time

    def _scan_chunk(self, body: bytes, offset: int, length: int) -> dict[int, tuple[int, int]]:
        """Register a chunk's schemas, channels and messages; return its messages' positions.

        The positions map each message's offset in the chunk's records to (channel, log time),
        to check the chunk's message indexes against. Raise on corruption, having added nothing.
        """
        records, start, end = _chunk_records(body)
        channels: set[int] = set()
        # Parse fully before registering anything, so a corrupt chunk adds nothing.
        schemas: list[Schema] = []
        new_channels: list[Channel] = []
        times: list[tuple[int, int]] = []
        positions: dict[int, tuple[int, int]] = {}
        try:
            for op, pos, size in _iter_records(records):
                if op == Opcode.MESSAGE:
                    channel_id, _, log_time, _ = _MESSAGE.unpack_from(records, pos)
                    channels.add(channel_id)
                    times.append((channel_id, log_time))
                    positions[pos - 9] = (channel_id, log_time)
                elif op == Opcode.SCHEMA:
                    schemas.append(Schema.read(_body(records[pos : pos + size])))
                elif op == Opcode.CHANNEL:
                    new_channels.append(Channel.read(_body(records[pos : pos + size])))
        except (_TornError, McapError, struct.error, UnicodeDecodeError) as err:
            raise RecordingError(f"chunk records are corrupt: {err!r}") from err
        for schema in schemas:
            self._schemas[schema.id] = schema
        for channel in new_channels:
            self._channels[channel.id] = channel
        for channel_id, log_time in times:
            self._note_message(channel_id, log_time)
        if times:
            # The messages' own times, not the header's: those are outside the chunk's CRC,
            # and a chunk filed under a damaged start came out of log-time order.
            first = min(lt for _, lt in times)
            last = max(lt for _, lt in times)
            if (first, last) != (start, end):
                self._header_times_wrong.append(offset)
            self._refs.append(_Ref(offset, length, Opcode.CHUNK, first, last, frozenset(channels)))
        return positions

    def _resync(self, after: int) -> int | None:
        """Offset of the next chunk after ``after`` that passes its CRC, or ``None``.

        A damaged length or opcode leaves the records after it out of step; scanning for the
        next whole chunk keeps every chunk past the damage.
        """
        base = after
        while base < self._size:
            window = self._read_at(base, _RESYNC_WINDOW + 64)
            if not window:
                return None
            at = find_chunk(window, base, self._size)
            while at is not None:
                try:
                    _, body = self._read_record(at, Opcode.CHUNK)
                    _chunk_records(body)
                    return at
                except (RecordingError, struct.error, UnicodeDecodeError):
                    skip = at + 1 - base
                    nxt = find_chunk(window[skip:], at + 1, self._size)
                    at = nxt
            base += _RESYNC_WINDOW
        return None

    def _scan(self) -> ReadReport:
        """Walk every record from the header to the end of the data section, checking each.

        A record that is torn, fails its checksum or does not parse is left out and listed in
        ``lost``; a damaged record length is stepped over by finding the next whole chunk.
        """
        problems: list[str] = []
        notes: list[str] = []
        lost: list[LostRecord] = []
        chunks_read = chunks_lost = 0
        data_end = False
        data_crc_ok: bool | None = None
        in_step = True  # False once a resync skipped bytes: the data CRC can no longer match
        crc = zlib.crc32(self._read_at(0, self._data_start))
        positions: dict[int, tuple[int, int]] | None = None
        index_damaged = 0
        unverified_chunks = 0
        pos = self._data_start
        torn = ""
        while pos < self._size:
            head = self._read_at(pos, 9)
            opcode = head[0]
            known = opcode in Opcode._value2member_map_ or opcode >= 0x80
            name = Opcode(opcode).name if opcode in Opcode._value2member_map_ else "UNKNOWN"
            length = _RECORD.unpack(head)[1] if len(head) == 9 else 0
            available = self._size - pos - 9
            if len(head) < 9 or not known or length > available:
                found = self._resync(pos + 1)
                if found is not None:
                    lost.append(
                        LostRecord(
                            "BYTES",
                            pos,
                            found - pos,
                            f"unreadable (opcode {opcode:#04x}, length {length}); the chunk "
                            f"at byte {found} is whole again",
                        )
                    )
                    in_step = False
                    positions = None
                    pos = found
                    continue
                torn = name
                if len(head) < 9:
                    record = LostRecord(name, pos, len(head), "torn record header")
                elif not known:
                    record = LostRecord("BYTES", pos, self._size - pos, f"opcode {opcode:#04x}")
                elif opcode == Opcode.CHUNK:
                    record = torn_chunk(pos, self._read_at(pos + 9, available), length)
                    chunks_lost += 1
                else:
                    record = LostRecord(
                        name, pos, self._size - pos, f"torn: {available} of {length} bytes"
                    )
                lost.append(record)
                problems.append(record.describe())
                break
            body = self._read_at(pos + 9, length)
            if opcode == Opcode.DATA_END:
                data_end = True
                if len(body) != 4:
                    data_crc_ok = False  # a damaged DataEnd vouches for nothing
                elif declared := struct.unpack_from("<I", body, 0)[0]:
                    data_crc_ok = in_step and declared == crc
                break
            crc = zlib.crc32(body, zlib.crc32(head, crc))
            try:
                if opcode == Opcode.CHUNK:
                    try:
                        positions = self._scan_chunk(body, pos, 9 + length)
                        chunks_read += 1
                        if struct.unpack_from("<I", body, 24)[0] == 0:
                            unverified_chunks += 1
                    except (RecordingError, struct.error, UnicodeDecodeError) as err:
                        positions = None
                        chunks_lost += 1
                        damaged = torn_chunk(pos, body, length)
                        # Its header's times and count are unverified: said, never trusted.
                        record = LostRecord(
                            "CHUNK", pos, 9 + length, str(err), damaged.messages,
                            damaged.start, damaged.end, exact=False,
                        )  # fmt: skip
                        lost.append(record)
                        problems.append(record.describe())
                elif opcode == Opcode.MESSAGE_INDEX:
                    if positions is not None and not _index_matches(body, positions):
                        index_damaged += 1
                        notes.append(
                            f"message index at byte {pos} does not match its chunk: rebuilt "
                            "from the chunk"
                        )
                elif opcode == Opcode.MESSAGE:
                    channel_id, _, log_time, _ = _MESSAGE.unpack_from(body, 0)
                    self._note_message(channel_id, log_time)
                    self._refs.append(
                        _Ref(pos, 9 + length, opcode, log_time, log_time, frozenset({channel_id}))
                    )
                elif opcode == Opcode.SCHEMA:
                    schema = Schema.read(_body(body))
                    self._schemas[schema.id] = schema
                elif opcode == Opcode.CHANNEL:
                    channel = Channel.read(_body(body))
                    self._channels[channel.id] = channel
                elif opcode == Opcode.METADATA:
                    self._scan_metadata(body, pos, lost, notes)
                elif opcode == Opcode.ATTACHMENT:
                    self._scan_attachment(body, pos, 9 + length, lost, notes)
                elif opcode == Opcode.FOOTER:
                    break
            except (McapError, struct.error, UnicodeDecodeError) as err:
                record = LostRecord(name, pos, 9 + length, f"does not parse: {err!r}")
                lost.append(record)
            pos += 9 + length
        if not data_end:
            problems.append(
                "the data section was not closed: the writer did not finish, and what it had "
                "not yet written (its open chunk) is lost without a trace in the file"
            )
        for record in lost:
            line = record.describe()
            if line not in problems:
                problems.append(line)
        if data_crc_ok is False:
            if lost or index_damaged:
                notes.append("the data section CRC does not match (the damage listed)")
            else:
                problems.append(
                    "the data section CRC does not match: a record that carries no checksum "
                    "of its own (header, schema, channel) is damaged"
                )
        elif data_crc_ok is None and data_end:
            notes.append("the data section carries no CRC")
        if index_damaged and data_crc_ok is False and not lost:
            # Only rebuildable indexes were found damaged; what else the CRC covers is checked
            # record by record (chunks, attachments, sealed metadata), the header is not.
            problems.append(
                "the data section CRC does not match; the damage found is in message indexes, "
                "but the header carries no checksum and may be damaged too"
            )
        if unverified_chunks:
            notes.append(f"{unverified_chunks} chunks carry no CRC: copied unverified")
        for offset in self._header_times_wrong:
            notes.append(
                f"chunk at byte {offset}: its header's log-time span is not its messages' "
                "(the header is damaged; the messages' own times are used)"
            )
        self._settle_unverified(lost, notes, drop=data_crc_ok is False)
        missing = [c for c in self._counts if c not in self._channels]
        if missing:
            # Defined only in a chunk that was lost: an intact summary (its CRC checked)
            # defines every channel too, so their messages in the chunks read are kept.
            schemas, channels = self._summary_definitions()
            taken = [c for c in missing if c in channels]
            for channel_id in taken:
                channel = channels[channel_id]
                self._channels[channel_id] = channel
                schema_id = channel.schema_id
                if schema_id and schema_id not in self._schemas and schema_id in schemas:
                    self._schemas[schema_id] = schemas[schema_id]
            if taken:
                notes.append(
                    f"{len(taken)} channels defined only in a lost chunk: taken from the "
                    "summary (its CRC matches)"
                )
        orphaned = 0
        for channel_id in [c for c in self._counts if c not in self._channels]:
            orphaned += self._counts.pop(channel_id)
        if orphaned:
            problems.append(f"{orphaned} messages lost: their channel was defined in a lost chunk")
        return ReadReport(
            complete=False,
            data_section_closed=data_end,
            bytes_total=self._size,
            bytes_unread=_unread(lost, pos if torn else self._size, self._size),
            chunks_read=chunks_read,
            chunks_lost=chunks_lost,
            messages_recovered=sum(self._counts.values()),
            messages_orphaned=orphaned,
            torn_record=torn,
            problems=tuple(problems),
            lost=tuple(lost),
            notes=tuple(notes),
            data_crc_ok=data_crc_ok,
        )

    def _settle_unverified(self, lost: list[LostRecord], notes: list[str], *, drop: bool) -> None:
        """Note the records that carry no checksum; leave them out when the data CRC fails.

        Without a checksum of its own such a record can only be vouched for by the data
        section's CRC; when that fails, copying it could pass the damage on.
        """
        dropped_meta: set[int] = set()
        dropped_att: set[int] = set()
        for kind, offset, length, index in self._unverified:
            name = (
                self._metadata[index][0]
                if kind == "METADATA"
                else (self._attachments[index].info.name)
            )
            if drop:
                lost.append(
                    LostRecord(kind, offset, length, f"{name!r}: no checksum, data CRC fails")
                )
                (dropped_meta if kind == "METADATA" else dropped_att).add(index)
            else:
                notes.append(f"{kind.lower()} {name!r} carries no checksum: copied unverified")
        self._metadata = [m for i, m in enumerate(self._metadata) if i not in dropped_meta]
        self._attachments = [a for i, a in enumerate(self._attachments) if i not in dropped_att]

    def _scan_metadata(
        self, body: bytes, offset: int, lost: list[LostRecord], notes: list[str]
    ) -> None:
        record = Metadata.read(_body(body))
        values = dict(record.metadata)
        sealed = metadata_crc_ok(record.name, values)
        if sealed is False:
            lost.append(
                LostRecord(
                    "METADATA", offset, 9 + len(body), f"{record.name!r}: its crc32 does not match"
                )
            )
            return
        if sealed is None:
            self._unverified.append(("METADATA", offset, 9 + len(body), len(self._metadata)))
        self._metadata.append((record.name, MappingProxyType(values)))

    def _scan_attachment(
        self, body: bytes, offset: int, length: int, lost: list[LostRecord], notes: list[str]
    ) -> None:
        stream = _body(body)
        log_time = stream.read8()
        create_time = stream.read8()
        name = stream.read_prefixed_string()
        media_type = stream.read_prefixed_string()
        size = stream.read8()
        ok = attachment_crc_ok(body)
        if ok is False:
            lost.append(LostRecord("ATTACHMENT", offset, length, f"{name!r}: CRC mismatch"))
            return
        if ok is None:
            self._unverified.append(("ATTACHMENT", offset, length, len(self._attachments)))
        info = AttachmentInfo(name, media_type, log_time, create_time, size)
        self._attachments.append(_AttachmentRef(info, offset, length))

    # -- what the file holds -------------------------------------------------------------

    @property
    def report(self) -> ReadReport:
        """How the file was read and what was lost."""
        return self._report

    def summary(self) -> RecordingSummary:
        """Return the topics with schema names and counts, and the span of log times."""
        topics = []
        for channel_id in sorted(self._channels):
            channel = self._channels[channel_id]
            topics.append(
                TopicInfo(
                    topic=channel.topic,
                    schema_name=self._schema_name(channel),
                    message_encoding=channel.message_encoding,
                    message_count=self._counts.get(channel_id, 0),
                )
            )
        return RecordingSummary(
            topics=tuple(topics),
            message_count=sum(self._counts.values()),
            start_time=self._start,
            end_time=self._end,
            chunk_count=sum(1 for r in self._refs if r.opcode == Opcode.CHUNK),
            profile=self._header.profile,
            library=self._header.library,
        )

    def channels(self) -> tuple[ChannelInfo, ...]:
        """Return every channel with its schema, in channel-id order."""
        out = []
        for channel_id in sorted(self._channels):
            channel = self._channels[channel_id]
            schema = self._schemas.get(channel.schema_id)
            out.append(
                ChannelInfo(
                    id=channel.id,
                    topic=channel.topic,
                    message_encoding=channel.message_encoding,
                    metadata=MappingProxyType(dict(channel.metadata)),
                    schema_id=channel.schema_id,
                    schema_name=schema.name if schema else "",
                    schema_encoding=schema.encoding if schema else "",
                    schema_data=schema.data if schema else b"",
                )
            )
        return tuple(out)

    def camera_topics(self) -> tuple[str, ...]:
        """Return the topics carrying ``foxglove.CompressedImage``."""
        return camera_topics(self.summary())

    def metadata_records(self) -> tuple[tuple[str, Mapping[str, str]], ...]:
        """Return every metadata record as (name, key-value map), in file order."""
        return tuple(self._metadata)

    def metadata(self) -> RecordingMetadata | None:
        """Return the ``zsd_replay`` metadata record, or ``None`` in a file from another writer."""
        for name, record in self._metadata:
            if name == METADATA_NAME:
                return RecordingMetadata.from_record(record)
        return None

    def attachments(self) -> tuple[AttachmentInfo, ...]:
        """Return every attachment's name, type, times and size, in file order."""
        return tuple(a.info for a in self._attachments)

    def attachment_data(self, name: str | int) -> bytes:
        """Return the content of the first attachment called ``name``, or at that position."""
        for position, ref in enumerate(self._attachments):
            if ref.info.name == name or position == name:
                _, body = self._read_record(ref.offset, Opcode.ATTACHMENT)
                if attachment_crc_ok(body) is False:
                    raise RecordingError(
                        f"attachment {ref.info.name!r} at byte {ref.offset} is damaged (CRC "
                        "mismatch); `zsd-replay recover` reports it"
                    )
                stream = _body(body)
                stream.read(16)
                stream.read_prefixed_string()
                stream.read_prefixed_string()
                return stream.read(stream.read8())
        names = [a.info.name for a in self._attachments]
        raise RecordingError(f"no attachment named {name!r}; the recording has {names!r}")

    def damaged_attachments(self) -> tuple[str, ...]:
        """Names of the attachments whose CRC does not match (a summary does not check them)."""
        out = []
        for ref in self._attachments:
            try:
                _, body = self._read_record(ref.offset, Opcode.ATTACHMENT)
            except RecordingError:
                out.append(ref.info.name)
                continue
            if attachment_crc_ok(body) is False:
                out.append(ref.info.name)
        return tuple(out)

    def config_text(self) -> str | None:
        """Return the attached ``config.toml`` text, or ``None`` if there is none."""
        if not any(a.info.name == CONFIG_ATTACHMENT for a in self._attachments):
            return None
        data = self.attachment_data(CONFIG_ATTACHMENT)
        try:
            return data.decode("utf-8")
        except UnicodeDecodeError as err:
            raise RecordingError(f"attachment {CONFIG_ATTACHMENT!r} is not UTF-8") from err

    # -- messages ------------------------------------------------------------------------

    def _schema_name(self, channel: Channel) -> str:
        schema = self._schemas.get(channel.schema_id)
        return schema.name if schema else ""

    def _load(self, ref: _Ref) -> Iterator[tuple[int, int, int, int, bytes]]:
        """(channel id, sequence, log time, publish time, data) of each message in ``ref``."""
        _, body = self._read_record(ref.offset, ref.opcode)
        if ref.opcode == Opcode.MESSAGE:
            channel_id, sequence, log_time, publish_time = _MESSAGE.unpack_from(body, 0)
            yield channel_id, sequence, log_time, publish_time, body[22:]
            return
        try:
            records, _, _ = _chunk_records(body)
        except (RecordingError, struct.error) as err:
            raise RecordingError(
                f"chunk at byte {ref.offset} is corrupt ({err}); `zsd-replay recover` keeps the "
                "rest"
            ) from err
        try:
            for op, pos, size in _iter_records(records):
                if op == Opcode.MESSAGE:
                    channel_id, sequence, log_time, publish_time = _MESSAGE.unpack_from(
                        records, pos
                    )
                    yield (
                        channel_id,
                        sequence,
                        log_time,
                        publish_time,
                        records[pos + 22 : pos + size],
                    )
        except _TornError as err:
            raise RecordingError(f"chunk at byte {ref.offset} holds a torn record") from err

    def log_times(self) -> dict[str, npt.NDArray[np.int64]]:
        """Return every topic's message log times, sorted, without decoding any message."""
        per_channel: dict[int, array[int]] = {cid: array("q") for cid in self._channels}
        for ref in self._refs:
            if ref.opcode == Opcode.MESSAGE:
                _, body = self._read_record(ref.offset, ref.opcode)
                records = body
                entries: Iterator[tuple[int, int, int]] = iter([(Opcode.MESSAGE, 0, len(body))])
            else:
                _, body = self._read_record(ref.offset, ref.opcode)
                try:
                    records = _chunk_records(body)[0]
                except (RecordingError, struct.error) as err:
                    raise RecordingError(f"chunk at byte {ref.offset} is corrupt ({err})") from err
                entries = _iter_records(records)
            try:
                for op, pos, _ in entries:
                    if op == Opcode.MESSAGE:
                        channel_id, _, log_time, _ = _MESSAGE.unpack_from(records, pos)
                        times = per_channel.get(channel_id)
                        if times is not None:
                            times.append(log_time)
            except _TornError as err:
                raise RecordingError(f"chunk at byte {ref.offset} holds a torn record") from err
        out: dict[str, npt.NDArray[np.int64]] = {}
        for cid, times in per_channel.items():
            values = np.frombuffer(times, dtype=np.int64) if len(times) else np.empty(0, np.int64)
            topic = self._channels[cid].topic
            merged = np.concatenate([out[topic], values]) if topic in out else values
            out[topic] = np.sort(merged, kind="stable")
        return out

    def raw_messages(
        self,
        topics: Collection[str] | None = None,
        start: int | None = None,
        end: int | None = None,
    ) -> Iterator[RawMessage]:
        """Yield undecoded messages on ``topics`` (all if ``None``), ``start <= log_time < end``.

        In log-time order; messages with equal log times keep their file order.
        """
        wanted = {cid for cid, ch in self._channels.items() if topics is None or ch.topic in topics}
        refs = [
            r
            for r in self._refs
            if (start is None or r.end >= start)
            and (end is None or r.start < end)
            and (r.channels is None or not r.channels.isdisjoint(wanted))
        ]
        heap: list[tuple[int, int, int, RawMessage]] = []
        next_ref = 0
        while next_ref < len(refs) or heap:
            # A chunk not yet loaded starts after the heap's head: the head is next in order.
            while next_ref < len(refs) and (not heap or refs[next_ref].start <= heap[0][0]):
                ref = refs[next_ref]
                items = []
                for index, (cid, seq, log_time, pub, data) in enumerate(self._load(ref)):
                    if cid not in wanted:
                        continue
                    if (start is not None and log_time < start) or (
                        end is not None and log_time >= end
                    ):
                        continue
                    channel = self._channels[cid]
                    message = RawMessage(
                        cid, channel.topic, self._schema_name(channel), log_time, pub, seq, data
                    )
                    items.append((log_time, next_ref, index, message))
                for item in items:
                    heapq.heappush(heap, item)
                next_ref += 1
            if heap:
                yield heapq.heappop(heap)[3]

    def _decoder(self, channel_id: int) -> Callable[[bytes], Any]:
        decoder = self._decoders.get(channel_id)
        if decoder is not None:
            return decoder
        channel = self._channels[channel_id]
        schema = self._schemas.get(channel.schema_id)
        if (
            channel.message_encoding != MessageEncoding.Protobuf
            or schema is None
            or schema.encoding != SchemaEncoding.Protobuf
        ):
            raise RecordingError(
                f"topic {channel.topic!r} has message encoding {channel.message_encoding!r} "
                f"and schema {self._schema_name(channel)!r}; only protobuf is decoded"
            )
        cls: type[ProtoMessage] | None = MESSAGE_CLASSES.get(schema.name)
        if cls is not None:
            decoder = cls.FromString
        else:
            try:
                decoder = DecoderFactory().decoder_for(channel.message_encoding, schema)
            except (McapError, TypeError, KeyError, DecodeError) as err:
                raise RecordingError(
                    f"schema {schema.name!r} of topic {channel.topic!r} is unusable: {err}"
                ) from err
            if decoder is None:
                raise RecordingError(f"no decoder for schema {schema.name!r}")
        self._decoders[channel_id] = decoder
        return decoder

    def messages(
        self,
        topics: Collection[str] | None = None,
        start: int | None = None,
        end: int | None = None,
    ) -> Iterator[RecordedMessage]:
        """Yield decoded messages on ``topics`` (all if ``None``), ``start <= log_time < end``.

        In log-time order. Our own schemas and Foxglove's decode into the classes of
        ``zsd_replay.recording.messages``; other protobuf schemas into classes built from the
        file's descriptors.
        """
        for raw in self.raw_messages(topics, start, end):
            decode = self._decoder(raw.channel_id)
            try:
                message = decode(raw.data)
            except (DecodeError, McapError) as err:
                raise RecordingError(
                    f"message on {raw.topic!r} at log_time {raw.log_time} does not decode as "
                    f"{raw.schema_name!r}: {err}"
                ) from err
            yield RecordedMessage(
                raw.topic, raw.schema_name, raw.log_time, raw.publish_time, message
            )


def camera_topics(summary: RecordingSummary) -> tuple[str, ...]:
    """Return the topics carrying ``foxglove.CompressedImage`` in ``summary``, in channel order."""
    return tuple(t.topic for t in summary.topics if t.schema_name == _CAMERA_SCHEMA)


def read_messages(
    stream: BinaryIO,
    topics: Collection[str] | None = None,
    start: int | None = None,
    end: int | None = None,
) -> Iterator[RecordedMessage]:
    """Yield the decoded messages of the recording in ``stream``, in log-time order."""
    return RecordingReader(stream).messages(topics, start, end)
