"""One folder, one recorder: a second is refused before it touches the first one's segment."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import pytest

from tests.recorder.conftest import GeneratedCamera
from zsd_replay.errors import RecordingError
from zsd_replay.recorder import Recorder, RecorderConfig
from zsd_replay.recording import RecordingReader


def test_a_second_recorder_in_the_same_folder_is_refused_and_the_first_loses_nothing(
    tmp_path: Path,
) -> None:
    # Before, the second took the first's open segment for a crash's and "recovered" it
    # from under the writer: the first lost all it wrote after that and failed.
    stop = threading.Event()
    first = Recorder(RecorderConfig(tmp_path, segment_seconds=60.0), camera=GeneratedCamera)
    done: dict[str, object] = {}
    worker = threading.Thread(target=lambda: done.update(result=first.run(stop)))
    worker.start()
    deadline = time.monotonic() + 20
    while not list(tmp_path.glob("*.open")) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert list(tmp_path.glob("*.open")), "the first recorder never opened a segment"
    second = Recorder(RecorderConfig(tmp_path, duration_s=0.5), camera=GeneratedCamera)
    with pytest.raises(RecordingError, match="another recorder is writing into it"):
        second.run(threading.Event())
    time.sleep(0.5)
    stop.set()
    worker.join(timeout=30)
    result = done["result"]
    (segment,) = result.segments  # type: ignore[attr-defined]
    report = RecordingReader(segment.open("rb")).report
    assert report.complete and result.stats.frames_recorded > 10  # type: ignore[attr-defined]
    # The lock goes with the process: a recorder after the first may write there again.
    third = Recorder(RecorderConfig(tmp_path, duration_s=0.3), camera=GeneratedCamera)
    assert third.run(threading.Event()).segments
