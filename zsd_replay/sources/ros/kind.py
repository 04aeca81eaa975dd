"""Whether a path is a ROS bag: by suffix, folder and MCAP header, with the standard library only.

Every command asks this before it opens its input, ``info`` and ``--help`` too, so it must
not bring in rosbags, cv2 or python-can (see ``tests/test_cli_startup.py``).
"""

from __future__ import annotations

import os
import struct
from pathlib import Path

__all__ = ["BAG_FORMATS", "ROS_PROFILES", "is_bag", "is_ros_bag", "mcap_profile"]

BAG_FORMATS = {
    ".bag": "ROS 1 bag",
    ".mcap": "rosbag2 MCAP",
    ".db3": "rosbag2 SQLite",
}
"""Bag file suffixes read, with the format each names (a rosbag2 directory is read too)."""

_MCAP_MAGIC = b"\x89MCAP0\r\n"
_MCAP_HEADER_OP = 0x01
ROS_PROFILES = frozenset({"ros1", "ros2"})
"""MCAP header profiles of a ROS bag (ours name none)."""


def is_bag(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` names a bag: a ``.bag``/``.mcap``/``.db3`` file or a rosbag2 folder."""
    p = Path(path)
    if p.is_dir():
        return (p / "metadata.yaml").is_file()
    return p.suffix.lower() in BAG_FORMATS


def mcap_profile(path: str | os.PathLike[str]) -> str | None:
    """The profile an MCAP file's header names (``"ros2"`` for rosbag2, ``""`` for ours).

    None when ``path`` does not start with an MCAP header.
    """
    try:
        with open(path, "rb") as stream:
            head = stream.read(8 + 1 + 8 + 4)
            if len(head) < 21 or head[:8] != _MCAP_MAGIC or head[8] != _MCAP_HEADER_OP:
                return None
            (length,) = struct.unpack_from("<I", head, 17)
            return stream.read(length).decode("utf-8", "replace")
    except OSError:
        return None


def is_ros_bag(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` is a ROS bag rather than one of our recordings.

    A ``.bag`` or ``.db3`` file or a rosbag2 folder is; an MCAP file is when its header
    names a ROS profile (rosbag2 and mcap-ros2-support write ``ros2``; we write none).
    """
    p = Path(path)
    if p.is_dir():
        return (p / "metadata.yaml").is_file()
    if p.suffix.lower() in (".bag", ".db3"):
        return True
    return mcap_profile(p) in ROS_PROFILES
