"""Snapshot mode: the last seconds kept in memory, written with what follows on a trigger."""

from __future__ import annotations

import enum
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass

from zsd_replay.recording.envelope import Envelope

__all__ = ["Envelope", "MessageRing", "SnapshotWindow", "Trigger"]


class Trigger(str, enum.Enum):
    """What started a snapshot."""

    AEB_BRAKE_DEMAND = "aebs1 brake demand"
    SIGNAL = "signal"
    CAN_FRAME = "can trigger frame"


class MessageRing:
    """The messages of the last ``span_ns`` of log time, oldest first."""

    def __init__(self, span_ns: int) -> None:
        self.span_ns = span_ns
        self._items: deque[Envelope] = deque()
        self._newest = 0

    def __len__(self) -> int:
        return len(self._items)

    def push(self, item: Envelope) -> None:
        """Keep ``item``; forget what is older than ``span_ns`` before the newest log time."""
        self._items.append(item)
        self._newest = max(self._newest, item.log_time)
        horizon = self._newest - self.span_ns
        while self._items and self._items[0].log_time < horizon:
            self._items.popleft()

    def drain(self) -> Iterator[Envelope]:
        """Yield and forget every kept message, oldest first."""
        while self._items:
            yield self._items.popleft()


@dataclass(slots=True)
class SnapshotWindow:
    """An open snapshot: it ends ``after_ns`` after the last trigger inside it.

    ``start_ns`` is its first trigger: a trigger more than ``max_ns`` after it no longer
    extends it (a brake demand stuck on would make one event of the rest of the drive).
    """

    end_ns: int
    reason: Trigger
    start_ns: int = 0

    def extend(self, trigger_ns: int, after_ns: int, max_ns: int | None = None) -> bool:
        """Push the end out to ``after_ns`` after a new trigger at ``trigger_ns``.

        False, and the end left as it was, when the trigger comes more than ``max_ns``
        after the first.
        """
        if max_ns is not None and trigger_ns - self.start_ns > max_ns:
            return False
        self.end_ns = max(self.end_ns, trigger_ns + after_ns)
        return True
