"""The recorder wired up as ``record`` runs it: bus, DBC, live detector, signals, simulated ECU.

``RecordOptions`` holds what the command line says; ``run_recorder`` builds the ``Recorder``
(which opens the bus, and opens it again when it fails), runs it until its duration ends or
``stop`` is set (SIGINT and SIGTERM set it, SIGUSR1 triggers a snapshot) and closes everything
it opened.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from zsd_replay.config import DetectorConfig, config_to_toml
from zsd_replay.detector import ZeroSpeedDetector
from zsd_replay.errors import ConfigError
from zsd_replay.recorder.camera import CvCamera
from zsd_replay.recorder.recorder import Recorder, RecorderConfig, RecordResult
from zsd_replay.vehicle import CanDecoder, SimulatedTruckEcu, check_interface, load_dbc, open_bus

__all__ = ["RecordOptions", "run_recorder"]


@dataclass(frozen=True, slots=True)
class RecordOptions:
    """What ``record`` is asked to do; a contradictory combination is a ``ConfigError``."""

    camera_source: str
    output_dir: Path
    config: DetectorConfig
    camera_name: str = "camera"
    can_interface: str | None = None
    can_channel: str | None = None
    can_bitrate: int | None = None
    dbc: Path | None = None
    obd_poll_hz: float = 0.0
    segment_seconds: float = 60.0
    segment_bytes: int = 0
    min_free_mb: float | None = None
    """Disk floor in MiB; ``None``: the recorder's default (see ``RecorderConfig``)."""
    snapshot_before_s: float = 0.0
    snapshot_after_s: float = 0.0
    snapshot_max_s: float = 60.0
    trigger_can_id: int | None = None
    detect: bool = False
    vehicle_id: str = "vehicle"
    duration_s: float | None = None
    jpeg_quality: int = 85
    camera_wait_s: float = 0.0
    """At start, keep trying a camera that is not there this long (inf: forever)."""
    can_wait_s: float = 0.0
    """At start, keep trying a CAN interface that is not there this long (inf: forever)."""
    simulate_ecu_kmh: float | None = None
    """Run a simulated truck ECU at this speed on the same virtual bus (tests, benchmarks)."""

    def __post_init__(self) -> None:
        if self.can_interface is not None and self.can_channel is None:
            raise ConfigError("--can-interface needs --can-channel")
        if self.can_channel is not None and self.can_interface is None:
            # Without an interface no bus is opened: a recording with no CAN, said nowhere.
            raise ConfigError(
                "--can-channel needs --can-interface (socketcan, pcan, kvaser, vector, virtual...)"
            )
        if self.simulate_ecu_kmh is not None and self.can_interface != "virtual":
            raise ConfigError("--simulate-ecu-kmh needs --can-interface virtual")

    def recorder_config(self) -> RecorderConfig:
        """The ``RecorderConfig`` of these options."""
        return RecorderConfig(
            output_dir=self.output_dir,
            vehicle_id=self.vehicle_id,
            camera_name=self.camera_name,
            roi_profile=self.config.name,
            segment_seconds=self.segment_seconds,
            segment_bytes=self.segment_bytes,
            min_free_bytes=None
            if self.min_free_mb is None
            else round(self.min_free_mb * 1024 * 1024),
            snapshot_before_s=self.snapshot_before_s,
            snapshot_after_s=self.snapshot_after_s,
            snapshot_max_s=self.snapshot_max_s,
            trigger_can_id=self.trigger_can_id,
            jpeg_quality=self.jpeg_quality,
            obd_poll_hz=self.obd_poll_hz,
            can_channel=self.can_channel or "",
            config_toml=config_to_toml(self.config),
            duration_s=self.duration_s,
            camera_wait_s=self.camera_wait_s,
            can_wait_s=self.can_wait_s,
        )


@contextmanager
def _signals(stop: threading.Event, recorder: Recorder) -> Iterator[None]:
    """SIGINT/SIGTERM set ``stop``, SIGUSR1 triggers a snapshot; the old handlers come back."""
    handlers: dict[signal.Signals, Callable[..., Any]] = {
        signal.SIGINT: lambda *_: stop.set(),
        signal.SIGTERM: lambda *_: stop.set(),
    }
    if hasattr(signal, "SIGUSR1"):
        handlers[signal.SIGUSR1] = lambda *_: recorder.trigger_snapshot()
    old = {sig: signal.signal(sig, handler) for sig, handler in handlers.items()}
    try:
        yield
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)


def run_recorder(
    options: RecordOptions,
    *,
    stop: threading.Event | None = None,
    handle_signals: bool = True,
) -> RecordResult:
    """Record as ``options`` say until the duration ends or ``stop`` is set.

    With ``handle_signals`` (only from the main thread) SIGINT and SIGTERM stop the
    recording cleanly and SIGUSR1 triggers a snapshot while it runs.
    """
    db = load_dbc(options.dbc) if options.dbc is not None else None
    attachments = []
    if options.dbc is not None:
        attachments.append((options.dbc.name, options.dbc.read_bytes(), "application/x-dbc"))
    rec_cfg = options.recorder_config()
    ecu_bus = ecu = None
    opener = None
    interface, channel = options.can_interface, options.can_channel
    if interface is not None:
        assert channel is not None
        check_interface(interface)  # a misspelt name: at once, whatever the wait
        bitrate = options.can_bitrate
        opener = lambda: open_bus(interface, channel, bitrate)  # noqa: E731
    camera_source = options.camera_source
    try:
        recorder = Recorder(
            rec_cfg,
            camera=lambda: CvCamera(camera_source),
            open_bus=opener,
            decoder=CanDecoder(db),
            detector=ZeroSpeedDetector(options.config) if options.detect else None,
            attachments=attachments,
        )
        stop = stop or threading.Event()
        with _signals(stop, recorder) if handle_signals else nullcontext():
            if options.simulate_ecu_kmh is not None:
                assert options.can_channel is not None
                ecu_bus = open_bus("virtual", options.can_channel)
                speed = options.simulate_ecu_kmh
                ecu = SimulatedTruckEcu(ecu_bus, lambda _t: speed)
                ecu.start()
            return recorder.run(stop)
    finally:
        if ecu is not None:
            ecu.stop()
        if ecu_bus is not None:
            ecu_bus.shutdown()
