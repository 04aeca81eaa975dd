"""Snapshot mode: N seconds before and M after an AEBS1 brake demand, a signal or a CAN id."""

from __future__ import annotations

import can

from tests.recorder.conftest import GeneratedCamera, Running, read_all
from zsd_replay.recorder import (
    Recorder,
    RecorderConfig,
    Trigger,
    closed_segments,
    is_event_segment,
)
from zsd_replay.recording import messages as pb
from zsd_replay.recording import topics
from zsd_replay.vehicle import AebsState, SimulatedTruckEcu

BEFORE, AFTER = 0.6, 0.5
BRAKE_FROM, BRAKE_TO = 1.0, 1.2


def _aebs(t: float) -> AebsState:
    braking = BRAKE_FROM <= t < BRAKE_TO
    return AebsState(system_state=7 if braking else 3, warning_level=3 if braking else 0)


def test_brake_demand_writes_an_event_segment(tmp_path, buses) -> None:
    rec_bus, ecu_bus = buses
    cfg = RecorderConfig(tmp_path, snapshot_before_s=BEFORE, snapshot_after_s=AFTER)
    recorder = Recorder(cfg, camera=GeneratedCamera, bus=rec_bus)
    running = Running(recorder)
    running.wait_for(lambda: recorder.stats().frames_captured > 0)
    with SimulatedTruckEcu(ecu_bus, lambda t: 0.0, aebs_at=_aebs):
        running.wait_for(lambda: recorder.stats().segments == 1)
        # The event segment closes once a message past the after-window arrives: wait for
        # that, not for a CAN count, which a loaded machine reaches before the window ends.
        running.wait_for(lambda: len(closed_segments(tmp_path)) == 1)
    result = running.stop()

    assert len(result.segments) == 1 and is_event_segment(result.segments[0])
    messages = read_all(result.segments[0])
    demands = [
        m.log_time for m in messages if m.topic == topics.AEB_STATE and m.message.brake_demand
    ]
    assert len(demands) == round((BRAKE_TO - BRAKE_FROM) / 0.05)
    images = [m.log_time for m in messages if m.topic == topics.CAMERA_IMAGE]
    frame = 1e9 / 20
    assert demands[0] - BEFORE * 1e9 <= images[0] <= demands[0] - BEFORE * 1e9 + 2 * frame
    assert demands[-1] + AFTER * 1e9 - 2 * frame <= images[-1] <= demands[-1] + AFTER * 1e9
    assert len(images) >= (BEFORE + AFTER + BRAKE_TO - BRAKE_FROM) * 20 - 4
    snap = [m.message for m in messages if m.topic == topics.RECORDER_STATUS
            and m.message.kind == pb.RecorderStatus.KIND_SNAPSHOT]  # fmt: skip
    assert len(snap) == 1 and Trigger.AEB_BRAKE_DEMAND.value in snap[0].message


def test_signal_and_can_trigger_frame(tmp_path, buses) -> None:
    rec_bus, ecu_bus = buses
    cfg = RecorderConfig(
        tmp_path, snapshot_before_s=0.2, snapshot_after_s=0.2, trigger_can_id=0x123
    )
    recorder = Recorder(cfg, camera=GeneratedCamera, bus=rec_bus)
    running = Running(recorder)
    running.wait_for(lambda: recorder.stats().frames_captured > 5)
    recorder.trigger_snapshot()
    running.wait_for(lambda: len(list(tmp_path.glob("*_event.mcap"))) == 1)
    ecu_bus.send(can.Message(arbitration_id=0x123, is_extended_id=False, data=b"\x01"))
    running.wait_for(lambda: len(list(tmp_path.glob("*_event.mcap"))) == 2)
    result = running.stop()
    assert result.stats.event_segments == 2 and all(map(is_event_segment, result.segments))
    reasons = [
        m.message.message
        for p in result.segments
        for m in read_all(p)
        if m.topic == topics.RECORDER_STATUS and m.message.kind == pb.RecorderStatus.KIND_SNAPSHOT
    ]
    assert Trigger.SIGNAL.value in reasons[0] and Trigger.CAN_FRAME.value in reasons[1]


def test_the_seconds_before_a_trigger_are_on_the_disk_at_once(tmp_path) -> None:
    # The ring was copied into the event segment's open chunk and written at the next tick:
    # a power cut right after a brake lost the seconds before it. With ticks 5 s apart,
    # the open segment must hold them as soon as it exists.
    import shutil
    import time

    from zsd_replay.recording import RecordingReader

    cfg = RecorderConfig(
        tmp_path, snapshot_before_s=BEFORE, snapshot_after_s=AFTER, flush_interval_s=5.0
    )
    recorder = Recorder(cfg, camera=GeneratedCamera)
    running = Running(recorder)
    running.wait_for(lambda: recorder.stats().frames_captured > 20)
    recorder.trigger_snapshot()
    deadline = time.monotonic() + 10
    while not list(tmp_path.glob("*.open")) and time.monotonic() < deadline:
        time.sleep(0.01)
    (opened,) = list(tmp_path.glob("*.open"))
    time.sleep(0.1)
    copy = tmp_path / "at_the_cut.mcap"
    shutil.copyfile(opened, copy)  # what a power cut now would leave
    running.stop()
    frames = list(RecordingReader(copy.open("rb"), scan=True).messages([topics.CAMERA_IMAGE]))
    assert len(frames) >= BEFORE * 20 - 2  # the ring: 0.6 s at 20 fps


def _stuck(t: float) -> AebsState:
    # a brake demand held from 0.5 s to 3 s (stuck on), then a short real one at 3.6 s
    braking = 0.5 <= t < 3.0 or 3.6 <= t < 3.8
    return AebsState(system_state=7 if braking else 3, warning_level=3 if braking else 0)


def test_a_brake_demand_held_on_makes_one_capped_event_cut_into_segments(tmp_path, buses) -> None:
    """A demand that stays on (a stuck bit) would make one event of the rest of the drive,
    in one file the disk guard never deletes. The event stops growing at snapshot_max_s,
    is cut at segment_seconds like any recording, and the held demand starts no new event;
    the next demand, after it cleared, does."""
    rec_bus, ecu_bus = buses
    cfg = RecorderConfig(
        tmp_path, snapshot_before_s=0.3, snapshot_after_s=0.3, snapshot_max_s=1.0,
        segment_seconds=0.4,
    )  # fmt: skip
    recorder = Recorder(cfg, camera=GeneratedCamera, bus=rec_bus)
    running = Running(recorder)
    running.wait_for(lambda: recorder.stats().frames_captured > 0)
    with SimulatedTruckEcu(ecu_bus, lambda t: 0.0, aebs_at=_stuck) as ecu:
        running.wait_for(lambda: ecu.stats.aebs1 >= 4.4 / 0.05, timeout=30)
    running.wait_for(lambda: not list(tmp_path.glob("*.open")))
    result = running.stop()

    assert result.segments and all(map(is_event_segment, result.segments))
    per_file = [read_all(p) for p in result.segments]
    messages = [m for ms in per_file for m in ms]
    demands = sorted(
        m.log_time for m in messages if m.topic == topics.AEB_STATE and m.message.brake_demand
    )
    first = demands[0]
    # the held demand extended the event for 1 s, then no further: it is recorded for the
    # 0.3 s after that last extension, then not until the next demand, 3.1 s after the first
    held = [t for t in demands if t < first + 3.0e9]
    # Counted in AEBS1 periods (50 ms), as the ECU sends them: the receive times jitter by
    # tens of microseconds on a loaded machine (1.19996 s once, for the 24th period).
    assert 24 <= round((held[-1] - first) / 50e6) <= 27
    later = [t for t in demands if t >= first + 3.0e9]
    assert later and later[0] - first >= 3.05e9
    # the capped event is cut into segments of at most 0.4 s (and a message)
    for ms in per_file:
        times = [m.log_time for m in ms if m.topic == topics.CAMERA_IMAGE]
        if times:
            assert times[-1] - times[0] <= 0.45e9
    events = [p for p in result.segments if any(
        m.topic == topics.AEB_STATE and m.message.brake_demand for m in read_all(p))]  # fmt: skip
    assert len(result.segments) >= 4 and len(events) >= 3
    snaps = [
        m.message.message
        for m in messages
        if m.topic == topics.RECORDER_STATUS and m.message.kind == pb.RecorderStatus.KIND_SNAPSHOT
    ]
    assert sum("at its longest" in s for s in snaps) == 1
    assert sum(s.startswith("snapshot on") for s in snaps) == 2


_S = 1_000_000_000


def _events(tmp_path, scenario, *, sources: int = 1) -> list[tuple[float, float]]:
    """Drive the recorder's writer with 130 s of AEBS1 at 10 Hz (no camera, no threads):
    ``scenario(s)`` gives (demand per source, a SIGUSR1 now); each event file's first and
    last AEBS1 time, in seconds."""
    from zsd_replay.recorder.recorder import _Writer
    from zsd_replay.recording import RecordingMetadata, RecordingReader
    from zsd_replay.recording.envelope import Envelope

    cfg = RecorderConfig(
        tmp_path, snapshot_before_s=2, snapshot_after_s=10, snapshot_max_s=60,
        segment_seconds=1000, min_free_bytes=0,
    )  # fmt: skip
    rec = Recorder(cfg, camera=GeneratedCamera)
    rec._metadata = RecordingMetadata("v", "c", 1, 1, "default")
    writer = _Writer(rec)
    t0 = 1_700_000_000 * _S
    for k in range(1300):
        t = t0 + k * _S // 10
        demands, signal = scenario(k / 10)
        if signal:
            writer._trigger(Trigger.SIGNAL, t)
        for source, demand in enumerate(demands[:sources]):
            state = pb.AebState(timestamp=t, brake_demand=demand, source_address=0x2A + source)
            writer._handle(Envelope(topics.AEB_STATE, state, t, t))
        rec._statuses.clear()
    writer._close()
    spans = []
    for path in closed_segments(tmp_path):
        with path.open("rb") as f:
            times = [m.log_time for m in RecordingReader(f).messages([topics.AEB_STATE])]
        spans.append(((times[0] - t0) / _S, (times[-1] - t0) / _S))
    return spans


def test_a_brake_after_a_held_demand_is_an_event_of_its_own(tmp_path) -> None:
    # held from 0 to 65 s (the event stops growing at 60 s), a real brake from 67 to 75 s
    spans = _events(tmp_path, lambda s: ((s < 65 or 67 <= s < 75,), False))
    assert spans == [(0.0, 67.0), (67.1, 84.9)]


def test_repeated_short_brakes_then_a_long_one_are_all_recorded(tmp_path) -> None:
    # a second of braking every 9 s up to 55 s (dense traffic), then a brake held from 63 s
    def scenario(s):
        return ((s < 56 and s % 9 < 1) or 63 <= s < 90,), False

    assert _events(tmp_path, scenario) == [(0.0, 63.0), (63.1, 99.9)]


def test_a_snapshot_asked_for_during_a_held_demand_is_recorded(tmp_path) -> None:
    # held from 0 to 100 s; SIGUSR1 at 65 s, after the event's longest: an event of its
    # own from there (it was dropped), and the held demand starts none
    spans = _events(tmp_path, lambda s: ((s < 100,), abs(s - 65) < 1e-9))
    assert spans == [(0.0, 64.9), (65.0, 75.0)]


def test_a_demand_held_by_one_sender_is_not_cleared_by_another(tmp_path) -> None:
    # source 0x2a stuck on for the whole drive, 0x2b never braking: one capped event
    assert _events(tmp_path, lambda s: ((True, False), False), sources=2) == [(0.0, 70.0)]
