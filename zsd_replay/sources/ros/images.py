"""ROS camera images to what a recording holds: JPEG or PNG bytes, and raw pixels to BGR."""

from __future__ import annotations

from types import MappingProxyType

import cv2
import numpy as np
import numpy.typing as npt

from zsd_replay.errors import SourceError

__all__ = ["RAW_ENCODINGS", "compressed_format", "raw_to_bgr"]

_JPEG_MAGIC = b"\xff\xd8\xff"
_PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

# ROS names a Bayer pattern by its first row from the top-left pixel; OpenCV by the second
# row's middle pair, so ROS's rggb is OpenCV's BG (as cv_bridge maps them).
_BAYER = {
    "bayer_rggb8": cv2.COLOR_BayerBG2BGR,
    "bayer_bggr8": cv2.COLOR_BayerRG2BGR,
    "bayer_gbrg8": cv2.COLOR_BayerGR2BGR,
    "bayer_grbg8": cv2.COLOR_BayerGB2BGR,
}
# Encoding -> (channels, bytes per channel).
_LAYOUT = {
    "mono8": (1, 1),
    "8UC1": (1, 1),
    "mono16": (1, 2),
    "16UC1": (1, 2),
    "bgr8": (3, 1),
    "8UC3": (3, 1),
    "rgb8": (3, 1),
    "bgra8": (4, 1),
    "rgba8": (4, 1),
    **{name: (1, 1) for name in _BAYER},
}
RAW_ENCODINGS = MappingProxyType(_LAYOUT)
"""The ``sensor_msgs/msg/Image`` encodings read, with (channels, bytes per channel)."""


def compressed_format(data: bytes, declared: str, *, topic: str = "") -> str:
    """``"jpeg"`` or ``"png"`` for a ``sensor_msgs/msg/CompressedImage``, by its bytes.

    The bytes decide, not ``format``: image_transport writes ``"bgr8; jpeg compressed bgr8"``
    and drivers write anything. Raises ``SourceError`` for anything else.
    """
    if data.startswith(_JPEG_MAGIC):
        return "jpeg"
    if data.startswith(_PNG_MAGIC):
        return "png"
    raise SourceError(
        f"{topic}: a CompressedImage with format {declared!r} is neither JPEG nor PNG "
        f"(starts {data[:4].hex() or 'empty'}); only JPEG and PNG frames are read"
    )


def raw_to_bgr(
    data: bytes | npt.NDArray[np.uint8],
    *,
    encoding: str,
    width: int,
    height: int,
    step: int,
    is_bigendian: bool = False,
    topic: str = "",
) -> npt.NDArray[np.uint8]:
    """The BGR image of a ``sensor_msgs/msg/Image`` (8-bit; ``mono16`` keeps its top byte)."""
    layout = _LAYOUT.get(encoding)
    if layout is None:
        raise SourceError(
            f"{topic}: image encoding {encoding!r} is not read (read: {', '.join(_LAYOUT)})"
        )
    channels, depth = layout
    row = width * channels * depth
    buf = np.frombuffer(data, np.uint8) if isinstance(data, bytes) else np.asarray(data, np.uint8)
    if width <= 0 or height <= 0 or step < row or buf.size < step * (height - 1) + row:
        raise SourceError(
            f"{topic}: a {width}x{height} {encoding} image with step {step} needs "
            f"{step * max(height - 1, 0) + row} bytes, has {buf.size}"
        )
    if buf.size < step * height:
        # The last row may stop at its pixels rather than at the stride.
        buf = np.concatenate([buf, np.zeros(step * height - buf.size, np.uint8)])
    rows = buf[: step * height].reshape(height, step)[:, :row]
    if depth == 2:
        words = np.ascontiguousarray(rows).view(">u2" if is_bigendian else "<u2")
        gray = (words >> 8).astype(np.uint8)
        return np.asarray(cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR), np.uint8)
    pixels = np.ascontiguousarray(rows.reshape(height, width, channels))
    if encoding in _BAYER:
        return np.asarray(cv2.cvtColor(pixels[:, :, 0], _BAYER[encoding]), np.uint8)
    if channels == 1:
        return np.asarray(cv2.cvtColor(pixels[:, :, 0], cv2.COLOR_GRAY2BGR), np.uint8)
    if encoding == "rgb8":
        return np.asarray(cv2.cvtColor(pixels, cv2.COLOR_RGB2BGR), np.uint8)
    if encoding == "bgra8":
        return np.asarray(cv2.cvtColor(pixels, cv2.COLOR_BGRA2BGR), np.uint8)
    if encoding == "rgba8":
        return np.asarray(cv2.cvtColor(pixels, cv2.COLOR_RGBA2BGR), np.uint8)
    return pixels
