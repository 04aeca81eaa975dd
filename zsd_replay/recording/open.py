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

__all__ = ["camera_message_count", "open_binary", "open_recording"]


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
def open_recording(path: Path) -> Iterator[RecordingReader]:
    """A reader on the recording at ``path``, closed on exit.

    A ``RecordingError`` from opening it or from reading it inside the ``with`` block comes
    out as one ``RecordingError`` whose message starts with ``path``.
    """
    with open_binary(path, "rb") as stream:
        try:
            yield RecordingReader(stream)
        except RecordingError as err:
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
