"""Video frames from a file, a camera index or a stream URL, through ``cv2.VideoCapture``."""

from __future__ import annotations

import math
import re
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import cv2
import numpy as np
import numpy.typing as npt

from zsd_replay.errors import SourceError

__all__ = [
    "OPEN_TIMEOUT_S",
    "READ_TIMEOUT_S",
    "Frame",
    "FrameSource",
    "StreamClock",
    "VideoSource",
    "capture_timeouts",
    "declared_frame_count",
    "encode_jpeg",
    "is_stream_url",
    "open_capture",
]

_URL = re.compile(r"^[a-zA-Z][a-zA-Z0-9+.-]*://")

OPEN_TIMEOUT_S = 3.0
"""How long opening a stream URL may take, s (the recorder's camera waits as long).

OpenCV's own default is 30 s, and a program blocked in the open does not see Ctrl-C or
SIGTERM until it returns: a UDP stream that never started held ``detect`` for 30.5 s.
"""

READ_TIMEOUT_S = 2.0
"""How long a stream URL may give no frame before it is taken as ended, s (as the recorder).

A UDP stream has no end of its own: the sender just stops. With OpenCV's default (30 s)
``detect`` ran on 30 s after it, and the frames still in the decoder came out 30 s late.
"""


@dataclass(frozen=True, slots=True, eq=False)
class Frame:
    """One decoded frame (BGR) with its index and times in integer nanoseconds.

    ``log_time`` is its time on the source's timeline, the one the detector runs on (see
    ``VideoSource``); ``publish_time`` the device's own time for it, the same here.
    """

    index: int
    log_time: int
    publish_time: int
    image: npt.NDArray[np.uint8]


class FrameSource(Protocol):
    """Anything that yields frames in time order: a camera, a file, a simulator."""

    def frames(self) -> Iterator[Frame]:
        """The frames, in order, until the source ends."""
        ...


def is_stream_url(source: str) -> bool:
    """Whether ``source`` looks like ``rtsp://``, ``udp://``, ``http://``... rather than a path."""
    return bool(_URL.match(source))


def capture_timeouts(open_timeout_s: float, read_timeout_s: float) -> list[int]:
    """OpenCV's ``VideoCapture`` parameters that bound a stream's open and each read (ms)."""
    return [
        cv2.CAP_PROP_OPEN_TIMEOUT_MSEC,
        max(1, round(open_timeout_s * 1000)),
        cv2.CAP_PROP_READ_TIMEOUT_MSEC,
        max(1, round(read_timeout_s * 1000)),
    ]


def open_capture(
    source: str,
    *,
    open_timeout_s: float = OPEN_TIMEOUT_S,
    read_timeout_s: float = READ_TIMEOUT_S,
) -> cv2.VideoCapture:
    """Open a camera index (``"0"``), a stream URL or a video file; SourceError if it fails.

    A stream URL that gives nothing to open within ``open_timeout_s`` is given up, and one
    that gives no frame for ``read_timeout_s`` ends (its read fails).
    """
    if source.isdigit():
        cap = cv2.VideoCapture(int(source))
        what = f"camera {source}"
    elif is_stream_url(source):
        params = capture_timeouts(open_timeout_s, read_timeout_s)
        cap = cv2.VideoCapture(source, cv2.CAP_FFMPEG, params)
        if not cap.isOpened():
            cap.release()
            raise SourceError(
                f"stream {source}: cannot be opened as video within {open_timeout_s:g} s "
                "(nothing served there, or not video)"
            )
        return cap
    else:
        path = Path(source)
        if not path.exists():
            raise SourceError(f"{source}: no such file")
        if not path.is_file():
            raise SourceError(f"{source}: not a file")
        cap = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG)
        what = f"{source}"
    if not cap.isOpened():
        cap.release()
        raise SourceError(f"{what}: cannot be opened as video")
    return cap


class StreamClock:
    """A stream's frames on its own timeline: its presentation times, from ``start`` ns on.

    The detector's motion thresholds scale with the time between frames, so a frame's time
    must be when it was captured, as the sender's presentation time says, not when it was
    read: reads follow the network and the buffers (frames of an HTTP-served file came
    3-14 ms apart, 40 ms apart in the file; a UDP stream's in bursts). A presentation time
    that is not after the frame before's (none, a stream restarted, a timestamp that
    wrapped) is bridged by one nominal frame period (``period_ns``), or by the time between
    the two reads when that is longer (a sender down 10 s that restarts at 0 is a 10 s gap,
    not 40 ms: the detector must not compare frames 10 s apart as neighbours; review), and
    the times after it follow the stream's own again from there; so the timeline never goes
    back, and a gap in the presentation times (frames lost) stays a gap.
    """

    def __init__(self, start: int, period_ns: float) -> None:
        self._start = start
        self._period = max(1, round(period_ns))
        self._last: int | None = None
        self._offset: int | None = None  # timeline time minus presentation time, ns
        self._read: int | None = None  # when the frame before was read (monotonic ns)
        self.bridged = 0
        """Frames whose presentation time was missing or not after the frame before's."""

    def time(self, pts_ms: float, read_ns: int | None = None) -> int:
        """The timeline time (ns) of the next frame, from its presentation time in ms.

        ``pts_ms`` is OpenCV's ``CAP_PROP_POS_MSEC`` after the frame's read: negative, NaN
        or infinite means none. ``read_ns``: when it was read (a monotonic clock), for a
        bridge to be as long as the wait for the frame was.
        """
        pts = round(pts_ms * 1e6) if math.isfinite(pts_ms) and pts_ms >= 0.0 else None
        if self._last is None:
            t = self._start
        elif pts is not None and self._offset is not None and pts + self._offset > self._last:
            t = pts + self._offset
        else:
            waited = read_ns - self._read if read_ns is not None and self._read is not None else 0
            t = self._last + max(self._period, waited)
            self.bridged += 1
        self._read = read_ns
        if pts is not None:
            self._offset = t - pts
        self._last = t
        return t


class VideoSource:
    """Frames of a video file, camera or stream, with times the detector can run on.

    - A file: frame i at ``start_time`` + i / fps, so that the same file always gives the
      same times.
    - A stream URL: the stream's own presentation times (``StreamClock``), its first frame
      at ``start_time``; so a file's content gives the same results over HTTP or UDP as
      from the file. A stream that carries none (ffmpeg invents them at the nominal rate
      where it can: an MJPEG stream over HTTP is stamped at 25 fps whatever the camera's
      rate) is spaced at its nominal frame rate.
    - A camera device (an index): the host's monotonic clock when the frame is read. A
      device hands over a frame as it captures it, so that is its capture time up to the
      driver's latency, and it follows what the camera really does: a rate lowered for
      exposure in the dark, frames dropped. A nominal period would hide both, and OpenCV
      gives a device's own timestamps on some backends only, each on a clock of its own.
    """

    def __init__(
        self,
        source: str,
        *,
        start_time: int = 0,
        max_frames: int | None = None,
        open_timeout_s: float = OPEN_TIMEOUT_S,
        read_timeout_s: float = READ_TIMEOUT_S,
    ) -> None:
        self.source = source
        self.live = source.isdigit() or is_stream_url(source)
        self._cap = open_capture(
            source, open_timeout_s=open_timeout_s, read_timeout_s=read_timeout_s
        )
        fps = float(self._cap.get(cv2.CAP_PROP_FPS) or 0.0)
        self.fps = fps if 0.0 < fps < 1000.0 else 25.0
        self.width = int(self._cap.get(cv2.CAP_PROP_FRAME_WIDTH))
        self.height = int(self._cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
        declared = 0 if self.live else int(self._cap.get(cv2.CAP_PROP_FRAME_COUNT) or 0)
        self.declared_frames = max(declared, 0)
        """Frames the file's container says it holds (0: not known, or a live source)."""
        self.decoded_frames = 0
        self._start = start_time
        self._max = max_frames
        self._read_timeout = read_timeout_s

    def frames(self) -> Iterator[Frame]:
        """Decode frames until the source ends; a source that yields none is an error."""
        index = 0
        period = 1e9 / self.fps
        clock = StreamClock(self._start, period) if is_stream_url(self.source) else None
        try:
            while self._max is None or index < self._max:
                ok, image = self._cap.read()
                if not ok or image is None:
                    break
                if clock is not None:
                    pts_ms = float(self._cap.get(cv2.CAP_PROP_POS_MSEC))
                    log_time = clock.time(pts_ms, time.monotonic_ns())
                elif self.live:
                    log_time = time.monotonic_ns()
                else:
                    log_time = self._start + round(index * period)
                publish_time = log_time
                yield Frame(index, log_time, publish_time, np.asarray(image, np.uint8))
                index += 1
        finally:
            self._cap.release()
            self.decoded_frames = index
        if index == 0:
            raise SourceError(self._no_frame())

    def _no_frame(self) -> str:
        """What to say of a source that opened but gave no frame at all.

        Not an empty result: a detector that saw nothing has nothing to say of the truck.
        """
        if is_stream_url(self.source):
            # Seen: an MP4 with its index at the end, over HTTP (the reader cannot seek).
            return (
                f"stream {self.source}: opened, but no frame could be decoded from it (none "
                f"came within {self._read_timeout:g} s, or it is a file that cannot be "
                "streamed, such as an MP4 with its index at the end: ffmpeg -movflags "
                "+faststart puts it first)"
            )
        if self.live:
            return f"camera {self.source}: opened, but gave no frame"
        return f"{self.source}: no frame could be decoded (corrupt or not video)"

    @property
    def cut_short(self) -> str:
        """Why the file seems cut short ("": it does not): far fewer frames than declared.

        A container's count can be off by a frame or two; a file cut off in a copy, or a
        recorder killed, decodes what it holds and stops, without an error of its own.
        """
        declared, decoded = self.declared_frames, self.decoded_frames
        if self.live or not declared or (self._max is not None and decoded >= self._max):
            return ""
        if decoded >= declared - max(2, declared // 50):
            return ""
        return (
            f"{decoded} of the {declared} frames its container declares could be decoded: "
            "the file is cut short or damaged"
        )

    def close(self) -> None:
        """Release the capture."""
        self._cap.release()


def declared_frame_count(source: str) -> int | None:
    """The frames a video file's container declares (None: a live source, or not known)."""
    if source.isdigit() or is_stream_url(source):
        return None
    cap = cv2.VideoCapture(source)
    try:
        count = int(cap.get(cv2.CAP_PROP_FRAME_COUNT) or 0) if cap.isOpened() else 0
    finally:
        cap.release()
    return count if count > 0 else None


def encode_jpeg(image: npt.NDArray[np.uint8], quality: int) -> bytes:
    """Encode a BGR or gray frame as JPEG at ``quality`` (1..100)."""
    ok, data = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:
        raise SourceError(f"cannot encode a {image.shape!r} frame as JPEG")
    return bytes(data.tobytes())
