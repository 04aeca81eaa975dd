"""The gate scored against the truth: harm while moving by band, benefit at standstill."""

from __future__ import annotations

from zsd_replay.detector.result import MotionState
from zsd_replay.evaluation.gate import gate_items, score_gate
from zsd_replay.evaluation.run import scenario_of
from zsd_replay.gate import GateAction, GateDecision, GateReason
from zsd_replay.recording.records import Truth

MS = 1_000_000


def decision(t: int, held: bool) -> GateDecision:
    action = GateAction.SUPPRESS if held else GateAction.PASS
    reason = GateReason.CONFIRMED_STANDING if held else GateReason.MOVING
    return GateDecision(t, action, reason, MotionState.STATIC, 0, 0.0)


def test_each_message_takes_the_truth_of_the_newest_frame_at_or_before_it() -> None:
    labels = {
        0: Truth("static", 0.0, ()),
        40 * MS: Truth("moving", 0.2, ("jpeg",)),
        80 * MS: Truth("moving", 0.5, ("jpeg",)),
        120 * MS: Truth("vibration", 0.0, ()),
    }
    decisions = [
        decision(-1, True),  # before any frame: not scored
        decision(10 * MS, True),  # static: benefit
        decision(45 * MS, True),  # moving at 0.2 km/h: harm below 0.3
        decision(80 * MS, True),  # moving at 0.5 km/h: harm from 0.3
        decision(90 * MS, False),
        decision(130 * MS, False),  # idling, passed: a benefit missed
    ]
    scores = score_gate(gate_items(decisions, labels, scenario="stop_and_go"))
    assert scores.moving.to_json() == {"messages": 3, "held": 2}
    assert scores.moving_by_band["0-0.3"].to_json() == {"messages": 1, "held": 1}
    assert scores.moving_by_band["0.3-1"].to_json() == {"messages": 2, "held": 1}
    assert scores.held_moving_from_0_3 == 1
    assert scores.standing.to_json() == {"messages": 2, "held": 1}
    assert scores.benefit == 0.5
    assert scores.standing_no_fault.to_json() == {"messages": 2, "held": 1}
    moving, standing = scores.by_group["+jpeg"]
    assert (moving.messages, standing.messages) == (3, 0)
    assert scores.by_group["stop_and_go"][1].held == 1


def test_scenario_is_the_name_up_to_the_seed(tmp_path) -> None:
    assert scenario_of(tmp_path / "stop_and_go-s1-osd+jpeg.mcap") == "stop_and_go"
    assert scenario_of(tmp_path / "idle_false_brake.mcap") == "idle_false_brake"


def test_the_benefit_without_faults_leaves_out_messages_a_fault_acted_on() -> None:
    """A frozen camera at a standstill must pass every brake: those messages count in the
    benefit's denominator, but not in the benefit where nothing failed."""
    labels = {
        0: Truth("static", 0.0, ()),
        40 * MS: Truth("static", 0.0, (), ("frozen",)),
    }
    decisions = [decision(10 * MS, True), decision(50 * MS, False), decision(60 * MS, False)]
    scores = score_gate(gate_items(decisions, labels, scenario="static"))
    assert scores.standing.to_json() == {"messages": 3, "held": 1}
    assert scores.standing_no_fault.to_json() == {"messages": 1, "held": 1}
    assert scores.to_json()["standing_no_fault"] == {"messages": 1, "held": 1}
    assert scores.by_group["!frozen"][1].to_json() == {"messages": 2, "held": 0}


def test_a_message_held_back_while_moving_at_a_speed_not_labelled_counts_as_at_speed() -> None:
    nan = float("nan")
    labels = {0: Truth("moving", nan, ()), 40 * MS: Truth("moving", 0.1, ())}
    decisions = [decision(10 * MS, True), decision(20 * MS, False), decision(45 * MS, True)]
    scores = score_gate(gate_items(decisions, labels, scenario="x"))
    assert scores.moving_by_band["speed not labelled"].held == 1
    assert scores.moving_by_band["speed not labelled"].messages == 2
    assert scores.moving_by_band["0-0.3"].held == 1
    assert scores.held_moving_from_0_3 == 1  # the one at 0.1 km/h is below it
