"""Open recording files by path, with errors that name the path in one line.

The readers and writers of this package take binary streams; this is the one place where
a path becomes a stream, for the commands and the workers that start from a file name.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path
from typing import BinaryIO, cast

from zsd_replay.errors import RecordingError, ZsdError
from zsd_replay.recording import topics
from zsd_replay.recording.reader import RecordingReader
from zsd_replay.recording.recover import RecoverOutcome, RecoverReport, recover

__all__ = ["camera_message_count", "open_binary", "open_recording", "recover_file"]


def open_binary(path: Path, mode: str) -> BinaryIO:
    """``path`` opened in binary ``mode`` (``"rb"``, ``"wb"``); a failure is one ``ZsdError``."""
    try:
        return cast(BinaryIO, path.open(mode))
    except FileNotFoundError as err:
        raise ZsdError(f"{path}: no such file") from err
    except IsADirectoryError as err:
        raise ZsdError(f"{path}: is a directory") from err
    except OSError as err:
        raise ZsdError(f"{path}: cannot open: {err.strerror or err}") from err


@contextlib.contextmanager
def open_recording(
    path: Path, *, scan: bool = False, verify: bool = False
) -> Iterator[RecordingReader]:
    """A reader on the recording at ``path`` (``scan``, ``verify``: see ``RecordingReader``).

    Closed on exit.

    A ``RecordingError`` from opening it or from reading it inside the ``with`` block comes
    out as one ``RecordingError`` whose message starts with ``path`` (once: one that names
    it already passes unchanged).
    """
    with open_binary(path, "rb") as stream:
        try:
            yield RecordingReader(stream, scan=scan, verify=verify)
        except RecordingError as err:
            if str(err).startswith(f"{path}: "):
                raise
            raise RecordingError(f"{path}: {err}") from err


def camera_message_count(reader: RecordingReader, topic: str | None = None) -> int | None:
    """How many camera messages ``reader`` holds on ``topic`` (default: the camera topic).

    With no topic given, the first ``foxglove.CompressedImage`` topic counts when the
    default camera topic is absent; ``None`` when there is none (a progress bar's total).
    """
    wanted = topic or topics.CAMERA_IMAGE
    image = topics.SCHEMA_BY_TOPIC[topics.CAMERA_IMAGE]
    for ti in reader.summary().topics:
        if ti.topic == wanted or (topic is None and ti.schema_name == image):
            return ti.message_count
    return None


def recover_file(broken: Path, output: Path) -> RecoverReport:
    """``recover`` from the file ``broken`` into a new file ``output``.

    ``output`` must not be ``broken`` itself. It is written under a temporary name and
    renamed when whole (``atomic_binary``); when nothing could be read the temporary file
    is dropped instead, so that no empty or partial file is left behind and a file that
    was at ``output`` before stays as it was.
    """
    from zsd_replay.atomic import atomic_binary  # tempfile and random: not for `info`

    if output.exists() and output.resolve() == broken.resolve():
        raise RecordingError(f"{output}: the output must not be the damaged file itself")
    with open_binary(broken, "rb") as src:
        try:
            with atomic_binary(output) as dst:
                result = recover(src, dst)
                if result.outcome is RecoverOutcome.NOTHING_READ:
                    raise _NothingReadError(result)
        except _NothingReadError as nothing:
            return nothing.report
        except RecordingError as err:
            raise RecordingError(f"{broken}: {err}") from err
        except OSError as err:
            raise RecordingError(f"{output}: cannot write: {err}") from err
    return result


class _NothingReadError(Exception):
    """Drops the output of a recover that read nothing (the atomic write is not committed)."""

    def __init__(self, report: RecoverReport) -> None:
        super().__init__("nothing read")
        self.report = report
