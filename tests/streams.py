"""Real video streams on 127.0.0.1 for the tests: free ports, and whether a port is listened on."""

from __future__ import annotations

import functools
import http.server
import socket
import subprocess
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

FFMPEG = "/usr/bin/ffmpeg"


def free_udp_port() -> int:
    """A UDP port on 127.0.0.1 that nothing is bound to now."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def udp_bound(port: int) -> bool:
    """Whether a socket is bound to UDP ``port`` (from /proc: no socket of ours takes it)."""
    for table in ("/proc/net/udp", "/proc/net/udp6"):
        try:
            with open(table, encoding="ascii") as lines:
                next(lines)
                for line in lines:
                    local = line.split()[1]  # ADDRESS:PORT, both in hex
                    if int(local.rsplit(":", 1)[1], 16) == port:
                        return True
        except FileNotFoundError:
            continue
    return False


def wait_for(condition: Callable[[], bool], timeout: float, what: str) -> None:
    """Poll ``condition`` until it holds; fail the test naming ``what`` after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, f"{what}: not within {timeout} s"
        time.sleep(0.02)


def make_ts_clip(path: Path, *, seconds: float, size: str = "352x288", fps: int = 25) -> Path:
    """An H.264 MPEG-TS clip of ffmpeg's test pattern (B-frames, a key frame a second)."""
    subprocess.run(
        [FFMPEG, "-loglevel", "error", "-y", "-f", "lavfi", "-i",
         f"testsrc=size={size}:rate={fps}", "-t", str(seconds), "-c:v", "libx264",
         "-pix_fmt", "yuv420p", "-g", str(fps), "-f", "mpegts", str(path)],
        check=True, timeout=60,
    )  # fmt: skip
    return path


def send_udp(clip: Path, port: int) -> None:
    """Stream ``clip`` as it is to udp://127.0.0.1:``port`` in real time, and return at its end."""
    sender = subprocess.Popen(
        [FFMPEG, "-loglevel", "error", "-re", "-i", str(clip), "-c", "copy",
         "-f", "mpegts", f"udp://127.0.0.1:{port}?pkt_size=1316"],
    )  # fmt: skip
    try:
        assert sender.wait(60) == 0
    finally:
        sender.kill()
        sender.wait()


def make_mp4_clip(
    path: Path, *, seconds: float, faststart: bool = True, pattern: str = "testsrc"
) -> Path:
    """An H.264 MP4 of ffmpeg's test ``pattern``, 352x288 at 25 fps; ``faststart``: index first.

    Without faststart the index (``moov``) is at the end, which a reader that cannot seek
    (a stream over HTTP) reaches only when the file is small enough to be held whole
    (``testsrc2``'s 2 s, 90 KB, is not).
    """
    subprocess.run(
        [FFMPEG, "-loglevel", "error", "-y", "-f", "lavfi", "-i",
         f"{pattern}=size=352x288:rate=25", "-t", str(seconds), "-pix_fmt", "yuv420p",
         *(["-movflags", "+faststart"] if faststart else []), str(path)],
        check=True, timeout=60,
    )  # fmt: skip
    return path


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format: str, *args: object) -> None:
        pass


@contextmanager
def http_folder(folder: Path) -> Iterator[str]:
    """Serve ``folder`` over HTTP on 127.0.0.1 (a free port); yields its base URL."""
    handler = functools.partial(_QuietHandler, directory=str(folder))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}"
    finally:
        server.shutdown()
        server.server_close()
        thread.join(10)
