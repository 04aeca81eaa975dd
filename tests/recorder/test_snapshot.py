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
