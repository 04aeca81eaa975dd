"""Ground truth from a recording's label topic, joined to replayed results by log time."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from zsd_replay.detector.result import DetectorResult, MotionState
from zsd_replay.evaluation.metrics import LabelledResult
from zsd_replay.recording import RecordingReader
from zsd_replay.recording import topics as t
from zsd_replay.recording.convert import motion_state_from_proto

__all__ = ["Truth", "join_labels", "read_labels"]

UNTEXTURED = frozenset({"low_texture", "night"})
"""Confounders under which the road shows no usable texture (a flat road; noise-drowned
night): such scenes do not count toward the ``unknown`` target on textured scenes."""


@dataclass(frozen=True, slots=True)
class Truth:
    """The label of one frame."""

    state: str
    speed_kmh: float
    confounders: tuple[str, ...]


def read_labels(reader: RecordingReader) -> dict[int, Truth]:
    """Labels by frame log time; empty when the recording has none."""
    if t.GROUND_TRUTH_LABEL not in {ti.topic for ti in reader.summary().topics}:
        return {}
    out: dict[int, Truth] = {}
    for msg in reader.messages([t.GROUND_TRUTH_LABEL]):
        m = msg.message
        out[msg.log_time] = Truth(
            motion_state_from_proto(m.state).value, float(m.speed_kmh), tuple(m.confounders)
        )
    return out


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
            )
        )
    return out
