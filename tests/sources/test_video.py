"""The times ``VideoSource`` gives a stream's frames (``StreamClock``)."""

from __future__ import annotations

import math

from zsd_replay.sources.video import StreamClock

MS = 1_000_000  # ns


def _times(pts_ms: list[float], *, start: int = 7 * MS) -> tuple[list[int], int]:
    clock = StreamClock(start, 40 * MS)
    return [clock.time(p) for p in pts_ms], clock.bridged


def test_a_stream_is_timed_by_its_presentation_times_from_the_start_given() -> None:
    # Joined mid-stream: the first frame's time is the start, whatever its own.
    assert _times([1400.0, 1440.0, 1480.0, 1520.0]) == ([7 * MS, 47 * MS, 87 * MS, 127 * MS], 0)


def test_frames_lost_from_a_stream_leave_a_gap_for_the_detector_to_see() -> None:
    assert _times([0.0, 40.0, 200.0, 240.0]) == ([7 * MS, 47 * MS, 207 * MS, 247 * MS], 0)


def test_a_stream_restarted_or_wrapped_is_bridged_by_one_period_and_followed_again() -> None:
    # A sender restarted (its times begin again) or an MPEG-TS clock that wrapped.
    times, bridged = _times([5000.0, 5040.0, 0.0, 40.0, 80.0])
    assert times == [7 * MS, 47 * MS, 87 * MS, 127 * MS, 167 * MS] and bridged == 1


def test_frames_without_a_time_of_their_own_are_spaced_at_the_nominal_period() -> None:
    times, bridged = _times([0.0, 0.0, 0.0, -1.0, math.nan, math.inf])
    assert times == [7 * MS + k * 40 * MS for k in range(6)] and bridged == 5


def test_one_frame_without_a_time_does_not_shift_the_frames_after_it() -> None:
    times, bridged = _times([0.0, 40.0, math.nan, 120.0, 160.0])
    assert times == [7 * MS, 47 * MS, 87 * MS, 127 * MS, 167 * MS] and bridged == 1


def test_a_sender_restarted_after_an_outage_leaves_the_outage_as_a_gap() -> None:
    # Down 10 s, back at 0: bridged by one period, frames 10 s apart were neighbours (review)
    clock = StreamClock(7 * MS, 40 * MS)
    reads = [0, 40 * MS, 10_040 * MS, 10_080 * MS]
    times = [clock.time(p, r) for p, r in zip([5000.0, 5040.0, 0.0, 40.0], reads, strict=True)]
    assert times == [7 * MS, 47 * MS, 10_047 * MS, 10_087 * MS] and clock.bridged == 1
    # read in a burst (a buffer emptied): never less than one period
    clock = StreamClock(0, 40 * MS)
    assert [clock.time(p, r) for p, r in [(0.0, 0), (0.0, MS), (0.0, 2 * MS)]] == [
        0,
        40 * MS,
        80 * MS,
    ]
