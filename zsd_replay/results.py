"""What a run of the detector produced: state spans, counts and the digest of the results."""

from __future__ import annotations

import hashlib
import json
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

from zsd_replay.detector.result import RESULT_FIELDS, DetectorResult, MotionState

__all__ = [
    "DIGEST_IGNORED",
    "ResultSummary",
    "StateSpan",
    "SummaryBuilder",
    "digest_line",
    "state_spans",
    "summarize",
]

DIGEST_IGNORED = frozenset(f.name for f in RESULT_FIELDS if not f.digested)
"""Fields of a result's JSON form that never enter a digest (``ResultField.digested``)."""
_DIGESTED = tuple(f for f in RESULT_FIELDS if f.digested)


@dataclass(frozen=True, slots=True)
class StateSpan:
    """Consecutive frames with one state: frames ``first..last`` inclusive, their times."""

    state: MotionState
    first_frame: int
    last_frame: int
    start_time: int
    end_time: int

    @property
    def frames(self) -> int:
        """How many frames the span holds."""
        return self.last_frame - self.first_frame + 1

    def to_json(self) -> dict[str, Any]:
        """The JSON form."""
        return {
            "state": self.state.value,
            "first_frame": self.first_frame,
            "last_frame": self.last_frame,
            "start_time": self.start_time,
            "end_time": self.end_time,
        }


def state_spans(results: Iterable[DetectorResult]) -> list[StateSpan]:
    """Runs of equal state, in order."""
    return summarize(results).spans


def digest_line(result: DetectorResult) -> bytes:
    """The canonical bytes of one result for the digest: sorted JSON, timings left out.

    Floats are written with ``repr``, which round-trips exactly, so two results digest
    alike only when they are bit-identical.
    """
    obj = {f.name: f.json(result) for f in _DIGESTED}
    return json.dumps(obj, sort_keys=True, separators=(",", ":")).encode() + b"\n"


@dataclass(slots=True)
class ResultSummary:
    """Frames, states and spans of a run, and the SHA-256 digest of its results."""

    frames: int = 0
    states: Counter[str] = field(default_factory=Counter)
    spans: list[StateSpan] = field(default_factory=list)
    digest: str = ""

    def to_json(self) -> dict[str, Any]:
        """The JSON form."""
        return {
            "frames": self.frames,
            "states": {s.value: self.states.get(s.value, 0) for s in MotionState},
            "spans": [s.to_json() for s in self.spans],
            "digest": self.digest,
        }


class SummaryBuilder:
    """Builds a ``ResultSummary`` one result at a time, keeping only the spans."""

    def __init__(self) -> None:
        self._hash = hashlib.sha256()
        self._summary = ResultSummary()

    def add(self, result: DetectorResult) -> None:
        """Take the next result."""
        s = self._summary
        self._hash.update(digest_line(result))
        s.frames += 1
        s.states[result.state.value] += 1
        last = s.spans[-1] if s.spans else None
        if last is not None and last.state is result.state:
            s.spans[-1] = StateSpan(
                result.state, last.first_frame, result.frame, last.start_time, result.log_time
            )
        else:
            s.spans.append(
                StateSpan(
                    result.state, result.frame, result.frame, result.log_time, result.log_time
                )
            )

    def finish(self) -> ResultSummary:
        """The summary of every result added so far."""
        self._summary.digest = self._hash.hexdigest()
        return self._summary


def summarize(results: Iterable[DetectorResult]) -> ResultSummary:
    """Summarize results in one pass (they may be a generator)."""
    builder = SummaryBuilder()
    for r in results:
        builder.add(r)
    return builder.finish()
