"""Rewrite whatever of a damaged recording is readable into a fresh, valid MCAP file."""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import BinaryIO

from zsd_replay import __version__
from zsd_replay.errors import RecordingError
from zsd_replay.recording.metadata import RECOVERED_NAME
from zsd_replay.recording.reader import ReadReport, RecordingReader
from zsd_replay.recording.writer import DEFAULT_CHUNK_SIZE

__all__ = [
    "RECOVERED_NAME",
    "RECOVERED_PROBLEM",
    "RecoverOutcome",
    "RecoverReport",
    "describe_loss",
    "recover",
    "recovered_loss",
    "require_intact",
    "require_whole_drive",
]


class RecoverOutcome(enum.Enum):
    """What ``recover`` achieved; ``exit_code`` follows the MCAP CLI's convention."""

    NOTHING_LOST = 0
    SOME_LOST = 3
    NOTHING_READ = 1

    @property
    def exit_code(self) -> int:
        """0 nothing lost, 3 some data lost, 1 nothing could be read."""
        return self.value


@dataclass(frozen=True, slots=True)
class RecoverReport:
    """What was copied into the new file and what the damaged one had lost."""

    outcome: RecoverOutcome
    read: ReadReport
    messages_written: int
    channels_written: int
    metadata_written: int
    attachments_written: int


RECOVERED_PROBLEM = "recovered after a loss"
"""How a replay's input problems begin for a recording ``recover`` rewrote."""


def recovered_loss(reader: RecordingReader) -> str | None:
    """What a recording rewritten by ``recover`` lost, None for one that was never damaged.

    None too for a reader with no metadata records of its own (a ROS bag's import).
    """
    if not hasattr(reader, "metadata_records"):
        return None
    found = [
        r.get("lost", "data lost") for n, r in reader.metadata_records() if n == RECOVERED_NAME
    ]
    return "; ".join(found) if found else None


def recover(src: BinaryIO, dst: BinaryIO, *, chunk_size: int = DEFAULT_CHUNK_SIZE) -> RecoverReport:
    """Copy every schema, channel, message, metadata record and attachment of ``src`` that checks.

    ``src`` is read record by record (its summary, if any, is not trusted); ``dst`` gets a
    chunked, zstd-compressed MCAP with message indexes and a summary. A record that is torn
    or fails its checksum is left out (never copied under a fresh checksum) and listed in
    ``report.read.lost``. Raises ``RecordingError`` when ``src`` is not MCAP at all.
    """
    # Imported here: mcap.writer reads package metadata on import, which `info` need not pay.
    from mcap.writer import CompressionType, IndexType
    from mcap.writer import Writer as McapWriter

    reader = RecordingReader(src, scan=True)
    report = reader.report
    summary = reader.summary()
    library = summary.library or f"zsd-replay/{__version__}"
    writer = McapWriter(
        dst,
        chunk_size=chunk_size,
        compression=CompressionType.ZSTD,
        index_types=IndexType.ALL,
        enable_crcs=True,
        enable_data_crcs=True,
    )
    writer.start(profile=summary.profile, library=library)
    for name, record in reader.metadata_records():
        writer.add_metadata(name, dict(record))
    attachments = reader.attachments()
    for position, info in enumerate(attachments):
        writer.add_attachment(
            create_time=info.create_time,
            log_time=info.log_time,
            name=info.name,
            media_type=info.media_type,
            data=reader.attachment_data(position),
        )
    schema_ids: dict[int, int] = {}
    channel_ids: dict[int, int] = {}
    channels = reader.channels()
    for channel in channels:
        schema_id = 0
        if channel.schema_id != 0 and channel.schema_name:
            schema_id = schema_ids.get(channel.schema_id, 0)
            if schema_id == 0:
                schema_id = writer.register_schema(
                    name=channel.schema_name,
                    encoding=channel.schema_encoding,
                    data=channel.schema_data,
                )
                schema_ids[channel.schema_id] = schema_id
        channel_ids[channel.id] = writer.register_channel(
            topic=channel.topic,
            message_encoding=channel.message_encoding,
            schema_id=schema_id,
            metadata=dict(channel.metadata),
        )
    written = 0
    for message in reader.raw_messages():
        writer.add_message(
            channel_id=channel_ids[message.channel_id],
            log_time=message.log_time,
            data=message.data,
            publish_time=message.publish_time,
            sequence=message.sequence,
        )
        written += 1
    if report.data_lost:
        # The rewritten file is whole and would say nothing of what it lost: it says so
        # itself, for `info` and every command that reads it (RECOVERED_NAME).
        lost = "; ".join(report.problems) or "data lost"
        writer.add_metadata(RECOVERED_NAME, {"lost": lost[:4000]})
    writer.finish()  # type: ignore[no-untyped-call]
    if written == 0 and (report.data_lost or not report.data_section_closed):
        outcome = RecoverOutcome.NOTHING_READ
    elif report.data_lost:
        outcome = RecoverOutcome.SOME_LOST
    else:
        outcome = RecoverOutcome.NOTHING_LOST
    return RecoverReport(
        outcome=outcome,
        read=report,
        messages_written=written,
        channels_written=len(channels),
        metadata_written=len(reader.metadata_records()),
        attachments_written=len(attachments),
    )


def describe_loss(report: RecoverReport) -> str:
    """One line saying what the output lacks of the input, or that it lacks nothing."""
    read = report.read
    if report.outcome is RecoverOutcome.NOTHING_LOST:
        return "nothing lost"
    parts = []
    kinds = read.lost_by_kind()
    if kinds:
        parts.append(", ".join(f"{n} {kind}" for kind, n in sorted(kinds.items())))
    count, exact = read.messages_lost
    spans = [r.span_s for r in read.lost if r.kind == "CHUNK" and r.span_s is not None]
    if count or spans:
        if exact:
            held = f"{count} messages"
        elif count:
            held = f"at least {count} messages"
        else:
            held = "messages (how many is unreadable)"
        if spans:
            held += f" over {sum(spans):.3f} s"
        parts.append(held)
    if read.bytes_unread:
        parts.append(f"{read.bytes_unread} bytes unreadable")
    if not read.data_section_closed:
        parts.append("the writer did not finish (its unwritten chunk is lost)")
    if read.data_crc_ok is False:
        parts.append("data section CRC mismatch")
    return "lost: " + "; ".join(parts)


def require_whole_drive(reader: RecordingReader, source: str) -> None:
    """``require_intact``, and refuse a file ``recover`` rewrote after a loss too.

    For what is learned or scored from a drive (a vehicle file, eval's figures): a recovered
    file is whole as a file but holds only part of the drive.
    """
    require_intact(reader.report, source, None)
    lost = recovered_loss(reader)
    if lost is not None:
        first = lost.splitlines()[0] if lost.strip() else "data lost"
        raise RecordingError(
            f"{source}: recovered after a loss, not the whole drive ({first}); use a whole one"
        )


def require_intact(report: ReadReport, source: str, what: str | None) -> None:
    """Raise ``RecordingError`` when ``source`` lost data; ``what`` names the command.

    A damaged input would give results that look complete; the caller asks to go on
    explicitly (``--allow-damaged``, for the command ``what``) or recovers the file first
    (``what`` None: the command has no such flag).
    """
    if not report.data_lost:
        return
    first = report.problems[0] if report.problems else "data lost"
    more = f" (and {len(report.problems) - 1} more problems)" if len(report.problems) > 1 else ""
    then = f", or {what} --allow-damaged to use what is readable" if what is not None else " first"
    raise RecordingError(
        f"{source}: the recording is damaged: {first}{more}; `zsd-replay recover` it{then}"
    )
