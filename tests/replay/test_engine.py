"""Replay: lockstep, causal joins, digests that repeat in any process or thread count."""

from __future__ import annotations

import dataclasses
import io
import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from tests.framegen import clip
from tests.recgen import PERIOD, START, write_recording
from zsd_replay.config import RoiConfig, RoiProfile, RoiRule, load_profile
from zsd_replay.errors import RecordingError
from zsd_replay.recording import RecordingMetadata, RecordingReader, RecordingWriter
from zsd_replay.recording import topics as t
from zsd_replay.recording.convert import detector_result_to_proto
from zsd_replay.recording.messages import CanFrame, SpeedSource, VehicleSpeed
from zsd_replay.replay import ReplayOptions, replay_steps, run_replay

ROOT = Path(__file__).parents[2]


@pytest.fixture(scope="module")
def moving_rec(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("rec") / "moving.mcap"
    return write_recording(path, clip(lambda i: (2.0 * i, 0.5 * i), frames=12), speed=lambda i: 0.0)


def _replay(path: Path, profile: str = "default", **kw):
    with path.open("rb") as f:
        return run_replay(RecordingReader(f), load_profile(profile), **kw)


def test_replay_gives_the_same_digest_twice(moving_rec):
    a, b = _replay(moving_rec), _replay(moving_rec)
    assert a.summary.frames == 12
    assert a.digest == b.digest
    assert a.summary.states["moving"] == 12 - 4


def test_profiles_give_different_configs_and_reports(moving_rec):
    a, b = _replay(moving_rec, "default"), _replay(moving_rec, "paper")
    assert a.config_digest != b.config_digest
    assert a.profile == "default" and b.profile == "paper"


SCRIPT = textwrap.dedent(
    """
    import sys, cv2
    cv2.setNumThreads(int(sys.argv[2]))
    from zsd_replay.config import load_profile
    from zsd_replay.recording import RecordingReader
    from zsd_replay.replay import run_replay
    with open(sys.argv[1], "rb") as f:
        print(run_replay(RecordingReader(f), load_profile("default")).digest)
    """
)


@pytest.mark.parametrize("threads", [1, 2, 4])
def test_digest_is_the_same_in_another_process_with_any_thread_count(moving_rec, threads):
    here = _replay(moving_rec).digest
    proc = subprocess.run(
        [sys.executable, "-c", SCRIPT, str(moving_rec), str(threads)],
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
    )
    assert proc.stdout.strip() == here


def test_the_speed_join_never_looks_ahead(tmp_path):
    """A speed that arrives just after frame k's log time reaches frame k + 1, not k."""
    frames = list(clip(lambda i: (0.0, 0.0), frames=6))
    path = write_recording(tmp_path / "s.mcap", frames)
    # Append a second file with speeds at frame 3 + 1 ns: rebuild with explicit messages.
    with path.open("rb") as f:
        reader = RecordingReader(f)
        msgs = list(reader.messages())
    out = tmp_path / "speed.mcap"
    meta = RecordingMetadata(
        vehicle_id="", camera_name="", width=352, height=288, roi_profile="default"
    )
    with out.open("wb") as f, RecordingWriter(f, metadata=meta) as w:
        for m in msgs:
            w.write(m.topic, m.message, log_time=m.log_time, publish_time=m.publish_time)
        ts = START + 3 * PERIOD + 1
        w.write_vehicle_speed(
            VehicleSpeed(
                timestamp=ts, speed_kmh=2.0, source=SpeedSource.SPEED_SOURCE_CCVS1, valid=True
            ),
            log_time=ts,
        )
    base = load_profile("paper")
    cfg = dataclasses.replace(
        base,
        roi=RoiConfig(
            default_profile="default",
            profiles={"default": RoiProfile(), "slow": RoiProfile(top=0.3)},
            rules=(RoiRule(profile="slow", speed_max_kmh=5.0),),
        ),
    )
    with out.open("rb") as f:
        steps = list(replay_steps(RecordingReader(f), cfg))
    assert [s.result.roi_profile for s in steps] == ["default"] * 4 + ["slow"] * 2
    assert steps[3].speed is None and steps[4].speed is not None
    assert steps[4].signals.speed_kmh == 2.0 and steps[4].signals.speed_source == "ccvs1"


def test_start_and_end_bound_the_frames(moving_rec):
    opts = ReplayOptions(start=START + 2 * PERIOD, end=START + 8 * PERIOD)
    report = _replay(moving_rec, options=opts)
    assert report.summary.frames == 6
    assert report.summary.spans[0].start_time == START + 2 * PERIOD


def test_results_mcap_carries_results_overlays_and_config(moving_rec, tmp_path):
    out = io.BytesIO()
    jsonl = io.StringIO()
    report = _replay(moving_rec, results=out, jsonl=jsonl)
    out.seek(0)
    reader = RecordingReader(out)
    counts = {ti.topic: ti.message_count for ti in reader.summary().topics}
    assert counts == {t.DETECTOR_RESULT: 12, t.CAMERA_ANNOTATIONS: 12}
    assert "mean_threshold_px" in (reader.config_text() or "")
    lines = [json.loads(x) for x in jsonl.getvalue().splitlines()]
    assert [x["state"] for x in lines].count("moving") == report.summary.states["moving"]
    anns = [m.message for m in reader.messages([t.CAMERA_ANNOTATIONS])]
    assert len(anns[0].points) == 1  # frame 0: the ROI box only, nothing matched yet
    assert len(anns[-1].points) > 2  # the ROI box, the keypoints and trajectories
    kinds = {p.type for p in anns[-1].points}
    assert kinds == {2, 1, 3}  # LINE_LOOP, POINTS, LINE_STRIP


def test_copy_inputs_puts_everything_in_one_file(moving_rec):
    out = io.BytesIO()
    _replay(moving_rec, results=out, copy_inputs=True)
    out.seek(0)
    topics = {ti.topic for ti in RecordingReader(out).summary().topics}
    assert {t.CAMERA_IMAGE, t.VEHICLE_SPEED, t.DETECTOR_RESULT} <= topics


def test_live_results_are_compared_and_differences_reported(moving_rec, tmp_path):
    with moving_rec.open("rb") as f:
        steps = list(replay_steps(RecordingReader(f), load_profile("default")))
        f.seek(0)
        msgs = list(RecordingReader(f).messages())
    out = tmp_path / "live.mcap"
    meta = RecordingMetadata(
        vehicle_id="", camera_name="", width=352, height=288, roi_profile="default"
    )
    with out.open("wb") as f, RecordingWriter(f, metadata=meta) as w:
        for m in msgs:
            w.write(m.topic, m.message, log_time=m.log_time, publish_time=m.publish_time)
        for s in steps:
            r = s.result
            if s.index == 7:  # the live run said static here
                from zsd_replay.detector import MotionState

                r = dataclasses.replace(r, state=MotionState.STATIC)
            w.write_detector_result(
                detector_result_to_proto(r, timestamp=s.log_time), log_time=s.log_time, live=True
            )
    report = _replay(out)
    assert report.live is not None
    assert report.live.compared == 12
    assert report.live.differing == 1
    diff = report.live.first[0]
    assert (diff.frame, diff.live_state, diff.replay_state) == (7, "static", "moving")
    assert diff.fields == ("state",)


def test_a_recording_without_a_camera_nor_vehicle_signals_lists_its_topics(tmp_path):
    # Raw CAN frames alone: nothing a replay reads (a camera-less segment of the recorder
    # carries the decoded signals too, and replays as CAN only: tests/replay/test_can_only.py)
    path = tmp_path / "nocam.mcap"
    meta = RecordingMetadata(vehicle_id="", camera_name="", width=0, height=0, roi_profile="")
    with path.open("wb") as f, RecordingWriter(f, metadata=meta) as w:
        w.write_can_frame(CanFrame(timestamp=1, arbitration_id=0x18FEF100), log_time=1)
    with pytest.raises(RecordingError, match=r"no foxglove.CompressedImage.*/can/raw"):
        _replay(path)
    with path.open("rb") as f, pytest.raises(RecordingError, match="not a foxglove"):
        run_replay(RecordingReader(f), load_profile("default"), ReplayOptions(camera_topic="/cam"))


def zsd(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "zsd_replay", *args], capture_output=True, text=True, timeout=300
    )


def test_replay_command_writes_outputs_and_prints_the_digest(moving_rec, tmp_path):
    out, jl = tmp_path / "res.mcap", tmp_path / "res.jsonl"
    proc = zsd("replay", str(moving_rec), "-o", str(out), "--jsonl", str(jl), "--json")
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert report["digest"] == _replay(moving_rec).digest
    assert out.stat().st_size > 0 and len(jl.read_text().splitlines()) == 12
    proc = zsd("replay", str(moving_rec), "--start", "0.2", "--end", "0.4")
    assert proc.returncode == 0 and "5 frames" in proc.stdout


@pytest.mark.parametrize(
    ("make", "expected"),
    [
        (lambda p: None, "no such file"),
        (lambda p: p.write_bytes(b"garbage" * 50), "MCAP"),
        (lambda p: p.write_bytes(b""), ""),
    ],
    ids=["missing", "not-mcap", "empty"],
)
def test_replay_of_a_bad_file_fails_in_one_line(tmp_path, make, expected):
    path = tmp_path / "bad.mcap"
    make(path)
    proc = zsd("replay", str(path))
    assert proc.returncode == 1
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert str(path) in proc.stderr and expected in proc.stderr


def test_bad_time_is_one_line(moving_rec):
    proc = zsd("replay", str(moving_rec), "--start", "soon")
    assert proc.returncode == 1 and "time 'soon'" in proc.stderr


def test_replay_runs_the_gate_over_brake_requests(tmp_path):
    still = write_recording(
        tmp_path / "still.mcap",
        clip(lambda i: (0.0, 0.0), frames=20),
        speed=lambda i: 0.0,
        brake_frames=[6, 7, 18],  # frame 6 starts a demand (7 continues it), 18 a new one
    )
    moving = write_recording(
        tmp_path / "moving.mcap",
        clip(lambda i: (3.0 * i, 0.0), frames=20),
        speed=lambda i: 0.0,
        brake_frames=[18],
    )
    out = io.BytesIO()
    report = _replay(still, results=out)
    assert report.gate is not None
    decisions = report.gate.decisions
    # the demand at frame 6 meets a stop not confirmed yet (400 ms); frame 7 continues it
    # and is decided again (same answer); the one at 18 meets a confirmed stop
    assert [d.reason.value for d in decisions] == [
        "not_confirmed",
        "not_confirmed",
        "confirmed_standing",
    ]
    assert [d.suppressed for d in decisions] == [False, False, True]
    assert report.gate_suppressions == 1
    assert report.gate_changes == 2  # frame 7 repeats frame 6's decision: not recorded
    out.seek(0)
    recorded = [m.message for m in RecordingReader(out).messages([t.GATE_DECISION])]
    assert [m.action for m in recorded] == [1, 2]  # PASS, SUPPRESS
    moved = _replay(moving)
    assert moved.gate is not None
    assert [d.reason.value for d in moved.gate.decisions] == ["moving"]
    assert moved.gate_suppressions == 0


def test_a_frame_that_does_not_decode_is_unknown_and_the_gate_passes_at_once(tmp_path):
    # A confirmed stop with a demand held back; frames 20-22 arrive but do not decode (a
    # torn buffer). Skipped, they left the last standing answer to hold the demand back
    # for up to 200 ms more; each is a camera fault the gate must see at its own time.
    rec = write_recording(
        tmp_path / "torn.mcap",
        clip(lambda i: (0.0, 0.0), frames=30),
        speed=lambda i: 0.0,
        brake_frames=range(15, 30),
        unreadable=[20, 21, 22],
    )
    report = _replay(rec, keep_results=True)
    assert report.undecodable_frames == 3
    by_time = {r.log_time: r for r in report.results}
    torn = [by_time[START + i * PERIOD] for i in (20, 21, 22)]
    assert all(r.state.value == "unknown" and r.reason.value == "bad_frame" for r in torn)
    assert report.gate is not None
    decided = {d.log_time: d for d in report.gate.decisions}
    at = [decided[START + i * PERIOD + 1] for i in range(15, 30)]  # AEBS1 1 ns after each frame
    assert [d.suppressed for d in at[:5]] == [True] * 5  # frames 15-19: a confirmed stop
    assert not any(d.suppressed for d in at[5:8])  # the torn frames: unknown, passed
    assert all(d.reason.value == "unknown" for d in at[5:8])
    # frame 23 comes four periods after the window's last frame: the window restarts
    assert by_time[START + 23 * PERIOD].reason.value == "frame_gap"
