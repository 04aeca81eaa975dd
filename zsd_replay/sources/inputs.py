"""Open any input a command reads by path: one of our recordings, or a ROS bag through its import.

The one seam between the recording layer (``recording.open.open_recording``, which knows
only our files) and the bag readers here: every command and worker that starts from a file
name opens it with :func:`open_input`. A bag's readers (rosbags, cv2, python-can) are only
imported when a bag is given.
"""

from __future__ import annotations

import contextlib
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import BinaryIO, cast

from zsd_replay.errors import RecordingError, SourceError
from zsd_replay.recording.open import open_recording
from zsd_replay.recording.reader import RecordingReader
from zsd_replay.sources.ros.kind import is_ros_bag

__all__ = ["open_input", "with_bag_channels"]


@contextlib.contextmanager
def open_input(
    path: Path,
    *,
    scan: bool = False,
    verify: bool = False,
    topic_map: Path | None = None,
    camera_topic: str | None = None,
) -> Iterator[RecordingReader]:
    """A reader on the recording or ROS bag at ``path``, closed on exit.

    A recording opens as ``recording.open.open_recording`` does (``scan``: read record by
    record; ``verify``: check every chunk first, and so when one is damaged). A bag (ROS 1
    ``.bag``, rosbag2 MCAP, ``.db3`` or folder) is imported into a temporary recording with
    the ``topic_map`` TOML and ``camera_topic``, so it reads exactly as its import would;
    ``scan`` and ``verify`` do not apply (the import reads it whole).
    A ``RecordingError`` inside the block names ``path`` once, as for a recording.
    """
    if not is_ros_bag(path):
        if topic_map is not None:
            raise SourceError(f"{path}: --topic-map is for ROS bags")
        with open_recording(path, scan=scan, verify=verify) as reader:
            yield reader
        return
    from zsd_replay.sources.bag_importer import open_bag
    from zsd_replay.sources.ros.topic_map import load_topic_map

    mapping = load_topic_map(topic_map) if topic_map is not None else None
    with open_bag(path, topic_map=mapping, camera_topic=camera_topic) as reader:
        try:
            yield reader
        except RecordingError as err:
            if str(err).startswith(f"{path}: "):
                raise
            raise RecordingError(f"{path}: {err}") from err


@contextlib.contextmanager
def with_bag_channels(
    out: BinaryIO,
    bag: Path,
    *,
    topic_map: Path | None = None,
    camera_topic: str | None = None,
) -> Iterator[BinaryIO]:
    """A temporary stream for results that, once the block ends well, go to ``out`` with the bag.

    ``replay --copy-inputs`` on a bag: the results MCAP is written to the stream, then
    copied to ``out`` with every channel of ``bag`` added as it is (``add_bag_channels``),
    so one file holds the ROS camera, our overlays and the states. On an error, ``out``
    gets nothing.
    """
    from zsd_replay.sources.bag_importer import add_bag_channels
    from zsd_replay.sources.ros.topic_map import load_topic_map

    mapping = load_topic_map(topic_map) if topic_map is not None else None
    with tempfile.TemporaryFile(prefix="zsd-results-") as results:
        yield cast(BinaryIO, results)
        results.seek(0)
        add_bag_channels(
            cast(BinaryIO, results), bag, out, topic_map=mapping, camera_topic=camera_topic
        )
