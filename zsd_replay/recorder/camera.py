"""Cameras for the recorder: a Protocol, and the OpenCV one (device, stream URL or file)."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import cv2
import numpy as np
import numpy.typing as npt

from zsd_replay.errors import SourceError
from zsd_replay.sources.video import (
    OPEN_TIMEOUT_S,
    READ_TIMEOUT_S,
    capture_timeouts,
    encode_jpeg,
    is_stream_url,
)

__all__ = ["Camera", "CameraFrame", "CameraOpener", "CvCamera", "encode_jpeg"]

_JPEG_SOI = b"\xff\xd8"
_MJPG = int.from_bytes(b"MJPG", "little")


@dataclass(frozen=True, slots=True, eq=False)
class CameraFrame:
    """One frame as the camera gave it: decoded (BGR) or already JPEG, and its device time.

    Exactly one of ``image`` and ``jpeg`` is set. ``device_time`` is the camera's own time
    in ns (a stream's or file's presentation time), None where it gives none.
    """

    image: npt.NDArray[np.uint8] | None
    jpeg: bytes | None
    device_time: int | None


class Camera(Protocol):
    """An open camera: frames one at a time, until it is lost or ends."""

    name: str
    width: int
    height: int

    def read(self) -> CameraFrame | None:
        """Return the next frame, or None when the camera gave none (lost, timed out, ended)."""
        ...

    def close(self) -> None:
        """Release the device."""
        ...


CameraOpener = Callable[[], Camera]
"""Opens (or reopens) the camera; raises ``SourceError`` when it cannot."""


class CvCamera:
    """A ``cv2.VideoCapture`` camera: a device index, an RTSP/UDP/HTTP URL or a video file.

    Opening and reading a stream time out (``open_timeout_s``, ``read_timeout_s``) instead of
    hanging on a URL nobody serves. A file is played at its frame rate, as a camera would
    deliver it, and ends (``read`` gives None) at its last frame. An MJPEG source is passed
    through without re-encoding when ``passthrough`` is set.
    """

    def __init__(
        self,
        source: str,
        *,
        open_timeout_s: float = OPEN_TIMEOUT_S,
        read_timeout_s: float = READ_TIMEOUT_S,
        passthrough: bool = True,
    ) -> None:
        self.name = source
        params = capture_timeouts(open_timeout_s, read_timeout_s)
        self._file = False
        if source.isdigit():
            cap = cv2.VideoCapture(int(source))
            what = f"camera {source}"
        elif is_stream_url(source):
            cap = cv2.VideoCapture(source, cv2.CAP_FFMPEG, params)
            what = f"stream {source}"
        else:
            path = Path(source)
            if not path.is_file():
                raise SourceError(f"camera {source!r}: no such file or device")
            cap = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG, params)
            what = f"video file {source!r}"
            self._file = True
        if not cap.isOpened():
            cap.release()
            raise SourceError(f"{what}: cannot be opened as video (no stream, device or codec)")
        self._cap = cap
        self.width = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH))
        self.height = int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
        fps = float(cap.get(cv2.CAP_PROP_FPS) or 0.0)
        self.fps = fps if 0.0 < fps < 1000.0 else 25.0
        self._raw = False
        if passthrough and int(cap.get(cv2.CAP_PROP_FOURCC)) == _MJPG:
            self._raw = bool(cap.set(cv2.CAP_PROP_FORMAT, -1))
        self._index = 0
        self._start = time.monotonic()

    def read(self) -> CameraFrame | None:
        """Return the next frame (a file waits for its due time), None at the end or on loss."""
        if self._file:
            wait = self._start + self._index / self.fps - time.monotonic()
            if wait > 0:
                time.sleep(wait)
        ok, data = self._cap.read()
        if not ok or data is None:
            return None
        self._index += 1
        pos_ms = float(self._cap.get(cv2.CAP_PROP_POS_MSEC))
        device_time = round(pos_ms * 1e6) if pos_ms >= 0 else None
        if self._raw:
            payload = bytes(np.asarray(data, np.uint8).tobytes())
            if payload.startswith(_JPEG_SOI):
                return CameraFrame(None, payload, device_time)
            image = cv2.imdecode(np.frombuffer(payload, np.uint8), cv2.IMREAD_COLOR)
            if image is None:
                # A corrupt frame from a live stream is a bad frame, not a lost camera: kept
                # as it came (replay and the live detector call it bad_frame), and the
                # stream goes on. Taken for a loss, each cost a reconnect (1 s of video).
                return CameraFrame(None, payload, device_time)
            return CameraFrame(np.asarray(image, np.uint8), None, device_time)
        return CameraFrame(np.asarray(data, np.uint8), None, device_time)

    def close(self) -> None:
        """Release the capture."""
        self._cap.release()
