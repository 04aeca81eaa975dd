"""kill -9 of a real ``zsd-replay record`` process mid-segment: every flushed chunk comes back."""

from __future__ import annotations

import io
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

from click.testing import CliRunner

from tests.recorder.conftest import GeneratedCamera
from tests.recording.test_recover import _rerun, rerun_env  # noqa: F401  (fixture)
from zsd_replay.cli import main
from zsd_replay.recorder import Recorder, RecorderConfig
from zsd_replay.recording import RecordingReader, topics

ROOT = Path(__file__).resolve().parents[2]


def _chunks(path: Path) -> int:
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        return 0
    if len(data) < 64:
        return 0
    return RecordingReader(io.BytesIO(data), scan=True).report.chunks_read


def test_kill_9_mid_segment_loses_at_most_the_open_chunk(
    tmp_path: Path,
    clip: Path,
    rerun_env: dict[str, str],  # noqa: F811
) -> None:
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "zsd_replay", "record", "--camera", str(clip),
         "--can-interface", "virtual", "--can-channel", "kill9", "--simulate-ecu-kmh", "25",
         "--vehicle-id", "k9", "-o", str(out)],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 30
        while True:
            opened = list(out.glob("*.mcap.open"))
            if opened and _chunks(opened[0]) >= 3:
                break
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "the recorder wrote no chunks"
            time.sleep(0.05)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)
    finally:
        proc.kill()
    assert proc.returncode == -signal.SIGKILL
    left = opened[0]
    scan = RecordingReader(left.open("rb"), scan=True).report
    assert not scan.complete and not scan.data_section_closed
    assert scan.chunks_read >= 3 and scan.chunks_lost <= 1  # only the chunk being written

    fixed = tmp_path / "fixed.mcap"
    cli = CliRunner().invoke(main, ["recover", str(left), "-o", str(fixed)])
    assert cli.exit_code in (0, 3), cli.output
    reader = RecordingReader(fixed.open("rb"))
    assert reader.report.complete
    counts = {t.topic: t.message_count for t in reader.summary().topics}
    assert sum(counts.values()) == scan.messages_recovered
    assert counts[topics.CAMERA_IMAGE] > 0 and counts[topics.CAN_RAW] > 0
    assert counts[topics.VEHICLE_SPEED] > 0
    speeds = {m.message.speed_kmh for m in reader.messages([topics.VEHICLE_SPEED])}
    assert speeds == {25.0}
    check = _rerun(rerun_env, "mcap", "check", str(fixed))
    assert check.returncode == 0, check.stdout + check.stderr

    # The next start finishes the crash-left segment itself.
    result = Recorder(
        RecorderConfig(out, vehicle_id="k9", duration_s=0.3), camera=GeneratedCamera
    ).run(threading.Event())
    assert not list(out.glob("*.open"))
    [note] = result.recovered
    assert note.open_path == left and note.path.name == left.name.removesuffix(".open")
    assert note.messages == scan.messages_recovered


def test_sigterm_and_sigint_close_the_segment_cleanly(tmp_path: Path, clip: Path) -> None:
    """A stop signal finishes the open segment: summary written, marker gone, exit 0."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    for sig in (signal.SIGTERM, signal.SIGINT):
        out = tmp_path / sig.name
        proc = subprocess.Popen(
            [sys.executable, "-m", "zsd_replay", "record", "--camera", str(clip),
             "--can-interface", "virtual", "--can-channel", f"stop-{sig.name}",
             "--simulate-ecu-kmh", "12", "--vehicle-id", "stop", "-o", str(out)],
            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        )  # fmt: skip
        try:
            deadline = time.monotonic() + 30
            while not any(_chunks(p) >= 1 for p in out.glob("*.mcap.open")):
                assert proc.poll() is None, proc.communicate()
                assert time.monotonic() < deadline, "the recorder wrote no chunks"
                time.sleep(0.05)
            proc.send_signal(sig)
            _, err = proc.communicate(timeout=20)
        finally:
            proc.kill()
        assert proc.returncode == 0, err
        assert b"Traceback" not in err
        assert not list(out.glob("*.open")), "the open marker must be gone"
        segments = sorted(out.glob("*.mcap"))
        assert segments
        reader = RecordingReader(segments[-1].open("rb"))
        assert reader.report.complete  # finished: summary and footer
        counts = {t.topic: t.message_count for t in reader.summary().topics}
        assert counts[topics.CAMERA_IMAGE] > 0 and counts[topics.VEHICLE_SPEED] > 0


def test_sigusr1_to_a_real_record_process_writes_an_event_segment(
    tmp_path: Path, clip: Path
) -> None:
    """Snapshot mode: nothing is written until SIGUSR1; then the last seconds and the next."""
    out = tmp_path / "snap"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "zsd_replay", "record", "--camera", str(clip),
         "--can-interface", "virtual", "--can-channel", "usr1", "--simulate-ecu-kmh", "5",
         "--snapshot-before", "0.6", "--snapshot-after", "0.3", "--vehicle-id", "usr1",
         "-o", str(out)],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 30
        while not out.exists():  # the handlers are in place before the output is made
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "the recorder did not start"
            time.sleep(0.05)
        time.sleep(1.0)  # let the ring buffer fill with the last 0.6 s
        assert not list(out.glob("*.mcap")), "snapshot mode writes nothing before a trigger"
        proc.send_signal(signal.SIGUSR1)
        while not [p for p in out.glob("*_event.mcap")]:
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "no event segment after SIGUSR1"
            time.sleep(0.05)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=20)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    (event,) = out.glob("*_event.mcap")
    reader = RecordingReader(event.open("rb"))
    assert reader.report.complete
    times = reader.log_times()
    frames = times[topics.CAMERA_IMAGE]
    assert len(frames) >= 10  # about 0.9 s at 25 fps
    span_s = (int(frames[-1]) - int(frames[0])) / 1e9
    assert 0.5 <= span_s <= 1.5


def test_sigusr1_while_record_starts_up_does_not_kill_it(tmp_path: Path, clip: Path) -> None:
    """A snapshot trigger sent while the recorder is still importing (its handler is not in
    place yet) is dropped, not the recorder: SIGUSR1's default action would end it."""
    out = tmp_path / "early"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "zsd_replay", "record", "--camera", str(clip),
         "--snapshot-before", "0.5", "--vehicle-id", "early", "-o", str(out)],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
    )  # fmt: skip
    sent = 0
    try:
        # The interpreter has started and runs our code (the signal before that still has
        # its default action: a window of the interpreter's own start-up, not ours); the
        # imports after it take most of a second.
        time.sleep(0.3)
        deadline = time.monotonic() + 30
        while not out.exists():  # every 20 ms until the recorder runs
            assert proc.poll() is None, (sent, proc.communicate())
            assert time.monotonic() < deadline, "the recorder did not start"
            proc.send_signal(signal.SIGUSR1)
            sent += 1
            time.sleep(0.02)
        assert proc.poll() is None, proc.communicate()
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=20)
    finally:
        proc.kill()
    assert sent >= 2, "the signals must have come before the recorder ran"
    assert proc.returncode == 0, err
