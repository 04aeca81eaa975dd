"""A CAN interface that is not there at start, one that fails while recording, a bus gone quiet.

The failing interface is python-can's own socketcan, asked for a device this machine has
not got (it has no CAN sockets at all): a real open that fails. The bus that comes, or
comes back, is a real virtual bus with the simulated truck ECU on it. An unplugged
socketcan adapter is a real virtual bus behind the one difference socketcan shows: its
first receive raises, and then it receives nothing, for ever.
"""

from __future__ import annotations

import dataclasses
import errno
import threading
import time
from pathlib import Path

import can
import pytest

from tests.recorder.conftest import GeneratedCamera, read_all
from zsd_replay.config import RoiConfig, RoiProfile, RoiRule, load_profile
from zsd_replay.detector import ZeroSpeedDetector
from zsd_replay.errors import CanError, ConfigError, RecordingError
from zsd_replay.recorder import Recorder, RecorderConfig, RecordOptions, run_recorder
from zsd_replay.recorder.recorder import _SpeedsSeen
from zsd_replay.recording import messages as pb
from zsd_replay.recording import topics as t
from zsd_replay.recording.records import SpeedSample, SpeedSeries
from zsd_replay.vehicle import SimulatedTruckEcu, open_bus

ABSENT = ("socketcan", "zsd-absent0")  # opening it fails here: no such interface


class Interface:
    """Opens whatever interface it is set to now: absent until ``plug`` names a real one.

    ``dead_on_open``: each bus it opens is shut already (every receive and send fails).
    """

    def __init__(self, *, dead_on_open: bool = False) -> None:
        self.now = ABSENT
        self.opened: list[can.BusABC] = []
        self.times: list[float] = []
        self.dead_on_open = dead_on_open

    def plug(self, channel: str) -> None:
        self.now = ("virtual", channel)

    def __call__(self) -> can.BusABC:
        bus = open_bus(*self.now)
        if self.dead_on_open:
            bus.shutdown()
        self.opened.append(bus)
        self.times.append(time.monotonic())
        return bus


class Unplugged:
    """A socketcan bus whose adapter was pulled: one ENODEV, then silence, sends fail."""

    def __init__(self, channel: str) -> None:
        self.inner = can.Bus(interface="virtual", channel=channel)  # nobody sends on it
        self.raised = False

    def recv(self, timeout: float | None = None) -> can.Message | None:
        if not self.raised:
            self.raised = True
            raise OSError(errno.ENODEV, "No such device")
        return self.inner.recv(timeout)

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        raise can.CanOperationError("Failed to transmit: [Errno 6] No such device or address")

    def shutdown(self) -> None:
        self.inner.shutdown()


def _statuses(segments) -> list[pb.RecorderStatus]:
    return [m.message for s in segments for m in read_all(s) if m.topic == t.RECORDER_STATUS]


def _messages(segments, topic: str) -> list:
    return [m for s in segments for m in read_all(s) if m.topic == topic]


def _ecu(channel: str, speed_kmh: float = 8.0) -> tuple[can.BusABC, SimulatedTruckEcu]:
    bus = can.Bus(interface="virtual", channel=channel)
    ecu = SimulatedTruckEcu(bus, lambda _t: speed_kmh)
    ecu.start()
    return bus, ecu


def test_a_can_interface_that_comes_up_after_the_recorder_is_waited_for(
    tmp_path: Path, channel: str
) -> None:
    interface = Interface()
    ecu_bus, ecu = _ecu(channel)
    plug = threading.Timer(1.0, interface.plug, (channel,))
    cfg = RecorderConfig(
        tmp_path, duration_s=2.5, segment_seconds=0.5, can_wait_s=float("inf"), obd_poll_hz=10.0
    )
    plug.start()
    try:
        result = Recorder(cfg, camera=GeneratedCamera, open_bus=interface).run(threading.Event())
    finally:
        plug.cancel()
        ecu.stop()
        ecu_bus.shutdown()
    segments = list(result.segments)
    frames = _messages(segments, t.CAMERA_IMAGE)
    first_can = min(m.log_time for m in _messages(segments, t.CAN_RAW))
    # the camera from the start, about a second of it before the bus came
    assert sum(m.log_time < first_can for m in frames) >= 15
    assert result.stats.can_recorded > 50
    statuses = _statuses(segments)
    errors = [s.message for s in statuses if s.kind == pb.RecorderStatus.KIND_CAN_ERROR]
    assert "zsd-absent0" in errors[0] and "retrying forever" in errors[0]
    opened = [s for s in statuses if s.kind == pb.RecorderStatus.KIND_CAN_RECOVERED]
    assert opened[0].message == "CAN interface opened"
    # The polls missed while it was away are not sent in a burst when it comes: 10 Hz
    tx = [
        m.log_time
        for m in _messages(segments, t.CAN_RAW)
        if m.message.direction == pb.CanFrame.DIRECTION_TX
    ]
    assert tx and sum(lt < tx[0] + 250_000_000 for lt in tx) <= 4
    # the bus the recorder opened is its own to close
    assert len(interface.opened) == 1
    with pytest.raises(can.CanOperationError):
        interface.opened[0].recv(0)


def test_a_can_interface_that_never_comes_stops_the_recorder_and_keeps_the_camera(
    tmp_path: Path,
) -> None:
    options = RecordOptions(
        camera_source="unused", output_dir=tmp_path / "out", config=load_profile("default"),
        can_interface=ABSENT[0], can_channel=ABSENT[1], can_wait_s=1.0, segment_seconds=0.5,
    )  # fmt: skip
    cfg = options.recorder_config()
    with pytest.raises(CanError, match=r"zsd-absent0.*\(for 1 s since the start\)$"):
        Recorder(cfg, camera=GeneratedCamera, open_bus=lambda: open_bus(*ABSENT)).run(
            threading.Event()
        )
    segments = sorted((tmp_path / "out").glob("*.mcap"))
    assert segments and not list((tmp_path / "out").glob("*.open"))
    assert len(_messages(segments, t.CAMERA_IMAGE)) >= 15
    assert not _messages(segments, t.CAN_RAW)


def test_without_a_wait_a_missing_can_interface_stops_at_once_and_leaves_nothing(
    tmp_path: Path, clip: Path
) -> None:
    options = RecordOptions(
        camera_source=str(clip), output_dir=tmp_path / "out", config=load_profile("default"),
        can_interface=ABSENT[0], can_channel=ABSENT[1],
    )  # fmt: skip
    began = time.monotonic()
    with pytest.raises(CanError, match="cannot open CAN interface 'socketcan' channel 'zsd-a"):
        run_recorder(options, handle_signals=False)
    assert time.monotonic() - began < 5.0
    assert not (tmp_path / "out").exists()


def test_an_interface_name_python_can_does_not_know_is_refused_whatever_the_wait(
    tmp_path: Path, clip: Path
) -> None:
    options = RecordOptions(
        camera_source=str(clip), output_dir=tmp_path / "out", config=load_profile("default"),
        can_interface="sockecan", can_channel="can0", can_wait_s=float("inf"),
    )  # fmt: skip
    with pytest.raises(CanError, match="unknown CAN interface 'sockecan'"):
        run_recorder(options, handle_signals=False)
    assert not (tmp_path / "out").exists()


def test_a_bus_that_fails_while_recording_is_opened_again(tmp_path: Path, channel: str) -> None:
    interface = Interface()
    interface.plug(channel)
    ecu_bus, ecu = _ecu(channel)
    cfg = RecorderConfig(tmp_path, duration_s=3.5, segment_seconds=1.0)
    recorder = Recorder(cfg, camera=GeneratedCamera, open_bus=interface)
    # The first bus dies under the recorder (an adapter unplugged): every receive fails.
    cut = threading.Timer(1.0, lambda: interface.opened[0].shutdown())
    cut.start()
    try:
        result = recorder.run(threading.Event())
    finally:
        cut.cancel()
        ecu.stop()
        ecu_bus.shutdown()
    assert len(interface.opened) == 2
    statuses = _statuses(result.segments)
    kinds = [(s.kind, s.message) for s in statuses]
    failing = [m for k, m in kinds if k == pb.RecorderStatus.KIND_CAN_ERROR and "reopening" in m]
    assert len(failing) == 1 and "failing for 1 s" in failing[0]
    assert (pb.RecorderStatus.KIND_CAN_RECOVERED, "CAN interface reopened") in kinds
    reopened = next(s.timestamp for s in statuses if s.message == "CAN interface reopened")
    after = [m for m in _messages(result.segments, t.CAN_RAW) if m.log_time > reopened]
    assert len(after) > 50  # the drive's CAN again, a second and more of it
    assert result.stats.can_errors > 0


def test_an_unplugged_socketcan_adapter_that_goes_silent_after_one_error_is_reopened(
    tmp_path: Path, channel: str
) -> None:
    opened: list[object] = []
    ecu_bus, ecu = _ecu(channel)

    def opener():
        bus = Unplugged(f"{channel}-idle") if not opened else open_bus("virtual", channel)
        opened.append(bus)
        return bus

    cfg = RecorderConfig(tmp_path, duration_s=3.0, obd_poll_hz=10.0)
    try:
        result = Recorder(cfg, camera=GeneratedCamera, open_bus=opener).run(threading.Event())
    finally:
        ecu.stop()
        ecu_bus.shutdown()
    assert len(opened) == 2
    statuses = [(s.kind, s.message) for s in _statuses(result.segments)]
    failing = [m for k, m in statuses if k == pb.RecorderStatus.KIND_CAN_ERROR]
    assert any("No such device" in m and "reopening" in m for m in failing)
    # the failed polls are said once a second at most, not ten times
    assert sum("OBD-II request failed" in m for m in failing) <= 2
    assert result.stats.can_recorded > 50


def test_a_bus_that_fails_as_soon_as_it_is_opened_is_reopened_with_back_off(
    tmp_path: Path, channel: str
) -> None:
    interface = Interface(dead_on_open=True)
    interface.plug(channel)
    cfg = RecorderConfig(tmp_path, duration_s=4.0, can_reopen_s=0.2)
    result = Recorder(cfg, camera=GeneratedCamera, open_bus=interface).run(threading.Event())
    # Every 0.2 s without a back-off (20); with it the waits double: 0, 0.1, 0.2, 0.4 ...
    assert 3 <= len(interface.opened) <= 8
    gaps = [b - a for a, b in zip(interface.times, interface.times[1:], strict=False)]
    assert gaps[-1] > 2 * gaps[0]
    reopened = [s for s in _statuses(result.segments) if s.message == "CAN interface reopened"]
    assert len(reopened) == len(interface.opened) - 1


def test_a_bus_given_as_it_is_is_not_reopened_nor_shut_down(tmp_path: Path, channel: str) -> None:
    bus = can.Bus(interface="virtual", channel=channel)
    cfg = RecorderConfig(tmp_path, duration_s=2.5)
    cut = threading.Timer(0.5, bus.shutdown)
    cut.start()
    try:
        result = Recorder(cfg, camera=GeneratedCamera, bus=bus).run(threading.Event())
    finally:
        cut.cancel()
    messages = [s.message for s in _statuses(result.segments)]
    assert any("CAN receive failed" in m for m in messages)
    assert not any("reopen" in m for m in messages)


def test_a_bus_and_an_opener_at_once_are_refused(tmp_path: Path, channel: str) -> None:
    bus = can.Bus(interface="virtual", channel=channel)
    try:
        with pytest.raises(ConfigError, match="a bus or an opener"):
            Recorder(
                RecorderConfig(tmp_path), camera=GeneratedCamera, bus=bus, open_bus=Interface()
            )
    finally:
        bus.shutdown()


def test_a_driver_that_is_not_installed_is_refused_at_once_whatever_the_wait(
    tmp_path: Path, clip: Path
) -> None:
    options = RecordOptions(
        camera_source=str(clip), output_dir=tmp_path / "out", config=load_profile("default"),
        can_interface="pcan", can_channel="PCAN_USBBUS1", can_wait_s=float("inf"),
    )  # fmt: skip
    began = time.monotonic()
    with pytest.raises(CanError, match="pcanbasic library not found"):
        run_recorder(options, handle_signals=False)
    assert time.monotonic() - began < 5.0
    assert not (tmp_path / "out").exists()


def test_a_failed_start_leaves_none_of_the_folders_it_made(tmp_path: Path, clip: Path) -> None:
    options = RecordOptions(
        camera_source=str(clip), output_dir=tmp_path / "a" / "b" / "out",
        config=load_profile("default"), can_interface=ABSENT[0], can_channel=ABSENT[1],
    )  # fmt: skip
    with pytest.raises(CanError):
        run_recorder(options, handle_signals=False)
    assert not (tmp_path / "a").exists()


class InterruptedWait(threading.Event):
    """A stop event whose wait is interrupted (Ctrl-C in a program using the library)."""

    def __init__(self, after: int) -> None:
        super().__init__()
        self.after = after

    def wait(self, timeout: float | None = None) -> bool:
        self.after -= 1
        if self.after < 0:
            raise KeyboardInterrupt
        return super().wait(timeout)


def test_an_interrupt_in_the_caller_stops_every_thread_and_closes_segment_and_bus(
    tmp_path: Path, channel: str
) -> None:
    interface = Interface()
    interface.plug(channel)
    recorder = Recorder(RecorderConfig(tmp_path), camera=GeneratedCamera, open_bus=interface)
    with pytest.raises(KeyboardInterrupt):
        recorder.run(InterruptedWait(after=5))
    assert not [th.name for th in threading.enumerate() if th.name.startswith("rec-")]
    assert list(tmp_path.glob("*.mcap")) and not list(tmp_path.glob("*.open"))
    assert len(interface.opened) == 1
    with pytest.raises(can.CanOperationError):
        interface.opened[0].recv(0)


class BrokenCamera(GeneratedCamera):
    """A camera whose driver raises what nobody expected, on its tenth frame."""

    def read(self):
        if self._i == 10:
            raise RuntimeError("driver bug")
        return super().read()


def test_a_thread_that_dies_of_an_unexpected_error_stops_the_run_in_one_error(
    tmp_path: Path,
) -> None:
    cfg = RecorderConfig(tmp_path, duration_s=5.0)
    began = time.monotonic()
    with pytest.raises(RecordingError, match=r"rec-camera failed: RuntimeError\('driver bug'\)"):
        Recorder(cfg, camera=BrokenCamera).run(threading.Event())
    assert time.monotonic() - began < 4.0  # not the whole duration, camera-less
    assert list(tmp_path.glob("*.mcap")) and not list(tmp_path.glob("*.open"))


def test_the_live_speed_join_gives_at_each_frame_what_replay_gives() -> None:
    ms = 1_000_000
    samples = [
        SpeedSample(0, 8.0), SpeedSample(20 * ms, 9.0, "obd2"), SpeedSample(40 * ms, None),
        SpeedSample(60 * ms, 3.0), SpeedSample(900 * ms, 2.0),
    ]  # fmt: skip
    live = _SpeedsSeen()
    for sample in samples:  # the CAN thread has received them all before the frames come
        live.update(sample)
    replay = SpeedSeries(samples, 1_000 * ms)
    times = [0, 10 * ms, 30 * ms, 45 * ms, 59 * ms, 70 * ms, 1_000 * ms, 1_900 * ms, 1_901 * ms]
    assert [live.at(lt) for lt in times] == [replay.at(lt) for lt in times]
    assert live.at(30 * ms) == samples[1] and live.at(45 * ms) is None
    assert live.at(1_901 * ms) is None  # stale


def test_the_live_speed_join_keeps_what_a_late_detector_needs_and_no_more() -> None:
    ms = 1_000_000
    live = _SpeedsSeen()
    for k in range(1000):  # 20 s of CCVS1 at 50 Hz
        live.update(SpeedSample(k * 20 * ms, float(k)))
    assert len(live._samples) <= 102
    assert live.at(19_000 * ms) == SpeedSample(19_000 * ms, 950.0)
    assert live.at(5_000 * ms) is None  # behind by more than it keeps: no speed, not a wrong one


@pytest.mark.parametrize(("key", "bad"), [("can_wait_s", -1.0), ("can_wait_s", float("nan")),
                                          ("can_reopen_s", 0.0)])  # fmt: skip
def test_a_bad_can_wait_or_reopen_time_is_refused(tmp_path: Path, key: str, bad: float) -> None:
    with pytest.raises(ConfigError, match=key):
        RecorderConfig(tmp_path, **{key: bad})


def test_the_live_detector_sees_no_speed_once_the_bus_has_been_quiet_a_second(
    tmp_path: Path, channel: str
) -> None:
    # A dynamic ROI makes the speed the detector saw visible in each result.
    base = load_profile("default")
    config = dataclasses.replace(
        base,
        roi=RoiConfig(
            default_profile="default",
            profiles={"default": RoiProfile(), "moving": RoiProfile(top=0.3)},
            rules=(RoiRule(profile="moving", speed_min_kmh=5.0),),
        ),
    )
    ecu_bus, ecu = _ecu(channel, speed_kmh=8.0)
    quiet = threading.Timer(1.2, ecu.stop)  # the bus goes quiet: no speed from then on
    rec_bus = can.Bus(interface="virtual", channel=channel)
    cfg = RecorderConfig(tmp_path, duration_s=3.5)
    detector = ZeroSpeedDetector(config)
    recorder = Recorder(cfg, camera=GeneratedCamera, bus=rec_bus, detector=detector)
    quiet.start()
    try:
        result = recorder.run(threading.Event())
    finally:
        quiet.cancel()
        ecu.stop()
        ecu_bus.shutdown()
        rec_bus.shutdown()
    speeds = _messages(result.segments, t.VEHICLE_SPEED)
    last_speed = max(m.log_time for m in speeds)
    live = [m.message for m in _messages(result.segments, t.DETECTOR_LIVE_RESULT)]
    by_time = [(r.log_time, r.roi_profile) for r in live]
    seen = [p for lt, p in by_time if lt < last_speed - 200_000_000]
    stale = [p for lt, p in by_time if lt > last_speed + 1_100_000_000]
    assert seen and stale
    assert seen[-1] == "moving"
    # Before, the last speed held for ever: 8 km/h, and the profile of a moving truck.
    assert set(stale) == {"default"}
