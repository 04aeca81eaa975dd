"""Segment files: naming, the open marker, crash recovery at start and the disk guard."""

from __future__ import annotations

import contextlib
import errno
import io
import os
import re
import shutil
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO, cast

from zsd_replay.atomic import WRITE_ERRNOS, fsync_dir, write_text
from zsd_replay.errors import OutputError, RecordingError, ZsdError
from zsd_replay.recording import (
    RecordingMetadata,
    RecordingWriter,
    RecoverOutcome,
    RecoverReport,
    recover,
)
from zsd_replay.recording.messages import ProtoMessage

__all__ = [
    "BROKEN_SUFFIX",
    "DEFAULT_FLOOR_BYTES",
    "EVENT_TAG",
    "INDEX_BASE_NAME",
    "OPEN_SUFFIX",
    "ROOM_ERRNOS",
    "DiskGuard",
    "RecoveredSegment",
    "SegmentFile",
    "closed_segments",
    "default_floor_bytes",
    "disk_free_bytes",
    "ensure_index_base",
    "index_base",
    "is_event_segment",
    "next_segment_index",
    "recover_open_segments",
    "segment_index",
    "segment_name",
]

OPEN_SUFFIX = ".open"
"""Appended to a segment's name while it is written; removed by the rename on close."""
BROKEN_SUFFIX = ".broken"
"""Appended to a crash-left segment nothing could be read from."""
EVENT_TAG = "_event"
"""Marks a snapshot (event) segment's name; the disk guard never deletes these."""

_MESSAGE_OVERHEAD = 31  # MCAP message record header: opcode, length, channel, sequence, times
_SAFE = re.compile(r"[^A-Za-z0-9.-]+")


def segment_name(vehicle_id: str, start_ns: int, index: int, *, event: bool = False) -> str:
    """``<vehicle>_<UTC start>_<index>[_event].mcap``; sorts by start time per vehicle."""
    stamp = time.strftime("%Y%m%dT%H%M%S", time.gmtime(start_ns // 1_000_000_000))
    millis = (start_ns // 1_000_000) % 1000
    vehicle = _SAFE.sub("-", vehicle_id) or "vehicle"
    tag = EVENT_TAG if event else ""
    return f"{vehicle}_{stamp}.{millis:03d}Z_{index:04d}{tag}.mcap"


def is_event_segment(path: Path) -> bool:
    """Whether ``path`` names an event (snapshot) segment."""
    name = path.name.removesuffix(OPEN_SUFFIX)
    return name.removesuffix(".mcap").endswith(EVENT_TAG)


_INDEX = re.compile(
    rf"_(\d+)(?:{re.escape(EVENT_TAG)})?\.mcap(?:{re.escape(OPEN_SUFFIX)})?"
    rf"(?:{re.escape(BROKEN_SUFFIX)})?$"
)


def segment_index(path: Path) -> int | None:
    """The index in a segment's name (``..._0042[_event].mcap[.open][.broken]``), or None."""
    found = _INDEX.search(path.name)
    return int(found.group(1)) if found else None


def next_segment_index(directory: Path) -> int:
    """The index the next segment in ``directory`` gets: one past every segment there.

    Indices run on across restarts, so that they order a folder's segments whatever the
    wall clock said when each was named (a truck whose clock came back at 2000-01-01
    after a flat RTC battery names its new segments before its old ones).
    """
    found = [segment_index(p) for p in directory.iterdir()] if directory.is_dir() else []
    return 1 + max((i for i in found if i is not None), default=-1)


INDEX_BASE_NAME = ".zsd-record.base"
"""In a recording folder: the first index given since indices run on across restarts."""


def index_base(directory: Path) -> int | None:
    """The first index given in ``directory`` since indices run on, or None: never yet."""
    try:
        return int((directory / INDEX_BASE_NAME).read_text(encoding="ascii").strip())
    except (OSError, ValueError):
        return None


def ensure_index_base(directory: Path) -> int:
    """:func:`index_base`, written first if the folder has none (the next index then).

    Segments recorded before (each run counting from 0 again) are all older than the
    base, and stay ordered by name among themselves, as they were.
    """
    base = index_base(directory)
    if base is None:
        base = next_segment_index(directory)
        write_text(directory / INDEX_BASE_NAME, f"{base}\n")
    return base


def closed_segments(directory: Path) -> list[Path]:
    """The finished segments in ``directory``, oldest first.

    Those from the index base on (:func:`ensure_index_base`) by index, which runs on across
    restarts whatever the wall clock says; before them every other file, by name (start
    time): segments recorded before indices ran on, and files of other names.
    """
    paths = [p for p in directory.glob("*.mcap") if p.is_file()]
    base = index_base(directory)

    def order(path: Path) -> tuple[bool, int, str]:
        index = segment_index(path)
        counted = base is not None and index is not None and index >= base
        return (counted, index if counted and index is not None else 0, path.name)

    return sorted(paths, key=order)


ROOM_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT})
"""The write errors (of ``WRITE_ERRNOS``) that deleting files can mend: a full disk or quota."""


def disk_free_bytes(directory: Path) -> int:
    """Free bytes on the file system holding ``directory``."""
    return shutil.disk_usage(directory).free


@dataclass(frozen=True, slots=True)
class RecoveredSegment:
    """A segment a crash had left open, and what became of it.

    ``outcome`` None: not recovered, because its copy could not be written (a full or
    read-only disk, ``problems`` says which); the file is left as it was, at ``path`` (its
    ``open_path``), for a later start.
    """

    open_path: Path
    path: Path
    outcome: RecoverOutcome | None
    messages: int
    problems: tuple[str, ...]


def recover_open_segments(
    directory: Path, *, make_room: Callable[[int, Sequence[Path]], bool] | None = None
) -> list[RecoveredSegment]:
    """Rewrite every ``*.mcap.open`` in ``directory`` into its closed ``*.mcap`` name.

    What is readable is copied by :func:`zsd_replay.recording.recover`; a file from which
    nothing could be read is renamed ``*.mcap.open.broken`` and kept for a person to look at.
    A copy that cannot be written (``WRITE_ERRNOS``: the disk is full or read-only) says
    nothing of the file: on a full disk (``ROOM_ERRNOS``) ``make_room(bytes, keep)`` is asked
    for room for it (True: some was made, the copy is tried again), never by deleting
    ``keep``, the segments this pass recovered already; without room the file is left as it
    was (outcome None), nothing of the copy left behind.
    """
    done: list[RecoveredSegment] = []
    for open_path in sorted(directory.glob(f"*.mcap{OPEN_SUFFIX}")):
        target = open_path.with_name(open_path.name.removesuffix(OPEN_SUFFIX))
        tmp = target.with_name(target.name + ".tmp")
        try:
            while True:
                try:
                    report = _recover_into(open_path, tmp)
                    break
                except OSError as err:
                    if err.errno not in WRITE_ERRNOS:
                        raise
                    with contextlib.suppress(OSError):
                        tmp.unlink(missing_ok=True)
                    if (
                        make_room is None
                        or err.errno not in ROOM_ERRNOS
                        or not make_room(open_path.stat().st_size, [d.path for d in done])
                    ):
                        raise OutputError(
                            f"its recovered copy cannot be written: {err.strerror or err}"
                        ) from err
        except OutputError as err:
            done.append(RecoveredSegment(open_path, open_path, None, 0, (str(err),)))
            continue
        except (RecordingError, OSError) as err:
            tmp.unlink(missing_ok=True)
            broken = open_path.with_name(open_path.name + BROKEN_SUFFIX)
            open_path.rename(broken)
            done.append(
                RecoveredSegment(open_path, broken, RecoverOutcome.NOTHING_READ, 0, (str(err),))
            )
            continue
        if report.outcome is RecoverOutcome.NOTHING_READ:
            tmp.unlink(missing_ok=True)
            path = open_path.with_name(open_path.name + BROKEN_SUFFIX)
            open_path.rename(path)
        else:
            os.replace(tmp, target)
            open_path.unlink()
            fsync_dir(directory)
            path = target
        done.append(
            RecoveredSegment(
                open_path, path, report.outcome, report.messages_written, report.read.problems
            )
        )
    return done


def _recover_into(open_path: Path, tmp: Path) -> RecoverReport:
    """:func:`recover` ``open_path`` into ``tmp``, on the disk when it returns."""
    with open_path.open("rb") as src, tmp.open("wb") as dst:
        report = recover(src, dst)
        dst.flush()
        os.fsync(dst.fileno())  # the recovered file, not the torn one, on the disk
    return report


DEFAULT_FLOOR_BYTES = 300 * 1024 * 1024
"""The default disk floor, unless a twentieth of the disk is less (a small SD card)."""
DEFAULT_FLOOR_SHARE = 0.05
_RESERVE_FROM = 3  # newest closed segments whose largest sets the room kept for the open one


def default_floor_bytes(directory: Path) -> int:
    """300 MiB or 5 % of the file system holding ``directory``, whichever is less."""
    probe = directory
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    total = shutil.disk_usage(probe).total
    return min(DEFAULT_FLOOR_BYTES, int(total * DEFAULT_FLOOR_SHARE))


class DiskGuard:
    """Keeps free space above a floor by deleting the oldest closed, non-event segments.

    ``min_free_bytes`` ``None`` is the default floor (:func:`default_floor_bytes`), worked
    out when first needed; 0 switches the guard off. ``free_bytes`` is injectable so the
    policy can be exercised without filling a disk.
    """

    def __init__(
        self,
        directory: Path,
        min_free_bytes: int | None,
        *,
        free_bytes: Callable[[Path], int] = disk_free_bytes,
    ) -> None:
        self.directory = directory
        self._floor = min_free_bytes
        self._free = free_bytes

    @property
    def min_free_bytes(self) -> int:
        """The floor in bytes (0: off)."""
        if self._floor is None:
            self._floor = default_floor_bytes(self.directory)
        return self._floor

    def below_floor(self, reserve: int = 0) -> bool:
        """Whether free space is under the floor (plus ``reserve`` bytes)."""
        floor = self.min_free_bytes
        return floor > 0 and self._free(self.directory) < floor + reserve

    def reserve_bytes(self) -> int:
        """Room for the segment being written to grow to a whole one.

        The largest of the newest closed segments (``_RESERVE_FROM``): the open one will be
        about as large. Without it the floor is crossed from above by the open segment
        alone, whose chunks no deletion can make room for once the disk is full (a 5 %
        floor of a small card is less than one 60 s segment of 720p).
        """
        sizes = []
        for path in closed_segments(self.directory)[-_RESERVE_FROM:]:
            try:
                sizes.append(path.stat().st_size)
            except OSError:
                continue
        return max(sizes, default=0)

    def enforce(self, keep: Iterable[Path] = (), *, room: int = 0) -> list[Path]:
        """Delete the oldest deletable segments until the floor is kept; return them.

        Kept with room for the open segment to grow (:meth:`reserve_bytes`), or ``room``
        bytes if more (a crash-left segment's copy).
        """
        deleted: list[Path] = []
        if self.min_free_bytes <= 0:
            return deleted
        reserve = max(self.reserve_bytes(), room)
        if not self.below_floor(reserve):
            return deleted
        for path in self._deletable(keep):
            path.unlink(missing_ok=True)
            deleted.append(path)
            if not self.below_floor(reserve):
                break
        return deleted

    def make_room(self, keep: Iterable[Path] = ()) -> list[Path]:
        """After the disk refused a write: :meth:`enforce`, or else the oldest deletable segment.

        The free space the disk says may not be what it gives (a quota, another program
        filling it): when the floor seems kept, one segment goes all the same. [] when the
        guard is off or nothing is left to delete.
        """
        if self.min_free_bytes <= 0:
            return []
        deleted = self.enforce(keep)
        if deleted:
            return deleted
        oldest = next(self._deletable(keep), None)
        if oldest is None:
            return []
        oldest.unlink(missing_ok=True)
        return [oldest]

    def _deletable(self, keep: Iterable[Path]) -> Iterator[Path]:
        """The closed segments the guard may delete, oldest first: never an event's."""
        keep_set = {p.resolve() for p in keep}
        for path in closed_segments(self.directory):
            if not is_event_segment(path) and path.resolve() not in keep_set:
                yield path


def _segment_error(path: Path, what: str, err: OSError) -> ZsdError:
    """``what`` failing on ``path``, in one line: an ``OutputError`` for a full disk."""
    kind = OutputError if err.errno in WRITE_ERRNOS else RecordingError
    return kind(f"{path}: {what}: {err.strerror or err}")


class _HeldStream:
    """A segment's file, into which the MCAP writer writes and a full disk tears nothing.

    What the disk does not take (a full disk, or one another program fills) is held here to
    be written later, from where the file ends, so that the file stays the writer's bytes in
    order: ``write`` never fails (the MCAP writer would be left with half a chunk in the file
    and none in its index), :meth:`sync` writes what is held and raises the disk's error,
    keeping what it could not write for the next :meth:`sync`.
    """

    def __init__(self, path: Path) -> None:
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_CLOEXEC, 0o666)
        self._held = bytearray()
        self._written = 0  # bytes in the file
        self._refused = False  # the disk refused the last write: wait for a sync to try again
        self._lost: OSError | None = None  # a push to the disk failed: data may be lost

    def write(self, data: bytes) -> int:
        """Take ``data``; written now if enough is held, else at the next :meth:`sync`."""
        self._held += data
        if not self._refused and len(self._held) >= io.DEFAULT_BUFFER_SIZE:
            with contextlib.suppress(OSError):
                self._write_held()
        return len(data)

    def _write_held(self) -> None:
        try:
            while self._held:
                count = os.write(self._fd, self._held)  # a full disk writes part, then fails
                del self._held[:count]
                self._written += count
        except OSError:
            self._refused = True
            raise
        self._refused = False

    def tell(self) -> int:
        """Where the next byte goes: the file's end once all held is written."""
        return self._written + len(self._held)

    def flush(self) -> None:
        """Nothing: what is held is written by :meth:`sync`, which says when it cannot be."""

    def sync(self) -> None:
        """Write all that is held and push it to the disk (a power cut keeps it).

        A failed push is no refusal to be tried again: the bytes left the buffer for the
        kernel's pages, Linux says their writeback failed once only, and a second call would
        take them for written (review). It fails this and every later sync (``EIO``, which
        no deleting mends), so the segment is never closed as whole over lost data.
        """
        if self._lost is not None:
            raise self._lost
        self._write_held()
        try:
            # fdatasync: the data (and the size) to the disk, so a power cut, not only a
            # kill, keeps every closed chunk; the inode's times can wait.
            getattr(os, "fdatasync", os.fsync)(self._fd)
        except OSError as err:
            self._lost = OSError(
                errno.EIO, f"written data could not be pushed to the disk ({err.strerror or err})"
            )
            raise self._lost from err

    def close(self) -> None:
        """Close the file; what is still held is not written."""
        if self._fd >= 0:
            fd, self._fd = self._fd, -1
            os.close(fd)


class SegmentFile:
    """One segment being written: ``<name>.open`` on disk until ``close()`` renames it.

    A full disk never tears it: what the disk refused is held and written by the next
    ``flush()`` or ``close()``, which raise ``OutputError`` while it is refused and can be
    called again once there is room; ``abandon()`` gives up, keeping the ``.open`` with what
    the disk took, for the next start to recover.
    """

    def __init__(
        self,
        directory: Path,
        *,
        metadata: RecordingMetadata,
        start_ns: int,
        index: int,
        event: bool = False,
        config_toml: str | None = None,
        compression: str = "zstd",
        attachments: Iterable[tuple[str, bytes, str]] = (),
    ) -> None:
        self.path = directory / segment_name(metadata.vehicle_id, start_ns, index, event=event)
        self.open_path = self.path.with_name(self.path.name + OPEN_SUFFIX)
        self.start_ns = start_ns
        self.index = index
        self.event = event
        self._pending = 0
        try:
            self._stream = _HeldStream(self.open_path)
        except OSError as err:
            raise _segment_error(self.open_path, "cannot create segment", err) from err
        try:
            self.writer = RecordingWriter(
                cast(BinaryIO, self._stream),
                metadata=metadata,
                config_toml=config_toml,
                compression=compression,
                start_time=start_ns,
            )
            for name, data, media_type in attachments:
                self.writer.add_attachment(name, data, media_type=media_type, log_time=start_ns)
            # Header, metadata and attachments on disk now, not with the first chunk.
            self._sync()
            fsync_dir(directory)
        except ZsdError as err:
            # A segment that could not be begun holds no message: it is not left behind (a
            # full disk left a 0-byte or torn .open, for the next start to take for a crash's).
            with contextlib.suppress(OSError):
                self._stream.close()
            with contextlib.suppress(OSError):
                self.open_path.unlink()
            cause = err.__cause__
            if isinstance(cause, OSError):
                raise _segment_error(self.open_path, "cannot create segment", cause) from cause
            raise

    @property
    def size(self) -> int:
        """Bytes written so far, counting the open chunk's messages uncompressed."""
        return self._stream.tell() + self._pending

    def write(self, topic: str, message: ProtoMessage, *, log_time: int, publish_time: int) -> None:
        """Append one message (see ``RecordingWriter.write``)."""
        self.writer.write(topic, message, log_time=log_time, publish_time=publish_time)
        self._pending += message.ByteSize() + _MESSAGE_OVERHEAD

    def _sync(self, what: str = "cannot flush") -> None:
        try:
            self._stream.sync()
        except OSError as err:
            raise _segment_error(self.open_path, what, err) from err

    def flush(self) -> None:
        """Close the chunk in progress and push it to the disk (a power cut keeps it)."""
        self.writer.flush()
        self._pending = 0
        self._sync()

    def close(self) -> Path:
        """Finish (summary, footer), fsync, rename to the closed name; return that path."""
        self.writer.finish()  # into the held bytes: the disk's errors come with the sync
        self._sync("cannot finish segment")
        try:
            os.replace(self.open_path, self.path)
            self._stream.close()
        except OSError as err:
            raise _segment_error(self.open_path, "cannot finish segment", err) from err
        fsync_dir(self.path.parent)
        return self.path

    def abandon(self) -> None:
        """Stop writing: the ``.open`` keeps what the disk took, for the next start."""
        with contextlib.suppress(OSError):
            self._stream.close()
