"""Scores of a stub detector fed known answers: every figure is known by hand."""

from __future__ import annotations

import pytest

from tests.factories import make_result
from zsd_replay.detector.result import (
    DetectorResult,
    MotionState,
    UnknownReason,
)
from zsd_replay.evaluation.metrics import LabelledResult, score
from zsd_replay.evaluation.report import confusion_png, format_tables

S, V, M, U = (MotionState.STATIC, MotionState.VIBRATION, MotionState.MOVING, MotionState.UNKNOWN)


def stub(state: MotionState, *, reason=None, latency=10.0) -> DetectorResult:
    """What a detector that answers ``state`` would return."""
    return make_result(state, reason=reason, latency_ms=latency)


def items(truth, pred, speed=0.0, n=1, **kw):
    return [LabelledResult(truth, speed, stub(pred, **kw), size=(704, 576)) for _ in range(n)]


@pytest.fixture
def scored():
    data = (
        items(S, S, n=8)
        + items(S, V, n=2)  # static: 8 right, 2 called vibration
        + items(V, V, n=6)
        + items(V, S, n=3)
        + items(V, U, n=1)  # one unknown
        + items(M, M, speed=5.0, n=9)
        + items(M, V, speed=0.5, n=1)  # one unsafe at 0.5
        + items(M, S, speed=0.1, n=1)  # unsafe, but below 0.3 km/h
        + items(S, U, reason=UnknownReason.WARMUP, n=4)  # warm-up: left out of everything
    )
    return score(data, fps=25.0, cores=2)


def test_three_class_scores_by_hand(scored):
    s = scored.three_class
    assert scored.frames == 31 and scored.warmup_frames == 4
    # static: TP 8, predicted 8 + 3 (vib) + 1 (moving) = 12, actual decided 10
    assert s["static"].precision == pytest.approx(8 / 12)
    assert s["static"].recall == pytest.approx(8 / 10)
    assert s["static"].f1 == pytest.approx(2 * (8 / 12) * 0.8 / (8 / 12 + 0.8))
    # vibration: TP 6, predicted 6 + 2 + 1 = 9, actual decided 9 (the unknown is left out)
    assert s["vibration"].precision == pytest.approx(6 / 9)
    assert s["vibration"].recall == pytest.approx(6 / 9)
    # moving: TP 9, predicted 9, actual 11
    assert s["moving"].precision == 1.0
    assert s["moving"].recall == pytest.approx(9 / 11)


def test_two_class_merges_static_and_vibration(scored):
    s = scored.two_class
    # unmoving: TP 8+2+6+3 = 19, predicted 19 + 2 (moving called unmoving), actual 19
    assert s["unmoving"].precision == pytest.approx(19 / 21)
    assert s["unmoving"].recall == 1.0
    assert s["moving"].recall == pytest.approx(9 / 11)


def test_unknown_and_unsafe_rates(scored):
    assert scored.unknown_rate == pytest.approx(1 / 31)
    assert scored.unsafe_by_band["0-0.3"] == (1, 1)
    assert scored.unsafe_by_band["0.3-1"] == (1, 1)
    assert scored.unsafe_by_band["3-15"] == (0, 9)
    assert scored.unsafe_rate(0.3) == pytest.approx(1 / 10)
    assert scored.unsafe_rate(0.0) == pytest.approx(2 / 11)


def test_confusion_and_latency(scored):
    c = scored.confusion3
    assert c.cols == ("static", "vibration", "moving", "unknown")
    assert c.counts[1] == (3, 6, 0, 1)
    lat = scored.latency[0]
    assert (lat.width, lat.height) == (704, 576)
    assert lat.mean_ms == pytest.approx(10.0)
    assert lat.cpu_percent == pytest.approx(10.0 * 25 / 1000 / 2 * 100)


def test_confusion_png_and_tables_render(scored):
    png = confusion_png(scored.confusion3, "test")
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    from zsd_replay.evaluation.run import EvalRun

    text = format_tables(EvalRun(recordings=["x"], scores={"stub": scored}))
    assert "| static     |  0.667 |  0.800 |" in text
    assert "published" in text


def test_unknown_counts_as_a_miss_in_the_strict_scores(scored):
    # vibration: 6 right of 9 decided, 10 true frames with the one unknown.
    decided, strict = scored.three_class["vibration"], scored.three_class_strict["vibration"]
    assert decided.recall == pytest.approx(6 / 9)
    assert strict.recall == pytest.approx(6 / 10)
    assert strict.precision == decided.precision
    assert strict.f1 < decided.f1
    # Classes without an unknown frame score the same either way.
    assert scored.three_class_strict["moving"] == scored.three_class["moving"]
    assert scored.two_class["unmoving"].support == 19
    assert scored.to_json()["two_class_unknown_as_miss"]["unmoving"]["support"] == 20


def test_a_moving_frame_labelled_without_a_speed_is_never_taken_for_a_creep() -> None:
    # A labels CSV without speed_kmh stored 0 km/h: a real drive read standing throughout
    # scored 0 % unsafe at 0.3 km/h or more, every frame in the 0-0.3 band (audit)
    nan = float("nan")
    s = score(items(M, V, speed=nan, n=3) + items(M, M, speed=nan, n=1) + items(M, S, speed=0.1))
    assert s.unsafe_by_band["speed not labelled"] == (3, 4)
    assert s.unsafe_by_band["0-0.3"] == (1, 1)
    assert s.unsafe_rate(0.3) == pytest.approx(3 / 4)
    assert s.unsafe_rate() == pytest.approx(4 / 5)
    from zsd_replay.evaluation.run import EvalRun

    text = format_tables(EvalRun(recordings=["x"], scores={"stub": s}))
    assert "unsafe at speed not labelled km/h | 3/4 (75.00 %)" in text
    assert "| unsafe (moving called unmoving), >= 0.3 km/h | 75.000 % |" in text
    # labelled with their speeds, the band is not shown
    assert "speed not labelled" not in score(items(M, V, speed=5.0)).unsafe_by_band


def test_a_class_with_no_frame_and_no_prediction_has_no_score_not_zero() -> None:
    from zsd_replay.evaluation.run import EvalRun

    s = score(items(S, S, n=3) + items(S, V, n=1))  # no moving frame, none called moving
    text = format_tables(EvalRun(recordings=["x"], scores={"stub": s}))
    [row] = [line for line in text.splitlines() if line.startswith("| moving ")][:1]
    assert [c.strip() for c in row.split("|")[2:5]] == ["-", "-", "-"]
    # vibration: called once, never true: precision 0, recall undefined, F1 0
    [vib] = [line for line in text.splitlines() if line.startswith("| vibration ")][:1]
    assert [c.strip() for c in vib.split("|")[2:5]] == ["0.000", "-", "0.000"]


def test_profiles_whose_warm_up_differs_share_every_band_row() -> None:
    # the band is there only where a frame after the warm-up lacks its speed (review)
    from zsd_replay.evaluation.run import EvalRun

    nan = float("nan")
    a = score(items(M, V, speed=nan, n=2))
    b = score(items(M, V, speed=5.0, n=2))
    for order in ({"a": a, "b": b}, {"b": b, "a": a}):
        text = format_tables(EvalRun(recordings=["x"], scores=order))  # was a KeyError
        [row] = [line for line in text.splitlines() if "unsafe at speed not labelled" in line]
        cells = dict(zip(order, [c.strip() for c in row.split("|")[2:4]], strict=True))
        assert cells == {"a": "2/2 (100.00 %)", "b": "0/0"}
