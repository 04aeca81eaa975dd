"""The AEB gate: truth table, confirmation, fail-safe release, causality and properties."""

from __future__ import annotations

import itertools
import math
import re
from dataclasses import dataclass

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.factories import make_result
from zsd_replay.detector.result import DetectorResult, MotionState
from zsd_replay.errors import ConfigError
from zsd_replay.gate import (
    AebGate,
    BrakeRequestEvent,
    GateAction,
    GateConfig,
    GateReason,
    SpeedSample,
    brake_request_from_xbr,
    brake_requests_from_aebs,
    is_standing,
    run_gate,
    speed_sample,
)
from zsd_replay.vehicle import AebsState, ObdSpeed, WheelSpeed, XbrRequest

MS = 1_000_000
FRAME = 40 * MS  # 25 fps
S, V, M, U = MotionState.STATIC, MotionState.VIBRATION, MotionState.MOVING, MotionState.UNKNOWN


def result(log_time: int, state: MotionState, valid: bool | None = None) -> DetectorResult:
    return make_result(
        state, log_time, valid=valid, mean_displacement_px=2.0 if state is M else 0.05
    )


def frames(states: str, start: int = 0) -> list[DetectorResult]:
    """One result per character, one frame apart: s static, v vibration, m moving, u unknown."""
    code = {"s": S, "v": V, "m": M, "u": U}
    return [result(start + i * FRAME, code[c]) for i, c in enumerate(states)]


def fed(results: list[DetectorResult], config: GateConfig | None = None) -> AebGate:
    gate = AebGate(config)
    for r in results:
        gate.observe(r)
    return gate


# --- the truth table ----------------------------------------------------------------------------

# History before the last result: standing from 0 to 480 ms (confirmed once the last result at
# 520 ms is standing too: span 520 ms >= 400 ms) or only from 360 ms (span 160 ms: not confirmed).
LAST_T = 520 * MS


@pytest.mark.parametrize("state", [S, V, M, U])
@pytest.mark.parametrize("valid", [True, False])
@pytest.mark.parametrize("age", ["fresh", "stale", "missing"])
@pytest.mark.parametrize("confirmed", [True, False])
@pytest.mark.parametrize("can", [None, 0.0, 9.9, 10.1, 50.0])
def test_truth_table(
    state: MotionState, valid: bool, age: str, confirmed: bool, can: float | None
) -> None:
    config = GateConfig()
    if age == "missing":
        history: list[DetectorResult] = []
    else:
        start = 0 if confirmed else 360 * MS
        history = [result(t, S) for t in range(start, LAST_T, FRAME)]
        history.append(result(LAST_T, state, valid))
    request_t = LAST_T + (config.stale_ns + 1 if age == "stale" else 0)
    decision = fed(history, config).decide(request_t, can)

    standing = state in (S, V) and valid
    # When in doubt, brake: an unknown CAN speed is no evidence of a standstill.
    can_low = can is not None and can <= config.max_can_speed_kmh
    should_suppress = standing and age == "fresh" and confirmed and can_low
    assert decision.suppressed is should_suppress
    assert decision.action is (GateAction.SUPPRESS if should_suppress else GateAction.PASS)
    assert decision.log_time == request_t
    assert decision.can_speed_kmh == can

    if age == "missing":
        expected = GateReason.NO_RESULT
    elif age == "stale":
        expected = GateReason.STALE
    elif state is M:
        expected = GateReason.MOVING
    elif not standing:
        expected = GateReason.UNKNOWN
    elif not confirmed:
        expected = GateReason.NOT_CONFIRMED
    elif can is None:
        expected = GateReason.CAN_UNKNOWN
    elif not can_low:
        expected = GateReason.CAN_MOVING
    else:
        expected = GateReason.CONFIRMED_STANDING
    assert decision.reason is expected
    if age != "missing":
        assert decision.detector_state is state
        assert decision.result_log_time == LAST_T


def test_staleness_boundary_is_inclusive() -> None:
    gate = fed(frames("s" * 12))
    last = 11 * FRAME
    assert gate.decide(last + GateConfig().stale_ns, 0.0).suppressed
    assert gate.decide(last + GateConfig().stale_ns + 1, 0.0).reason is GateReason.STALE


# --- confirmation and release -------------------------------------------------------------------


def test_confirmation_needs_the_whole_span() -> None:
    # 10 frame intervals = 400 ms: the 11th standing frame confirms, the 10th does not.
    gate = fed(frames("s" * 10))
    assert gate.decide(9 * FRAME, 0.0).reason is GateReason.NOT_CONFIRMED
    gate.observe(result(10 * FRAME, V))  # static and vibration both count as standing
    decision = gate.decide(10 * FRAME, 0.0)
    assert decision.suppressed
    assert decision.standing_since_ns == 0


def test_one_standing_frame_after_motion_never_suppresses() -> None:
    gate = fed(frames("s" * 20 + "m" + "s"))
    decision = gate.decide(21 * FRAME, 0.0)
    assert decision.reason is GateReason.NOT_CONFIRMED
    assert decision.standing_since_ns == 21 * FRAME


def test_single_moving_frame_while_suppressing_passes_at_once_and_resets() -> None:
    gate = fed(frames("s" * 20))
    assert gate.decide(19 * FRAME, 0.0).suppressed
    gate.observe(result(20 * FRAME, M))
    assert gate.decide(20 * FRAME, 0.0).reason is GateReason.MOVING
    for i in range(21, 31):  # 10 standing frames: span 360 ms, not yet confirmed
        gate.observe(result(i * FRAME, S))
        assert not gate.decide(i * FRAME, 0.0).suppressed
    gate.observe(result(31 * FRAME, S))
    assert gate.decide(31 * FRAME, 0.0).suppressed


def test_unknown_while_suppressing_passes_and_strict_release() -> None:
    gate = fed(frames("s" * 20 + "u"))
    assert gate.decide(20 * FRAME, 0.0).reason is GateReason.UNKNOWN
    gate.observe(result(21 * FRAME, S))
    assert gate.decide(21 * FRAME, 0.0).reason is GateReason.NOT_CONFIRMED


def test_invalid_standing_result_is_unknown() -> None:
    gate = fed([*frames("s" * 20), result(20 * FRAME, S, valid=False)])
    assert gate.decide(20 * FRAME, 0.0).reason is GateReason.UNKNOWN


@pytest.mark.parametrize("unknowns", [1, 2])
def test_release_frames_tolerates_a_short_blind_spell(unknowns: int) -> None:
    config = GateConfig(release_frames=3)
    gate = fed(frames("s" * 20 + "u" * unknowns), config)
    assert gate.decide((19 + unknowns) * FRAME, 0.0).reason is GateReason.UNKNOWN  # never delayed
    gate.observe(result((20 + unknowns) * FRAME, S))
    decision = gate.decide((20 + unknowns) * FRAME, 0.0)
    assert decision.suppressed
    assert decision.standing_since_ns == 0


def test_release_frames_releases_after_enough_unknowns() -> None:
    config = GateConfig(release_frames=3)
    gate = fed(frames("s" * 20 + "uuu" + "s"), config)
    assert gate.decide(23 * FRAME, 0.0).reason is GateReason.NOT_CONFIRMED


def test_release_frames_never_tolerates_moving() -> None:
    config = GateConfig(release_frames=5)
    gate = fed(frames("s" * 20 + "m" + "s"), config)
    assert gate.decide(21 * FRAME, 0.0).reason is GateReason.NOT_CONFIRMED


def test_release_frames_does_not_help_before_confirmation() -> None:
    config = GateConfig(release_frames=5)
    gate = fed(frames("sssss" + "u" + "s" * 6), config)
    # The span restarted after the unknown frame: 6 standing frames are not 400 ms.
    assert gate.decide(11 * FRAME, 0.0).reason is GateReason.NOT_CONFIRMED
    assert gate.standing_since_ns == 6 * FRAME


def test_a_gap_in_results_restarts_confirmation() -> None:
    config = GateConfig()
    results = frames("s" * 20)
    late = 19 * FRAME + config.stale_ns + 1
    gate = fed([*results, result(late, S)], config)
    decision = gate.decide(late, 0.0)
    assert decision.reason is GateReason.NOT_CONFIRMED
    assert decision.standing_since_ns == late


def test_can_veto_and_nan_speed() -> None:
    gate = fed(frames("s" * 20))
    assert gate.decide(19 * FRAME, 10.0).suppressed  # the limit itself still suppresses
    assert gate.decide(19 * FRAME, 10.01).reason is GateReason.CAN_MOVING
    assert gate.decide(19 * FRAME, math.inf).reason is GateReason.CAN_MOVING
    nan = gate.decide(19 * FRAME, math.nan)
    assert not nan.suppressed  # not a speed: unknown, and unknown passes
    assert nan.reason is GateReason.CAN_UNKNOWN
    assert nan.can_speed_kmh is None


def test_decide_does_not_change_state() -> None:
    gate = fed(frames("s" * 20))
    first = gate.decide(19 * FRAME, 50.0)
    assert gate.decide(19 * FRAME, 0.0).suppressed
    assert gate.decide(19 * FRAME, 50.0) == first


def test_results_out_of_order_are_rejected() -> None:
    gate = fed(frames("ss"))
    with pytest.raises(ValueError, match="out of order"):
        gate.observe(result(0, S))


def test_decide_before_the_newest_result_is_rejected() -> None:
    gate = fed(frames("ss"))
    with pytest.raises(ValueError, match="not causal"):
        gate.decide(FRAME - 1, 0.0)


# --- run_gate -----------------------------------------------------------------------------------


def test_run_gate_is_causal_and_uses_the_newest_speed() -> None:
    results = frames("s" * 20 + "m" * 5)
    requests = [
        BrakeRequestEvent(5 * FRAME, "aebs"),  # not confirmed yet
        BrakeRequestEvent(15 * FRAME, "xbr"),  # confirmed, CAN 0
        BrakeRequestEvent(17 * FRAME, "xbr"),  # CAN now 30 km/h
        BrakeRequestEvent(19 * FRAME, "xbr"),  # CAN back to 0, but 30 km/h was 120 ms ago
        BrakeRequestEvent(20 * FRAME, "xbr"),  # sees the moving frame of the same time
    ]
    speeds = [
        SpeedSample(0, 0.0),
        SpeedSample(16 * FRAME, 30.0),
        SpeedSample(18 * FRAME, 0.0),
        SpeedSample(19 * FRAME + 1, 40.0),  # after the request at 19: must not be seen
    ]
    decisions = run_gate(results, requests, speeds)
    assert [d.reason for d in decisions] == [
        GateReason.NOT_CONFIRMED,
        GateReason.CONFIRMED_STANDING,
        GateReason.CAN_MOVING,
        GateReason.CAN_MOVING,  # a speed above the limit in the last 2 s vetoes
        GateReason.MOVING,
    ]
    assert [d.log_time for d in decisions] == [r.log_time for r in requests]
    assert [d.request_kind for d in decisions] == [r.kind for r in requests]
    assert decisions[3].can_speed_kmh == 0.0
    assert decisions[4].can_speed_kmh == 40.0


def _can_verdicts(speeds: list[SpeedSample], at: list[int]) -> list[GateReason]:
    """The gate's reasons at times ``at`` over a confirmed stop (results every frame), CAN
    side only."""
    end = max(at) + FRAME
    results = [result(t, S) for t in range(0, end, FRAME)]
    return [d.reason for d in run_gate(results, [BrakeRequestEvent(t, "xbr") for t in at], speeds)]


def test_a_speed_far_above_the_limit_vetoes_for_as_long_as_a_truck_needs_to_stop_from_it() -> None:
    # 60 km/h, then the bus reads 0 from 100 ms on: no truck stops from 60 km/h in 0.1 s
    # (at 2.5 m/s^2 it needs 6.7 s), so the 0 is a fault and the veto holds that long.
    speeds = [
        SpeedSample(0, 60.0),
        *(SpeedSample(t, 0.0) for t in range(100 * MS, 9_000 * MS, 100 * MS)),
    ]
    reasons = _can_verdicts(speeds, [2_100 * MS, 6_600 * MS, 6_700 * MS])
    assert reasons == [GateReason.CAN_MOVING, GateReason.CAN_MOVING, GateReason.CONFIRMED_STANDING]
    # From just above the limit the 2 s window is the longer, as before.
    speeds = [
        SpeedSample(0, 10.5),
        *(SpeedSample(t, 0.0) for t in range(100 * MS, 4_000 * MS, 100 * MS)),
    ]
    assert _can_verdicts(speeds, [1_900 * MS, 2_000 * MS]) == [
        GateReason.CAN_MOVING,
        GateReason.CONFIRMED_STANDING,
    ]


def test_a_negative_speed_is_a_speed_backwards_and_minus_infinity_is_above_any_limit() -> None:
    # A signed DBC signal reads reversing as negative: 12 km/h backwards is moving.
    at = [1_000 * MS]
    assert _can_verdicts([SpeedSample(0, -12.0)], at) == [GateReason.CAN_MOVING]
    assert _can_verdicts([SpeedSample(0, -math.inf)], at) == [GateReason.CAN_MOVING]
    assert _can_verdicts([SpeedSample(0, -3.0)], at) == [GateReason.CONFIRMED_STANDING]
    decision = run_gate(
        frames("s" * 30), [BrakeRequestEvent(25 * FRAME, "xbr")], [SpeedSample(0, -3.0)]
    )
    assert decision[0].can_speed_kmh == 3.0


def test_one_source_in_doubt_is_doubt_whatever_another_says() -> None:
    at = [1_000 * MS]
    both = [
        SpeedSample(t, None if src == "ccvs1" else 0.0, src)
        for t in range(0, 1_000 * MS, 100 * MS)
        for src in ("ccvs1", "obd2")
    ]
    # CCVS1 reads "not available" while OBD-II answers 0: doubt, whichever spoke last.
    assert _can_verdicts(both, at) == [GateReason.CAN_UNKNOWN]
    assert _can_verdicts(sorted(both, key=lambda s: (s.log_time, s.source != "obd2")), at) == [
        GateReason.CAN_UNKNOWN
    ]
    # A source that went quiet says nothing now: the fresh one decides.
    quiet = [
        SpeedSample(0, None, "ccvs1"),
        *(SpeedSample(t, 0.0, "obd2") for t in range(0, 1_000 * MS, 100 * MS)),
    ]
    assert _can_verdicts(quiet, [1_500 * MS]) == [GateReason.CONFIRMED_STANDING]
    # Two DBC messages that carry a speed are two sources: one's doubt is not hidden by
    # the other's value (both were "dbc" to the join, and the newer one decided).
    dbc = [SpeedSample(900 * MS, None, "dbc", 0x100), SpeedSample(901 * MS, 0.0, "dbc", 0x200)]
    assert _can_verdicts(dbc, at) == [GateReason.CAN_UNKNOWN]
    # Two valid sources that disagree: the higher speed counts.
    split = [SpeedSample(900 * MS, 0.0, "ccvs1"), SpeedSample(950 * MS, 12.0, "obd2")]
    assert _can_verdicts(split, at) == [GateReason.CAN_MOVING]
    split = [SpeedSample(900 * MS, 0.0, "ccvs1"), SpeedSample(950 * MS, 4.0, "obd2")]
    decision = run_gate(frames("s" * 30), [BrakeRequestEvent(25 * FRAME, "xbr")], split)
    assert decision[0].suppressed and decision[0].can_speed_kmh == 4.0


def test_run_gate_before_any_result_and_without_speeds() -> None:
    decisions = run_gate(frames("ss", start=FRAME), [BrakeRequestEvent(0, "aebs")])
    assert decisions[0].reason is GateReason.NO_RESULT
    assert decisions[0].can_speed_kmh is None


@pytest.mark.parametrize("stream", ["results", "requests", "speeds"])
def test_run_gate_rejects_unordered_streams(stream: str) -> None:
    results = frames("sss")
    requests = [BrakeRequestEvent(FRAME, "aebs"), BrakeRequestEvent(2 * FRAME, "aebs")]
    speeds = [SpeedSample(0, 0.0), SpeedSample(FRAME, 0.0)]
    if stream == "results":
        results.reverse()
    elif stream == "requests":
        requests.reverse()
    else:
        speeds.reverse()
    with pytest.raises(ValueError, match="out of order"):
        run_gate(results, requests, speeds)


# --- feeding requests and speeds from decoded CAN records ---------------------------------------


def aebs(system_state: int) -> AebsState:
    return AebsState(system_state=system_state, warning_level=2)


def test_brake_requests_from_aebs_edges_and_every_frame() -> None:
    states = [(i * 50 * MS, aebs(s)) for i, s in enumerate([3, 5, 6, 7, 7, 3, 7, 14])]
    edges = list(brake_requests_from_aebs(states, edges_only=True))
    assert [r.log_time for r in edges] == [100 * MS, 300 * MS]
    assert all(r.kind == "aebs" for r in edges)
    assert "system_state=6" in edges[0].detail
    # By default every frame that carries a demand: each is decided on its own.
    every = list(brake_requests_from_aebs(states))
    assert [r.log_time for r in every] == [100 * MS, 150 * MS, 200 * MS, 300 * MS]


def xbr(accel: float | None) -> XbrRequest:
    return XbrRequest(accel, 0, 1, 2, None, 0, True)


def test_brake_request_from_xbr_only_for_a_deceleration() -> None:
    request = brake_request_from_xbr(7, xbr(-3.5))
    assert request is not None
    assert (request.log_time, request.kind) == (7, "xbr")
    assert "-3.500" in request.detail
    assert brake_request_from_xbr(7, xbr(0.0)) is None
    assert brake_request_from_xbr(7, xbr(None)) is None


def test_speed_sample_from_can_records() -> None:
    assert speed_sample(1, WheelSpeed(12.5, 3200, True, 0)) == SpeedSample(1, 12.5, "ccvs1")
    assert speed_sample(2, WheelSpeed(None, 0xFFFF, False, 0)) == SpeedSample(2, None, "ccvs1")
    assert speed_sample(3, ObdSpeed(7.0, 0x7E8)) == SpeedSample(3, 7.0, "obd2")


def test_decision_json() -> None:
    decision = fed(frames("s" * 20)).decide(19 * FRAME, 1.5)
    assert decision.to_json() == {
        "log_time": 19 * FRAME,
        "action": "suppress",
        "reason": "confirmed_standing",
        "detector_state": "static",
        "standing_since_ns": 0,
        "can_speed_kmh": 1.5,
        "result_log_time": 19 * FRAME,
        "request_kind": None,
    }


# --- configuration ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("confirm_ns", 0),
        ("confirm_ns", -1),
        ("confirm_ns", 0.5),
        ("confirm_ns", True),
        ("stale_ns", 0),
        ("stale_ns", "200"),
        ("release_frames", 0),
        ("release_frames", 51),
        ("max_can_speed_kmh", -0.1),
        ("max_can_speed_kmh", math.nan),
        ("max_can_speed_kmh", math.inf),
        ("max_can_speed_kmh", 50.0),  # no standstill gate at 50 km/h
        ("confirm_ns", 86_400_000 * MS),  # a confirm time of a day
        ("stale_ns", 10_000 * MS),  # a result 10 s old says nothing of now
        ("can_veto_ns", 1_900 * MS),  # never under 2 s
        ("confirm_ns", 100 * MS),  # not even one trajectory window
        ("stale_ns", 20 * MS),
        ("release_frames", 6),
        ("can_veto_ns", 0),
        ("speed_stale_ns", 5_000 * MS),
        ("has_can_speed", "yes"),
        ("max_can_speed_kmh", "10"),
    ],
)
def test_config_rejects_bad_values(key: str, value: object) -> None:
    with pytest.raises(ConfigError, match=re.escape(f"gate.{key} = {value!r}")):
        GateConfig(**{key: value})  # type: ignore[arg-type]


def test_config_from_mapping() -> None:
    config = GateConfig.from_mapping({"confirm_ns": 600 * MS, "max_can_speed_kmh": 5})
    assert config == GateConfig(confirm_ns=600 * MS, max_can_speed_kmh=5)
    with pytest.raises(ConfigError, match=r"gate\.confirm_ms: unknown key"):
        GateConfig.from_mapping({"confirm_ms": 400})


# --- properties ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class Scenario:
    results: list[DetectorResult]
    requests: list[BrakeRequestEvent]
    speeds: list[SpeedSample]


@st.composite
def scenarios(draw: st.DrawFn) -> Scenario:
    """Interleaved results, requests and speeds with small, sometimes repeated, steps."""
    steps = draw(
        st.lists(
            st.tuples(
                st.sampled_from(["result", "request", "speed"]),
                st.sampled_from([0, 10 * MS, 40 * MS, 40 * MS, 40 * MS, 120 * MS, 250 * MS]),
                st.sampled_from([S, S, S, V, M, U]),
                st.booleans(),
                st.sampled_from([None, 0.0, 3.0, 10.0, 25.0, 60.0, -12.0, -3.0]),
                st.sampled_from(["ccvs1", "ccvs1", "obd2"]),
            ),
            max_size=80,
        )
    )
    t = 0
    results: list[DetectorResult] = []
    requests: list[BrakeRequestEvent] = []
    speeds: list[SpeedSample] = []
    for kind, dt, state, invalid, speed, source in steps:
        t += dt
        if kind == "result":
            if results and results[-1].log_time == t:
                t += 1  # results strictly ordered, so a standing span has one start
            results.append(result(t, state, valid=not (invalid and state is not U)))
        elif kind == "request":
            requests.append(BrakeRequestEvent(t, "xbr"))
        else:
            speeds.append(SpeedSample(t, speed, source))
    return Scenario(results, requests, speeds)


def strict_may_suppress(results: list[DetectorResult], t: int, config: GateConfig) -> bool:
    """The spec's condition on the camera side, computed from scratch (release_frames = 1)."""
    seen = [r for r in results if r.log_time <= t]
    if not seen or t - seen[-1].log_time > config.stale_ns or not is_standing(seen[-1]):
        return False
    newest = seen[-1].log_time
    start = newest
    for prev, cur in zip(reversed(seen[:-1]), reversed(seen), strict=False):
        if not is_standing(prev) or cur.log_time - prev.log_time > config.stale_ns:
            break
        start = prev.log_time
    in_span = [r for r in seen if newest - config.confirm_ns <= r.log_time]
    return newest - start >= config.confirm_ns and all(is_standing(r) for r in in_span)


def vetoes(sample: SpeedSample, t: int, config: GateConfig) -> bool:
    """Whether a valid speed above the limit still vetoes at ``t``: for ``can_veto_ns``, or
    as long as a truck needs to stop from it at 2.5 m/s^2 if that is longer."""
    v = sample.speed_kmh
    if v is None or math.isnan(v) or abs(v) <= config.max_can_speed_kmh:
        return False
    hold = max(config.can_veto_ns, math.ceil(min(abs(v), 300.0) / 3.6 / 2.5 * 1e9))
    return sample.log_time <= t < sample.log_time + hold


def can_allows(speeds: list[SpeedSample], t: int, config: GateConfig) -> bool:
    """The spec's CAN side, from scratch: some source's newest sample is fresh, every fresh
    one is valid and at or below the limit (in magnitude), and no valid speed above the
    limit still vetoes."""
    seen = [s for s in speeds if s.log_time <= t]
    newest = {s.source: s for s in seen}  # each source's newest sample
    fresh = [s for s in newest.values() if t - s.log_time <= config.speed_stale_ns]
    if not fresh:
        return False
    for s in fresh:
        if s.speed_kmh is None or math.isnan(s.speed_kmh):
            return False
        if abs(s.speed_kmh) > config.max_can_speed_kmh:
            return False
    return not any(vetoes(s, t, config) for s in seen)


@settings(max_examples=300, deadline=None)
@given(scenarios())
def test_property_strict_gate_suppresses_exactly_when_the_camera_confirms(sc: Scenario) -> None:
    config = GateConfig()
    decisions = run_gate(sc.results, sc.requests, sc.speeds, config=config)
    assert len(decisions) == len(sc.requests)
    for request, decision in zip(sc.requests, decisions, strict=True):
        expected = strict_may_suppress(sc.results, request.log_time, config) and can_allows(
            sc.speeds, request.log_time, config
        )
        assert decision.suppressed is expected, (request, decision)


@settings(max_examples=300, deadline=None)
@given(scenarios(), st.integers(min_value=1, max_value=4))
def test_property_hysteresis_never_suppresses_on_motion_or_doubt(
    sc: Scenario, release_frames: int
) -> None:
    config = GateConfig(release_frames=release_frames)
    decisions = run_gate(sc.results, sc.requests, sc.speeds, config=config)
    for request, decision in zip(sc.requests, decisions, strict=True):
        if not decision.suppressed:
            continue
        seen = [r for r in sc.results if r.log_time <= request.log_time]
        newest = seen[-1]
        assert is_standing(newest)
        assert request.log_time - newest.log_time <= config.stale_ns
        since = decision.standing_since_ns
        assert since is not None and newest.log_time - since >= config.confirm_ns
        span = [r for r in seen if r.log_time >= since]
        assert is_standing(span[0])
        assert all(r.state is not M for r in span)
        gaps = [b.log_time - a.log_time for a, b in itertools.pairwise(span)]
        assert all(g <= config.stale_ns for g in gaps)
        run = 0
        for r in span:
            run = 0 if is_standing(r) else run + 1
            assert run < release_frames
        assert can_allows(sc.speeds, request.log_time, config)


@st.composite
def can_streams(draw: st.DrawFn) -> tuple[list[SpeedSample], list[int]]:
    """Speeds of two sources over 12 s (valid, invalid, negative, far above the limit) and
    request times, for a camera that confirms a standstill throughout."""
    speeds: list[SpeedSample] = []
    t = 0
    for _ in range(draw(st.integers(1, 60))):
        t += draw(st.sampled_from([1, 20 * MS, 100 * MS, 100 * MS, 500 * MS, 1_500 * MS]))
        value = draw(st.sampled_from([0.0, 0.0, 3.0, -3.0, 9.9, 10.5, -12.0, 30.0, 60.0, None]))
        speeds.append(SpeedSample(t, value, draw(st.sampled_from(["ccvs1", "obd2", "dbc"]))))
    requests = sorted(
        draw(st.lists(st.integers(500 * MS, 12_000 * MS), min_size=1, max_size=30, unique=True))
    )
    return speeds, requests


@settings(max_examples=300, deadline=None)
@given(can_streams())
def test_property_the_can_side_suppresses_exactly_when_the_rule_allows(
    stream: tuple[list[SpeedSample], list[int]],
) -> None:
    """Over a confirmed standstill the gate holds a brake back exactly when the CAN rule,
    written from scratch (``can_allows``), allows: every source fresh and valid is at or
    under the limit, one is fresh, and no speed above the limit still vetoes."""
    speeds, times = stream
    config = GateConfig()
    results = [result(t, S) for t in range(0, 12_040 * MS, FRAME)]
    decisions = run_gate(results, [BrakeRequestEvent(t, "xbr") for t in times], speeds)
    for t, decision in zip(times, decisions, strict=True):
        assert decision.suppressed is can_allows(speeds, t, config), (t, decision)


# --- the gate as a filter over brake messages: when in doubt, brake ------------------------------


@st.composite
def brake_streams(draw: st.DrawFn) -> list[object]:
    """A time-ordered mix of results (mostly standing, at 25 fps), speeds (at 10 Hz, some
    invalid, some above the limit) and AEBS1/XBR brake messages, over a few seconds."""
    from zsd_replay.recording.records import AebSample, XbrSample

    items: list[object] = []
    t = 0
    for _ in range(draw(st.integers(20, 160))):
        t += draw(st.sampled_from([1, 10 * MS, 40 * MS, 40 * MS, 100 * MS, 300 * MS]))
        kind = draw(st.sampled_from(["result"] * 4 + ["speed"] * 2 + ["aebs", "xbr"]))
        if kind == "result":
            state = draw(st.sampled_from([S, S, S, S, V, M, U]))
            items.append(result(t, state, valid=draw(st.booleans()) or state is U))
        elif kind == "speed":
            speed = draw(
                st.sampled_from([0.0, 0.0, 2.0, 9.9, 10.5, 30.0, 60.0, -12.0, None, math.nan])
            )
            items.append(SpeedSample(t, speed, draw(st.sampled_from(["ccvs1", "obd2"]))))
        elif kind == "aebs":
            items.append(AebSample(t, 7, draw(st.booleans())))
        else:
            items.append(XbrSample(t, draw(st.sampled_from([-4.0, -0.5, 0.0, 1.0]))))
    return items


@settings(max_examples=400, deadline=None)
@given(brake_streams())
def test_property_no_brake_message_is_held_back_in_doubt_or_at_speed(items: list[object]) -> None:
    """For any results, speeds and brake messages: no message is held back when the newest
    result is moving, unknown or stale, when no fresh valid CAN speed is known, or when a
    valid speed above the limit was seen in the last 2 s."""
    from zsd_replay.gate import GateRun

    run = GateRun()
    config = run.gate.config
    results: list[DetectorResult] = []
    speeds: list[SpeedSample] = []
    for item in items:
        if isinstance(item, DetectorResult):
            results.append(item)
        elif isinstance(item, SpeedSample):
            speeds.append(item)
        decision = run.record(item)
        if decision is None or not decision.suppressed:
            continue
        t = decision.log_time
        newest = results[-1]
        assert newest.valid and newest.state in (S, V)
        assert t - newest.log_time <= config.stale_ns
        assert can_allows(speeds, t, config)
        assert not any(
            s.speed_kmh is not None and abs(s.speed_kmh) > config.max_can_speed_kmh
            for s in speeds
            if s.log_time > t - 2_000 * MS
        )
    # Every brake message was decided, and only brake messages.
    from zsd_replay.recording.records import AebSample, XbrSample

    demands = [
        i
        for i in items
        if (isinstance(i, AebSample) and i.brake_demand)
        or (isinstance(i, XbrSample) and i.accel_mps2 < 0.0)
    ]
    assert len(run.decisions) == len(demands)
    assert run.held_back == sum(d.suppressed for d in run.decisions)


def test_a_demand_held_back_is_released_when_the_truck_pulls_away() -> None:
    """An AEBS1 demand that stays on across a launch is decided on every message."""
    from zsd_replay.gate import GateRun
    from zsd_replay.recording.records import AebSample

    run = GateRun()
    decisions = []
    for i in range(60):
        t = i * FRAME
        run.record(result(t, S if i < 40 else M))
        run.record(SpeedSample(t, 0.0))  # CAN reads 0 while the truck creeps
        decision = run.record(AebSample(t, 7, True))
        assert decision is not None
        decisions.append(decision)
    assert decisions[30].suppressed  # confirmed standing
    assert not decisions[40].suppressed  # the first moving frame releases the demand
    assert decisions[40].reason is GateReason.MOVING
    assert all(not d.suppressed for d in decisions[40:])
    # Recorded where it changes, not every 40 ms.
    assert [d.reason for d in run.changes] == [
        GateReason.NOT_CONFIRMED,
        GateReason.CONFIRMED_STANDING,
        GateReason.MOVING,
    ]


def test_a_stale_or_missing_can_speed_passes_unless_the_vehicle_has_none() -> None:
    from zsd_replay.gate import GateRun
    from zsd_replay.recording.records import XbrSample

    def last_decision(config: GateConfig, speed_until: int) -> object:
        run = GateRun(config)
        decision = None
        for i in range(40):
            t = i * FRAME
            run.record(result(t, S))
            if i < speed_until:
                run.record(SpeedSample(t, 0.0))
            decision = run.record(XbrSample(t, -3.0))
        assert decision is not None
        return decision

    assert last_decision(GateConfig(), 40).suppressed
    # CCVS1 went quiet 1.2 s before the last message: the speed is stale, so it passes.
    stale = last_decision(GateConfig(), 10)
    assert (stale.suppressed, stale.reason) == (False, GateReason.CAN_UNKNOWN)
    # A vehicle configured without CAN speed: the camera decides alone.
    assert last_decision(GateConfig(has_can_speed=False), 0).suppressed
