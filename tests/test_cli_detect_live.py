"""``detect`` on live sources: real ffmpeg streams on 127.0.0.1, run as a user would."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from tests.streams import (
    free_udp_port,
    http_folder,
    make_mp4_clip,
    make_ts_clip,
    send_udp,
    udp_bound,
    wait_for,
)

# Generous for a loaded 2-core machine: the run itself is a few seconds, OpenCV's own
# default (30 s without an answer) is what these bounds tell apart.
RUN_TIMEOUT = 20.0


@contextmanager
def detect(*args: str) -> Iterator[subprocess.Popen[str]]:
    """``zsd-replay detect ARGS`` running; killed on the way out whatever happened."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "zsd_replay", "detect", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # Ctrl-C as on a terminal, also when the tests run in the background (a shell's
        # background job inherits SIGINT ignored, and Python then never sees it).
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        yield proc
    finally:
        proc.kill()
        proc.communicate()


def _one_error_line(stderr: str, *needles: str) -> None:
    assert stderr.count("\n") == 1 and "Traceback" not in stderr, stderr
    for needle in needles:
        assert needle in stderr, stderr


def test_a_stream_that_never_starts_fails_in_one_line_within_the_open_timeout() -> None:
    url = f"udp://127.0.0.1:{free_udp_port()}"
    with detect(url) as proc:
        _out, err = proc.communicate(timeout=RUN_TIMEOUT)  # OpenCV alone waited 30.5 s
    assert proc.returncode == 1
    _one_error_line(err, url, "cannot be opened as video within 3 s")


@pytest.mark.parametrize(
    ("sig", "code", "said"),
    [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")],
    ids=["ctrl-c", "sigterm"],
)
def test_a_signal_stops_a_detect_waiting_for_a_stream(sig: int, code: int, said: str) -> None:
    port = free_udp_port()
    with detect(f"udp://127.0.0.1:{port}") as proc:
        wait_for(lambda: udp_bound(port), RUN_TIMEOUT, "detect listening")  # in the open
        proc.send_signal(sig)
        _out, err = proc.communicate(timeout=RUN_TIMEOUT)  # it took effect 28 s later
    assert proc.returncode == code
    assert err == f"zsd-replay: {said}\n"


@pytest.fixture(scope="module")
def ts_clip(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """2 s of ffmpeg's test pattern, 50 frames, as H.264 in MPEG-TS."""
    return make_ts_clip(tmp_path_factory.mktemp("clips") / "clip.ts", seconds=2)


def test_a_udp_stream_that_ends_ends_detect_within_the_read_timeout(ts_clip: Path) -> None:
    port = free_udp_port()
    with detect(f"udp://127.0.0.1:{port}", "--open-timeout", "10", "--json") as proc:
        wait_for(lambda: udp_bound(port), RUN_TIMEOUT, "detect listening")
        send_udp(ts_clip, port)
        # A UDP stream just stops; with OpenCV's default, detect ran on 30 s after it.
        out, err = proc.communicate(timeout=RUN_TIMEOUT)
    assert proc.returncode == 0, err
    lines = out.splitlines()
    # The result is the frames received: all of them, the last ones out of the decoder too.
    assert len(lines) == 50 and [json.loads(x)["frame"] for x in lines] == list(range(50))
    assert json.loads(err)["frames"] == 50


def _lines(path: Path) -> list[dict[str, object]]:
    return [json.loads(x) for x in path.read_text().splitlines()]


def _run_detect(source: str, out: Path) -> dict[str, object]:
    proc = subprocess.run(
        [sys.executable, "-m", "zsd_replay", "detect", source, "--jsonl", str(out), "--json"],
        capture_output=True, text=True, timeout=RUN_TIMEOUT,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    summary: dict[str, object] = json.loads(proc.stdout)
    return summary


def _same_results(a: Path, b: Path) -> None:
    """The same thresholds and states, frame by frame, at the same times."""
    first, second = _lines(a), _lines(b)
    assert [r["thresholds"] for r in first] == [r["thresholds"] for r in second]
    assert [(r["state"], r["reason"]) for r in first] == [(r["state"], r["reason"]) for r in second]
    assert [r["log_time"] for r in first] == [r["log_time"] for r in second]


def test_a_file_over_http_gives_the_results_of_the_file(tmp_path: Path) -> None:
    # Its frames came 3-14 ms apart (read as fast as HTTP gave them), 40 ms in the file:
    # the mean threshold fell from 1.025 px to 0.09 px and 36 of 100 frames read moving.
    clip = make_mp4_clip(tmp_path / "clip.mp4", seconds=2)
    from_file = _run_detect(str(clip), tmp_path / "file.jsonl")
    with http_folder(tmp_path) as base:
        over_http = _run_detect(f"{base}/clip.mp4", tmp_path / "http.jsonl")
    assert over_http["frames"] == from_file["frames"] == 50
    _same_results(tmp_path / "file.jsonl", tmp_path / "http.jsonl")
    assert over_http["digest"] == from_file["digest"]


def test_a_udp_stream_gives_the_results_of_the_file_it_streams(
    tmp_path: Path, ts_clip: Path
) -> None:
    # Read times 9-80 ms apart made the mean threshold 0.22-1.58 px, and a frame_gap.
    from_file = _run_detect(str(ts_clip), tmp_path / "file.jsonl")
    port = free_udp_port()
    out = tmp_path / "udp.jsonl"
    url = f"udp://127.0.0.1:{port}"
    with detect(url, "--open-timeout", "10", "--jsonl", str(out), "--json") as proc:
        wait_for(lambda: udp_bound(port), RUN_TIMEOUT, "detect listening")
        send_udp(ts_clip, port)  # as it is: the same coded frames and presentation times
        summary, err = proc.communicate(timeout=RUN_TIMEOUT)
    assert proc.returncode == 0, err
    assert len(_lines(out)) == from_file["frames"] == 50
    _same_results(tmp_path / "file.jsonl", out)
    assert json.loads(summary)["digest"] == from_file["digest"]


def test_a_stream_that_gives_no_frame_is_an_error_in_one_line(tmp_path: Path) -> None:
    # An MP4 with its index at the end, over HTTP: it opens, and no frame can be decoded.
    # It gave "frames": 0 and exit 0, said nowhere.
    make_mp4_clip(tmp_path / "moov-last.mp4", seconds=2, faststart=False, pattern="testsrc2")
    with http_folder(tmp_path) as base:
        url = f"{base}/moov-last.mp4"
        proc = subprocess.run(
            [sys.executable, "-m", "zsd_replay", "detect", url, "--jsonl", "-", "--json"],
            capture_output=True, text=True, timeout=RUN_TIMEOUT,
        )  # fmt: skip
    assert proc.returncode == 1 and proc.stdout == ""
    _one_error_line(proc.stderr, url, "no frame could be decoded", "-movflags +faststart")


def test_an_output_that_cannot_be_written_is_said_before_the_stream_is_waited_for(
    tmp_path: Path,
) -> None:
    # It was never said: the stream's open timed out first, and its error was the one line.
    url = f"udp://127.0.0.1:{free_udp_port()}"
    jsonl = tmp_path / "nodir" / "x.jsonl"
    with detect(url, "--jsonl", str(jsonl), "--open-timeout", "60") as proc:
        _out, err = proc.communicate(timeout=RUN_TIMEOUT)  # well before the open's 60 s
    assert proc.returncode == 1
    _one_error_line(err, str(jsonl), "cannot write: no such folder")
    assert not (tmp_path / "nodir").exists()
