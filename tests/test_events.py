"""False-braking events: found with the right kinds and times, none on consistent drives."""

from __future__ import annotations

import re

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.factories import make_result
from zsd_replay.detector.result import DetectorResult, MotionState, UnknownReason
from zsd_replay.errors import ConfigError
from zsd_replay.gate import BrakeRequestEvent, SpeedSample, run_gate
from zsd_replay.gate.events import Event, EventConfig, EventKind, Evidence, find_events

MS = 1_000_000
FRAME = 40 * MS  # 25 fps
CAN_PERIOD = 20 * MS  # CCVS1
T0 = 1_700_000_000 * 1_000_000_000  # log times are epoch nanoseconds in a recording
S, V, M, U = MotionState.STATIC, MotionState.VIBRATION, MotionState.MOVING, MotionState.UNKNOWN
CODE = {"s": S, "v": V, "m": M, "u": U, "w": U}  # w: unknown because of warm-up


def result(
    log_time: int, state: MotionState, reason: UnknownReason | None = None
) -> DetectorResult:
    return make_result(state, log_time, reason=reason, frame=(log_time - T0) // FRAME)


def drive(*segments: tuple[str, float | None]) -> tuple[list[DetectorResult], list[SpeedSample]]:
    """Results one frame apart from ``T0`` and CCVS1 speeds every 20 ms.

    Each segment is (states, CAN km/h): one frame per character of ``states`` (s static,
    v vibration, m moving, u unknown, w warm-up), with CAN reading the given speed meanwhile.
    """
    results: list[DetectorResult] = []
    speeds: list[SpeedSample] = []
    t = T0
    for states, speed in segments:
        for c in states:
            reason = UnknownReason.WARMUP if c == "w" else None
            results.append(result(t, CODE[c], reason))
            speeds.extend(
                SpeedSample(t + k * CAN_PERIOD, speed) for k in range(FRAME // CAN_PERIOD)
            )
            t += FRAME
    return results, speeds


def at(frame: int) -> int:
    return T0 + frame * FRAME


def kinds(events: list[Event]) -> list[EventKind]:
    return [e.kind for e in events]


# --- consistent drives: nothing to report -------------------------------------------------------


@pytest.mark.parametrize(
    "segments",
    [
        [("s" * 125, 0.0)],  # 5 s standing, CAN 0
        [("v" * 125, 0.0)],  # idling, cab shakes
        [("m" * 125, 20.0)],  # driving at 20 km/h
        [("m" * 50, 20.0), ("m" * 10, 1.0), ("s" * 60, 0.0), ("m" * 50, 25.0)],  # stop and go
        [("w" * 30 + "s" * 60, 0.0)],  # warm-up at the start is expected
    ],
)
def test_consistent_drive_has_no_events(segments: list[tuple[str, float]]) -> None:
    results, speeds = drive(*segments)
    requests = [BrakeRequestEvent(at(20), "aebs")] if segments[0][1] == 20.0 else []
    assert find_events(results, speeds, requests) == []


# --- disagreements ------------------------------------------------------------------------------


def test_can_zero_while_the_camera_sees_motion() -> None:
    # 1 s standing, then 1 s where the camera sees motion but CAN still says 0 (creeping below
    # the wheel-speed cutoff), then CAN shows the speed.
    results, speeds = drive(("s" * 25, 0.0), ("m" * 25, 0.0), ("m" * 25, 8.0))
    (event,) = find_events(results, speeds, [])
    assert event.kind is EventKind.CAN_ZERO_CAMERA_MOVING
    assert abs(event.start_ns - at(25)) <= FRAME
    assert abs(event.end_ns - at(49)) <= FRAME
    assert event.evidence.frames == 25
    assert event.evidence.states == (M,)
    assert event.evidence.mean_can_speed_kmh == 0.0
    assert event.evidence.max_mean_displacement_px == 3.0


def test_can_moving_while_the_camera_says_standing() -> None:
    results, speeds = drive(("m" * 25, 15.0), ("sv" * 10, 15.0), ("m" * 25, 15.0))
    (event,) = find_events(results, speeds, [])
    assert event.kind is EventKind.CAN_MOVING_CAMERA_STANDING
    assert (event.start_ns, event.end_ns) == (at(25), at(44))
    assert event.evidence.states == (S, V)
    assert event.evidence.mean_can_speed_kmh == 15.0
    assert event.evidence.max_mean_displacement_px == 0.4


def test_thresholds_leave_a_band_between_standing_and_moving() -> None:
    config = EventConfig()
    # 1 km/h: neither about 0 (<= 0.5) nor moving (>= 2): no disagreement either way.
    results, speeds = drive(("m" * 20 + "s" * 20, 1.0))
    assert find_events(results, speeds, [], config=config) == []
    results, speeds = drive(("m" * 20, config.near_zero_kmh), ("s" * 20, config.moving_kmh))
    assert kinds(find_events(results, speeds, [], config=config)) == [
        EventKind.CAN_ZERO_CAMERA_MOVING,
        EventKind.CAN_MOVING_CAMERA_STANDING,
    ]


@pytest.mark.parametrize(("n", "found"), [(1, False), (5, False), (6, True)])
def test_debounce(n: int, found: bool) -> None:
    # n frames span (n - 1) * 40 ms: 6 frames = 200 ms is the first to count.
    results, speeds = drive(("s" * 30, 0.0), ("m" * n, 0.0), ("s" * 30, 0.0))
    events = find_events(results, speeds, [])
    assert kinds(events) == ([EventKind.CAN_ZERO_CAMERA_MOVING] if found else [])


def test_flicker_is_merged_into_one_event() -> None:
    # Three 3-frame disagreements, two consistent frames apart: each alone is too short.
    flicker = "mmmss" * 2 + "mmm"
    results, speeds = drive(("s" * 30, 0.0), (flicker, 0.0), ("s" * 30, 0.0))
    (event,) = find_events(results, speeds, [])
    assert (event.start_ns, event.end_ns) == (at(30), at(42))
    assert event.evidence.frames == 9
    assert event.evidence.states == (M,)


def test_far_apart_disagreements_stay_apart_and_are_sorted() -> None:
    results, speeds = drive(
        ("s" * 25, 0.0), ("m" * 10, 0.0), ("m" * 50, 30.0), ("s" * 10, 30.0), ("m" * 25, 30.0)
    )
    events = find_events(results, speeds, [])
    assert kinds(events) == [
        EventKind.CAN_ZERO_CAMERA_MOVING,
        EventKind.CAN_MOVING_CAMERA_STANDING,
    ]
    assert [e.start_ns for e in events] == [at(25), at(85)]


def test_stale_can_speed_is_unknown_not_zero() -> None:
    results, _ = drive(("m" * 100, None))
    speeds = [SpeedSample(T0, 0.0)]  # CAN fell silent after one sample at 0 km/h
    events = find_events(results, speeds, [])
    (event,) = events
    # Only the first second (speed_stale_ns) counts as "CAN about 0".
    assert event.start_ns == at(0)
    assert event.end_ns == T0 + EventConfig().speed_stale_ns


def test_speed_is_joined_causally() -> None:
    # CAN reports 0 until the frame at 1 s, and 30 km/h from 1 ns after it: that frame must
    # still be joined with 0 km/h, however close the next sample is.
    results = [result(at(i), M) for i in range(26)]
    speeds = [SpeedSample(T0, 0.0), SpeedSample(at(25) + 1, 30.0)]
    (event,) = find_events(results, speeds, [])
    assert event.end_ns == at(25)


# --- brake requests -----------------------------------------------------------------------------


def test_brake_at_standstill_is_the_false_braking_candidate() -> None:
    results, speeds = drive(("s" * 100, 0.0))
    aebs = [BrakeRequestEvent(at(50), "aebs", "system_state=7 warning_level=3")]
    xbr = [BrakeRequestEvent(at(50) + k * 20 * MS, "xbr") for k in range(15)]  # 300 ms
    requests = sorted(aebs + xbr, key=lambda r: r.log_time)
    (event,) = find_events(results, speeds, requests)
    assert event.kind is EventKind.BRAKE_AT_STANDSTILL
    assert (event.start_ns, event.end_ns) == (at(50), at(50) + 14 * 20 * MS)
    assert event.evidence.requests == 16
    assert event.evidence.request_kinds == ("aebs", "xbr")
    assert event.evidence.frames == 8  # frames 50..57 were the newest at some request
    assert event.evidence.states == (S,)
    assert event.evidence.mean_can_speed_kmh == 0.0


def test_brake_at_standstill_on_can_alone_and_not_while_moving() -> None:
    results, speeds = drive(("m" * 50, 40.0), ("u" * 10, 0.0), ("m" * 50, 40.0))
    requests = [
        BrakeRequestEvent(at(20), "aebs"),  # moving, CAN 40: a real brake
        BrakeRequestEvent(at(55), "aebs"),  # camera blind, CAN 0: candidate on CAN
    ]
    events = find_events(results, speeds, requests, config=EventConfig(long_unknown_ns=10**12))
    (event,) = events
    assert event.kind is EventKind.BRAKE_AT_STANDSTILL
    assert event.start_ns == at(55)
    assert event.evidence.states == (U,)


def test_brake_with_a_stale_result_counts_on_can_only() -> None:
    # CAN 1 km/h is not "about 0", so only the camera could make this a candidate.
    results, speeds = drive(("s" * 10, 1.0))
    fresh = at(9) + EventConfig().stale_ns
    assert kinds(find_events(results, speeds, [BrakeRequestEvent(fresh, "xbr")])) == [
        EventKind.BRAKE_AT_STANDSTILL
    ]
    assert find_events(results, speeds, [BrakeRequestEvent(fresh + 1, "xbr")]) == []


def test_gate_suppressions_are_events() -> None:
    # Creeping at 5 km/h (under the gate's limit, so no CAN veto), then standing.
    results, speeds = drive(("m" * 25, 5.0), ("s" * 50, 0.0))
    requests = [BrakeRequestEvent(at(30) + k * 20 * MS, "xbr") for k in range(60)]
    decisions = run_gate(results, requests, speeds)
    suppressed = [d for d in decisions if d.suppressed]
    assert suppressed  # the stop is confirmed 400 ms after it began
    events = find_events(results, speeds, requests, decisions)
    assert kinds(events) == [EventKind.BRAKE_AT_STANDSTILL, EventKind.GATE_SUPPRESSION]
    gate_event = events[1]
    assert gate_event.start_ns == suppressed[0].log_time == at(35)
    assert gate_event.end_ns == suppressed[-1].log_time
    assert gate_event.evidence.requests == len(suppressed)
    assert gate_event.evidence.request_kinds == ("xbr",)
    assert gate_event.evidence.states == (S,)


# --- unknown spans ------------------------------------------------------------------------------


def test_long_unknown_and_warmup() -> None:
    results, speeds = drive(
        ("w" * 30, 0.0), ("s" * 25, 0.0), ("u" * 30, 0.0), ("s" * 10, 0.0), ("u" * 10, 0.0)
    )
    (event,) = find_events(results, speeds, [])
    assert event.kind is EventKind.LONG_UNKNOWN
    assert (event.start_ns, event.end_ns) == (at(55), at(84))
    assert event.evidence.unknown_reasons == (UnknownReason.FEW_TRACKS,)
    with_warmup = find_events(results, speeds, [], config=EventConfig(include_warmup=True))
    assert [(e.kind, e.start_ns) for e in with_warmup] == [
        (EventKind.LONG_UNKNOWN, at(0)),
        (EventKind.LONG_UNKNOWN, at(55)),
    ]
    assert with_warmup[0].evidence.unknown_reasons == (UnknownReason.WARMUP,)


def test_warmup_after_a_reset_is_reported() -> None:
    results, speeds = drive(("s" * 25, 0.0), ("w" * 30, 0.0), ("s" * 10, 0.0))
    (event,) = find_events(results, speeds, [])
    assert (event.kind, event.start_ns) == (EventKind.LONG_UNKNOWN, at(25))


# --- inputs, output, configuration --------------------------------------------------------------


def test_unordered_input_is_rejected() -> None:
    results, speeds = drive(("s" * 5, 0.0))
    with pytest.raises(ValueError, match="detector results out of order"):
        find_events(list(reversed(results)), speeds, [])


def test_summary_and_json() -> None:
    event = Event(
        T0 + 1_500 * MS,
        T0 + 2_000 * MS,
        EventKind.BRAKE_AT_STANDSTILL,
        Evidence(
            frames=3,
            requests=2,
            mean_can_speed_kmh=0.0,
            max_can_speed_kmh=0.4,
            states=(S, V),
            max_mean_displacement_px=0.4,
            request_kinds=("aebs", "xbr"),
        ),
    )
    line = event.summary(origin_ns=T0)
    assert "\n" not in line
    assert line.startswith("1.500-2.000 s (0.500 s) brake_at_standstill")
    assert "2 requests (aebs/xbr)" in line
    assert "CAN mean 0.0 km/h (max 0.4)" in line
    assert "camera static/vibration" in line
    assert event.to_json()["evidence"]["states"] == ["static", "vibration"]
    assert event.to_json()["kind"] == "brake_at_standstill"


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("near_zero_kmh", -1.0),
        ("near_zero_kmh", float("nan")),
        ("moving_kmh", 0.5),  # not above near_zero_kmh
        ("min_duration_ns", -1),
        ("min_duration_ns", 0.2),
        ("long_unknown_ns", "1s"),
        ("merge_gap_ns", True),
        ("stale_ns", 0),
        ("speed_stale_ns", 0),
        ("include_warmup", 1),
    ],
)
def test_config_rejects_bad_values(key: str, value: object) -> None:
    with pytest.raises(ConfigError, match=re.escape(f"events.{key} = {value!r}")):
        EventConfig(**{key: value})  # type: ignore[arg-type]


def test_config_from_mapping() -> None:
    assert EventConfig.from_mapping({"moving_kmh": 3}) == EventConfig(moving_kmh=3)
    with pytest.raises(ConfigError, match=r"events\.moving: unknown key"):
        EventConfig.from_mapping({"moving": 3})


# --- property -----------------------------------------------------------------------------------


@settings(max_examples=100, deadline=None)
@given(
    st.lists(
        st.tuples(st.sampled_from("svmu"), st.integers(min_value=1, max_value=40)),
        max_size=12,
    ),
    st.lists(st.integers(min_value=0, max_value=200), max_size=10),
)
def test_property_consistent_can_gives_no_disagreement(
    segments: list[tuple[str, int]], request_frames: list[int]
) -> None:
    # CAN agrees with the camera: 0 km/h while standing or blind, 20 km/h while moving.
    results, speeds = drive(*[(c * n, 20.0 if c == "m" else 0.0) for c, n in segments])
    requests = [BrakeRequestEvent(at(f), "aebs") for f in sorted(request_frames)]
    events = find_events(results, speeds, requests)
    assert events == sorted(events, key=lambda e: e.start_ns)
    for event in events:
        assert event.kind in (EventKind.LONG_UNKNOWN, EventKind.BRAKE_AT_STANDSTILL)
        assert event.start_ns <= event.end_ns
        if event.kind is EventKind.BRAKE_AT_STANDSTILL:
            assert M not in event.evidence.states or event.evidence.max_can_speed_kmh == 0.0
