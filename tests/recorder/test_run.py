"""The recorder as ``record`` wires it: options, the bus, the simulated ECU and the signals."""

from __future__ import annotations

import os
import signal
import subprocess
import threading
import time
from pathlib import Path

import pytest

from tests.recorder.conftest import FFMPEG, read_all
from zsd_replay.config import load_profile
from zsd_replay.errors import ConfigError
from zsd_replay.recorder import RecordOptions, run_recorder
from zsd_replay.recording import topics as t

CFG = load_profile("default")


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"can_interface": "virtual"}, "--can-interface needs --can-channel"),
        ({"simulate_ecu_kmh": 5.0}, "--simulate-ecu-kmh needs --can-interface virtual"),
        (
            {"simulate_ecu_kmh": 5.0, "can_interface": "socketcan", "can_channel": "can0"},
            "--simulate-ecu-kmh needs --can-interface virtual",
        ),
    ],
)
def test_contradictory_options_are_rejected(tmp_path: Path, kwargs, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        RecordOptions(camera_source="x", output_dir=tmp_path, config=CFG, **kwargs)


def test_recorder_config_carries_the_options(tmp_path: Path) -> None:
    options = RecordOptions(
        camera_source="0", output_dir=tmp_path, config=CFG, min_free_mb=1.5,
        trigger_can_id=0x18F02F00, can_interface="virtual", can_channel="c", duration_s=2.0,
    )  # fmt: skip
    rc = options.recorder_config()
    assert rc.min_free_bytes == round(1.5 * 1024 * 1024)
    assert rc.trigger_can_id == 0x18F02F00 and rc.can_channel == "c" and rc.duration_s == 2.0
    assert rc.roi_profile == "default" and rc.config_toml is not None
    # No floor given: the recorder's own default (a share of the disk), not "off".
    unset = RecordOptions(camera_source="0", output_dir=tmp_path, config=CFG)
    assert unset.recorder_config().min_free_bytes is None


def test_run_records_the_camera_and_the_simulated_ecu(tmp_path: Path, clip: Path) -> None:
    options = RecordOptions(
        camera_source=str(clip), output_dir=tmp_path / "out", config=CFG,
        can_interface="virtual", can_channel="run-ecu", simulate_ecu_kmh=12.0, duration_s=1.0,
    )  # fmt: skip
    result = run_recorder(options, handle_signals=False)
    [segment] = result.segments
    assert result.stats.frames_recorded > 0 and result.stats.can_recorded > 0
    topics = {m.topic for m in read_all(segment)}
    assert {t.CAMERA_IMAGE, t.CAN_RAW, t.VEHICLE_SPEED} <= topics


@pytest.fixture(scope="module")
def long_clip(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 60 s clip: far longer than a test waits, so only a signal ends a recording of it."""
    path = tmp_path_factory.mktemp("clips") / "long.avi"
    subprocess.run(
        [FFMPEG, "-loglevel", "error", "-y", "-f", "lavfi", "-i",
         "testsrc2=size=96x64:rate=10", "-t", "60", "-c:v", "mpeg4", str(path)],
        check=True,
    )  # fmt: skip
    return path


def _interrupt_once_handled(before: object, done: threading.Event) -> None:
    """SIGINT to this process as soon as the recorder's handler replaced ``before``."""
    while not done.is_set():
        if signal.getsignal(signal.SIGINT) is not before:
            os.kill(os.getpid(), signal.SIGINT)
            return
        time.sleep(0.01)


def test_sigint_stops_the_recording_cleanly_and_the_handler_comes_back(
    tmp_path: Path, long_clip: Path
) -> None:
    before = signal.getsignal(signal.SIGINT)
    stop = threading.Event()
    done = threading.Event()
    options = RecordOptions(camera_source=str(long_clip), output_dir=tmp_path / "o", config=CFG)
    sender = threading.Thread(target=_interrupt_once_handled, args=(before, done))
    sender.start()
    try:
        result = run_recorder(options, stop=stop)
    finally:
        done.set()
        sender.join()
    assert stop.is_set(), "the run ended without the signal"
    assert result.segments
    assert signal.getsignal(signal.SIGINT) is before
