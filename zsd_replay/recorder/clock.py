"""The recorder's one clock: wall time anchored once, then advanced by the monotonic clock."""

from __future__ import annotations

import time

__all__ = ["RecorderClock"]


class RecorderClock:
    """Nanoseconds since the epoch that never jump: the wall time at start plus monotonic deltas.

    Camera and CAN threads stamp ``log_time`` from the same instance, so their messages share
    one time base; an NTP step of the wall clock while recording does not move it.
    """

    __slots__ = ("_mono_anchor", "_wall_anchor")

    def __init__(self, *, wall_ns: int | None = None, monotonic_ns: int | None = None) -> None:
        self._wall_anchor = time.time_ns() if wall_ns is None else wall_ns
        self._mono_anchor = time.monotonic_ns() if monotonic_ns is None else monotonic_ns

    @property
    def anchor_ns(self) -> int:
        """The wall time (ns since the epoch) at which the clock was anchored."""
        return self._wall_anchor

    def now(self) -> int:
        """The current time in nanoseconds on this clock."""
        return self._wall_anchor + (time.monotonic_ns() - self._mono_anchor)

    def from_monotonic(self, monotonic_ns: int) -> int:
        """The time on this clock of a ``time.monotonic_ns()`` reading."""
        return self._wall_anchor + (monotonic_ns - self._mono_anchor)

    def elapsed_s(self) -> float:
        """Seconds since the anchor."""
        return (time.monotonic_ns() - self._mono_anchor) / 1e9
