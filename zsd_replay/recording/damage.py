"""What a damaged recording lost, record by record, and the checks that find the damage.

MCAP checksums chunks (``uncompressed_crc``), attachments (``crc``), the summary and, when the
writer enables it, the whole data section (``DataEnd``). Metadata records carry none, so the
``zsd_replay`` record carries its own (``crc32`` over its other keys). Nothing here computes
a checksum over data that failed one: a record that fails is reported and left out.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Mapping
from dataclasses import dataclass

import lz4.frame  # type: ignore[import-untyped]
import zstandard

from zsd_replay.recording.metadata import METADATA_NAME

__all__ = [
    "METADATA_CRC_KEY",
    "LostRecord",
    "attachment_crc_ok",
    "find_chunk",
    "metadata_crc_ok",
    "seal_metadata",
    "torn_chunk",
]

METADATA_CRC_KEY = "crc32"
"""Key of the checksum the ``zsd_replay`` metadata record carries over its other keys."""

_MESSAGE = struct.Struct("<HIQQ")
_CHUNK_FIXED = 8 + 8 + 8 + 4  # start, end, uncompressed size, uncompressed crc
_COMPRESSIONS = (b"zstd", b"lz4", b"")


@dataclass(frozen=True, slots=True)
class LostRecord:
    """A record of the input that is not in the output, and why.

    ``messages``, ``start`` and ``end`` are the messages it held and their log-time span,
    where they could still be read (``None`` when not even that could be).
    """

    kind: str
    offset: int
    length: int
    reason: str
    messages: int | None = None
    start: int | None = None
    end: int | None = None
    exact: bool = True
    """False when ``messages`` is only what a cut-off chunk still shows: a lower bound."""

    @property
    def span_s(self) -> float | None:
        """Seconds of log time the record held, where known."""
        if self.start is None or self.end is None:
            return None
        return (self.end - self.start) / 1e9

    def describe(self) -> str:
        """One line: kind, place, size, what it held, why it is lost."""
        held = ""
        if self.messages is not None:
            held = f", {'' if self.exact else 'at least '}{self.messages} messages"
        if self.start is not None and self.end is not None:
            held += f", log times {self.start}..{self.end} ({self.span_s:.3f} s)"
        return f"{self.kind} at byte {self.offset} ({self.length} bytes{held}) lost: {self.reason}"


def _metadata_digest(name: str, record: Mapping[str, str]) -> str:
    raw_name = name.encode("utf-8")
    crc = zlib.crc32(struct.pack("<I", len(raw_name)) + raw_name)
    for key in sorted(k for k in record if k != METADATA_CRC_KEY):
        for part in (key, record[key]):
            raw = part.encode("utf-8")
            crc = zlib.crc32(struct.pack("<I", len(raw)) + raw, crc)
    return f"{crc:08x}"


def seal_metadata(name: str, record: Mapping[str, str]) -> dict[str, str]:
    """Return ``record`` with the ``crc32`` key (over its name and keys) that exposes a flip."""
    out = {k: v for k, v in record.items() if k != METADATA_CRC_KEY}
    out[METADATA_CRC_KEY] = _metadata_digest(name, out)
    return out


def metadata_crc_ok(name: str, record: Mapping[str, str]) -> bool | None:
    """Whether metadata record ``name`` checks; ``None`` when it is not sealed (and need not be).

    Our own record is sealed from format version 2 on: one of ours that lacks the seal lost it
    to damage (a flipped length swallows the keys after it), so it fails.
    """
    crc = record.get(METADATA_CRC_KEY)
    if crc is None:
        if name != METADATA_NAME or record.get("format_version") == "1":
            return None
        return False
    return crc == _metadata_digest(name, record)


def attachment_crc_ok(body: bytes) -> bool | None:
    """Check an ATTACHMENT record body's CRC; ``None`` when the writer left it 0."""
    if len(body) < 4:
        return False
    (crc,) = struct.unpack_from("<I", body, len(body) - 4)
    if crc == 0:
        return None
    return bool(zlib.crc32(body[:-4]) == crc)


def _partial(compression: str, data: bytes) -> bytes:
    """Decompress as much of a cut-off compressed stream as there is; ``b""`` if none."""
    try:
        if compression == "zstd":
            out: bytes = zstandard.ZstdDecompressor().decompressobj().decompress(data)
            return out
        if compression == "lz4":
            out = lz4.frame.LZ4FrameDecompressor().decompress(data)
            return out
        if compression == "":
            return data
    except (zstandard.ZstdError, RuntimeError, ValueError):
        pass
    return b""


def torn_chunk(offset: int, body: bytes, declared: int) -> LostRecord:
    """Describe a chunk record cut off after ``len(body)`` of its ``declared`` body bytes.

    The chunk's header gives the log-time span of every message it held; what of its
    records can still be decompressed gives a lower bound on how many (none of them can be
    checked against the CRC, so none are kept).
    """
    reason = f"torn: {len(body)} of {declared} bytes present"
    if len(body) < 16:
        return LostRecord("CHUNK", offset, 9 + len(body), reason)
    start, end = struct.unpack_from("<QQ", body, 0)
    count = None
    if len(body) >= _CHUNK_FIXED + 4:
        (comp_len,) = struct.unpack_from("<I", body, _CHUNK_FIXED)
        data_at = _CHUNK_FIXED + 4 + comp_len + 8
        if comp_len <= 8 and len(body) >= data_at:
            compression = bytes(body[_CHUNK_FIXED + 4 : _CHUNK_FIXED + 4 + comp_len])
            try:
                records = _partial(compression.decode("ascii"), bytes(body[data_at:]))
            except UnicodeDecodeError:
                records = b""
            count = _count_messages(records) or None
    return LostRecord("CHUNK", offset, 9 + len(body), reason, count, start, end, exact=False)


def _count_messages(records: bytes) -> int:
    """Whole MESSAGE records at the start of a chunk's (possibly cut) record stream."""
    pos = count = 0
    while pos + 9 <= len(records):
        opcode, length = struct.unpack_from("<BQ", records, pos)
        if pos + 9 + length > len(records):
            break
        if opcode == 0x05 and length >= _MESSAGE.size:
            count += 1
        pos += 9 + length
    return count


def _chunk_at(data: bytes, at: int, limit: int) -> int | None:
    """Length of a plausible CHUNK record starting at ``at`` in ``data``, else ``None``."""
    if at < 0 or at + 9 + _CHUNK_FIXED + 4 > len(data) or data[at] != 0x06:
        return None
    (length,) = struct.unpack_from("<Q", data, at + 1)
    if length > limit:
        return None
    (comp_len,) = struct.unpack_from("<I", data, at + 9 + _CHUNK_FIXED)
    comp_at = at + 9 + _CHUNK_FIXED + 4
    if data[comp_at : comp_at + comp_len] not in _COMPRESSIONS or comp_at + comp_len + 8 > len(
        data
    ):
        return None
    (data_len,) = struct.unpack_from("<Q", data, comp_at + comp_len)
    if length != _CHUNK_FIXED + 4 + comp_len + 8 + data_len:
        return None
    return int(length)


def find_chunk(window: bytes, base: int, file_size: int) -> int | None:
    """File offset of the first plausible CHUNK record in ``window`` (which is at ``base``).

    Used after a record whose length field is damaged: the records after it are found again
    at the next chunk whose layout is self-consistent (its CRC is checked by the caller).
    """
    best: int | None = None
    for compression in (b"zstd", b"lz4"):
        marker = struct.pack("<I", len(compression)) + compression
        at = window.find(marker)
        while at >= 0:
            start = at - 9 - _CHUNK_FIXED
            length = _chunk_at(window, start, file_size - (base + start) - 9)
            if length is not None:
                if best is None or base + start < best:
                    best = base + start
                break
            at = window.find(marker, at + 1)
    return best
