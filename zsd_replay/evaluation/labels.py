"""Ground truth from a recording's label topic, joined to replayed results by log time."""

from __future__ import annotations

from collections.abc import Iterable

from zsd_replay.detector.result import DetectorResult, MotionState
from zsd_replay.evaluation.metrics import LabelledResult
from zsd_replay.recording.records import UNTEXTURED, Truth, read_labels

__all__ = ["UNTEXTURED", "Truth", "join_labels", "read_labels"]


def join_labels(
    results: Iterable[DetectorResult], labels: dict[int, Truth], *, size: tuple[int, int]
) -> list[LabelledResult]:
    """Results that have a label at their log time, with it."""
    out = []
    for r in results:
        truth = labels.get(r.log_time)
        if truth is None:
            continue
        out.append(
            LabelledResult(
                truth=MotionState(truth.state),
                speed_kmh=truth.speed_kmh,
                result=r,
                textured=not (set(truth.confounders) & UNTEXTURED),
                size=size,
                confounders=tuple(truth.confounders),
            )
        )
    return out
