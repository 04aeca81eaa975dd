"""The fault matrix: each fault simulated with exact labels, and the detector's known answer."""

from __future__ import annotations

import bisect
import json

import numpy as np
import pytest
from click.testing import CliRunner

from zsd_replay.cli import main
from zsd_replay.config import load_profile
from zsd_replay.gate import GateReason
from zsd_replay.recording import RecordingReader, topics
from zsd_replay.recording.convert import motion_state_from_proto
from zsd_replay.recording.records import read_labels
from zsd_replay.replay import run_replay
from zsd_replay.synth import (
    CAMERA_FAULTS,
    CAN_FAULTS,
    ClipSpec,
    Fault,
    SpeedMessage,
    SpeedSource,
    fault_set,
    generate_clip,
)
from zsd_replay.synth.record import TRUTH_ATTACHMENT, write_synth_recording

SIZE = (352, 288)
SECONDS = 2.0
NS = 1_000_000_000


def clip(name, fault, seconds=SECONDS):
    return generate_clip(ClipSpec(name, 0, seconds, SIZE, faults=(fault,)))


def test_the_fault_matrix_covers_every_fault_with_unique_names():
    specs = fault_set(seconds=SECONDS, size=SIZE)
    assert {f for s in specs for f in s.faults} == set(Fault)
    assert len({s.name for s in specs}) == len(specs)
    assert set(Fault) == CAMERA_FAULTS | CAN_FAULTS
    assert all("-fault-" in s.name for s in specs)


def test_a_frozen_clip_shows_its_first_picture_in_every_frame():
    rec = clip("creep", Fault.FROZEN)
    first = rec.frame(0).image
    assert all(np.array_equal(rec.frame(k).image, first) for k in (1, 10, len(rec) - 1))
    assert [lab.expected_reason for lab in rec.labels[1:]] == ["frozen"] * (len(rec) - 1)
    # The truck still creeps while the camera is frozen: the truth says so.
    assert {lab.state.value for lab in rec.labels} == {"moving"}


def test_frozen_halfway_repeats_the_middle_frame():
    rec = clip("creep", Fault.FROZEN_HALF)
    half = len(rec) // 2
    assert not np.array_equal(rec.frame(half - 1).image, rec.frame(half).image)
    assert np.array_equal(rec.frame(half).image, rec.frame(len(rec) - 1).image)
    due = [k for k, lab in enumerate(rec.labels) if lab.expected_reason == "frozen"]
    assert due == list(range(half + 1, len(rec)))


def test_a_ring_of_buffers_repeats_four_pictures_from_halfway_and_none_equals_the_one_before():
    rec = clip("creep", Fault.FROZEN_RING)
    half = len(rec) // 2
    images = [rec.frame(k).image for k in range(len(rec))]
    assert all(not np.array_equal(images[k - 1], images[k]) for k in range(1, len(rec)))
    assert all(np.array_equal(images[k], images[k - 4]) for k in range(half, len(rec)))
    due = [k for k, lab in enumerate(rec.labels) if lab.expected_reason == "frozen"]
    assert due == list(range(half, len(rec)))


def test_dropped_frames_leave_gaps_in_the_times_and_the_second_restarts_the_window():
    rec = clip("idle", Fault.DROPPED_FRAMES)
    n = ClipSpec("idle", 0, SECONDS, SIZE).n_frames
    assert len(rec) == n - 4
    steps = np.diff(rec.frame_times_ns) * 25 / NS
    assert sorted(np.round(steps).astype(int))[-2:] == [2, 4]
    reasons = [lab.expected_reason for lab in rec.labels]
    assert reasons.count("frame_gap") == 1
    assert reasons.count("warmup") == 3


def test_a_duplicated_frame_repeats_the_picture_at_the_next_time():
    rec = clip("creep", Fault.DUPLICATED_FRAMES)
    dup = [k for k, lab in enumerate(rec.labels) if lab.expected_reason == "frozen"]
    assert len(dup) == 2
    for k in dup:
        assert np.array_equal(rec.frame(k).image, rec.frame(k - 1).image)
        assert rec.frame_times_ns[k] - rec.frame_times_ns[k - 1] == NS // 25


def test_a_time_jump_stamps_the_second_half_half_a_second_late():
    rec = clip("idle", Fault.TIME_JUMP)
    half = len(rec) // 2
    assert rec.frame_times_ns[half] - rec.frame_times_ns[half - 1] == NS // 25 + NS // 2
    assert rec.labels[half].expected_reason == "frame_gap"


def test_the_bus_faults_shape_the_speed_messages():
    speeds = [s for s in clip("stop_and_go", Fault.CAN_SILENCE, 4.0).signals]
    speeds = [s for s in speeds if isinstance(s, SpeedMessage)]
    assert not [s for s in speeds if 1.6 * NS <= s.log_time < 2.8 * NS]
    assert [s for s in speeds if s.log_time >= 2.8 * NS]

    stuck = clip("creep", Fault.CAN_STUCK, 4.0)
    late = [s for s in stuck.signals if isinstance(s, SpeedMessage) and s.log_time >= 1.3 * NS]
    for source in SpeedSource:
        assert len({s.speed_kmh for s in late if s.source is source}) == 1

    na = clip("stop_and_go", Fault.CCVS1_NOT_AVAILABLE, 4.0)
    ccvs1 = [s for s in na.signals if isinstance(s, SpeedMessage) and s.source is SpeedSource.CCVS1]
    inside = [s for s in ccvs1 if 1.2 * NS <= s.log_time < 2.8 * NS]
    assert inside and not any(s.valid for s in inside)
    assert all(s.valid for s in ccvs1 if s.log_time < 1.2 * NS)

    slow = clip("creep", Fault.OBD2_SLOW, 4.0)
    speed = [s for s in slow.signals if isinstance(s, SpeedMessage)]
    assert {s.source for s in speed} == {SpeedSource.OBD2}
    assert len(speed) == 4


def test_a_demand_held_across_a_launch_starts_standing_and_ends_moving():
    rec = clip("stop_and_go", Fault.AEBS_HELD_LAUNCH, 4.0)
    (event,) = rec.brake_events
    assert event.launch_ns is not None
    assert event.start_ns < event.launch_ns < event.end_ns
    t = np.array([event.start_ns, event.launch_ns - 1_000_000, event.end_ns - 1]) / NS
    before, _, after = rec.profile.speed_kmh_at(t)
    assert before == 0.0 and after > 0.0


def test_the_labels_and_the_truth_attachment_carry_the_faults(tmp_path):
    rec = clip("creep", Fault.FROZEN_HALF)
    path = tmp_path / "f.mcap"
    with path.open("wb") as out:
        write_synth_recording(rec, out)
    with path.open("rb") as stream:
        reader = RecordingReader(stream)
        labels = [m.message for m in reader.messages([topics.GROUND_TRUTH_LABEL])]
        truth = json.loads(reader.attachment_data(TRUTH_ATTACHMENT))
    half = len(rec) // 2
    assert list(labels[-1].faults) == ["frozen_half"]
    assert list(labels[0].faults) == []
    assert motion_state_from_proto(labels[-1].expected_state).value == "unknown"
    assert labels[-1].expected_reason == "frozen"
    assert labels[half].expected_reason == ""
    assert truth["faults"] == ["frozen_half"]
    assert [e["frame"] for e in truth["expected"]] == list(range(half + 1, len(rec)))


@pytest.mark.parametrize(
    "fault",
    [
        Fault.FROZEN,
        Fault.FROZEN_HALF,
        Fault.FROZEN_RING,
        Fault.DROPPED_FRAMES,
        Fault.DUPLICATED_FRAMES,
        Fault.TIME_JUMP,
        Fault.LENS_COVERED,
    ],
)
@pytest.mark.parametrize("scenario", ["idle", "creep"])
def test_known_camera_fault_gives_the_known_state(fault, scenario, tmp_path):
    # Written as a recording (JPEG q85) and replayed: the detector's answer on every frame
    # a fault acts on is the one the label expects.
    rec = clip(scenario, fault)
    path = tmp_path / "f.mcap"
    with path.open("wb") as out:
        write_synth_recording(rec, out)
    jsonl = tmp_path / "f.jsonl"
    run = CliRunner().invoke(main, ["replay", str(path), "--jsonl", str(jsonl)])
    assert run.exit_code == 0, run.output
    results = [json.loads(line) for line in jsonl.read_text().splitlines()]
    assert len(results) == len(rec)
    due = [(k, lab) for k, lab in enumerate(rec.labels) if lab.expected is not None]
    assert due
    for k, lab in due:
        assert (results[k]["state"], results[k]["reason"]) == ("unknown", lab.expected_reason), k


@pytest.mark.parametrize(
    ("fault", "scenario"),
    [
        (Fault.CAN_SILENCE, "idle"),
        (Fault.CCVS1_NOT_AVAILABLE, "idle"),
        (Fault.CAN_STUCK, "stop_and_go"),
        (Fault.AEBS_HELD_LAUNCH, "stop_and_go"),
        (Fault.OBD2_SLOW, "idle"),
    ],
)
def test_the_gate_holds_no_brake_back_while_moving_or_on_a_silent_bus(fault, scenario, tmp_path):
    """Each bus fault, replayed with its brake demands: no message is held back while the
    truck truly moves, and none while the bus gives no fresh valid speed."""
    rec = clip(scenario, fault, 4.0)
    path = tmp_path / "f.mcap"
    with path.open("wb") as out:
        write_synth_recording(rec, out)
    with path.open("rb") as stream:
        reader = RecordingReader(stream)
        labels = read_labels(reader)
        report = run_replay(reader, load_profile("default"))
    assert report.gate is not None
    decisions = report.gate.decisions
    assert decisions, "the fault clips carry brake demands"
    times = sorted(labels)
    for d in decisions:
        i = bisect.bisect_right(times, d.log_time)
        truth = labels[times[i - 1]] if i else None
        if truth is not None and truth.state == "moving" and truth.speed_kmh >= 0.3:
            assert not d.suppressed, d
        if d.suppressed:
            assert d.can_speed_kmh is not None  # a fresh valid speed was known
        if d.reason is GateReason.CAN_UNKNOWN:
            assert not d.suppressed
    if fault in (Fault.CAN_SILENCE, Fault.CCVS1_NOT_AVAILABLE):
        # While the bus gives no valid speed, nothing is held back, standing or not.
        assert any(d.reason is GateReason.CAN_UNKNOWN for d in decisions)
