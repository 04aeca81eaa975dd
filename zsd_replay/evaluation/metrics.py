"""Scores of detector results against ground truth: the paper's tables and the unsafe rate.

Conventions (the paper's data set has no ``unknown``; ours does):

- Warm-up frames (the window filling at the start) are left out of every figure.
- Precision, recall and F1 are over the frames the detector decided (not ``unknown``);
  how often it declined to decide is the ``unknown`` rate, reported beside them.
- The unsafe rate is the share of truly moving frames called static or vibration (the
  direction in which a gate would wrongly hold back a brake), by true speed band.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from zsd_replay.detector.result import DetectorResult, MotionState, UnknownReason

__all__ = [
    "CLASSES",
    "PREDICTIONS",
    "SPEED_BANDS",
    "UNLABELLED_BAND",
    "ClassScores",
    "Confusion",
    "EvalScores",
    "LabelledResult",
    "LatencyFigures",
    "score",
]

CLASSES = (MotionState.STATIC, MotionState.VIBRATION, MotionState.MOVING)
PREDICTIONS = (*CLASSES, MotionState.UNKNOWN)
SPEED_BANDS: tuple[tuple[float, float], ...] = (
    (0.0, 0.3),
    (0.3, 1.0),
    (1.0, 3.0),
    (3.0, 15.0),
    (15.0, math.inf),
)
"""True speed bands (km/h, lower bound inclusive) for the unsafe rate of moving frames."""
UNLABELLED_BAND = "speed not labelled"
"""The band of moving frames whose label gives no speed (a labels CSV without ``speed_kmh``).

Counted with the moving frames at speed, in every unsafe rate from a speed up: a frame
labelled moving at an unknown speed is never taken for a creep below 0.3 km/h (it was
stored as 0 km/h, so a real drive at 50-100 km/h read standing throughout scored an unsafe
rate of 0 % at 0.3 km/h or more). Present only when some frame lacks its speed.
"""


@dataclass(frozen=True, slots=True)
class LabelledResult:
    """A detector result with the truth for its frame."""

    truth: MotionState
    speed_kmh: float
    result: DetectorResult
    textured: bool = True
    size: tuple[int, int] = (0, 0)
    confounders: tuple[str, ...] = ()  # those acting on the frame, for figures per confounder


@dataclass(frozen=True, slots=True)
class ClassScores:
    """Precision, recall and F1 of one class, and its support (true frames decided)."""

    precision: float
    recall: float
    f1: float
    support: int
    predicted: int = 0  # frames called this class; 0 with no support: all three undefined

    @classmethod
    def of(cls, tp: int, predicted: int, actual: int) -> ClassScores:
        """Scores from true positives and the predicted and actual counts."""
        p = tp / predicted if predicted else 0.0
        r = tp / actual if actual else 0.0
        f = 2 * p * r / (p + r) if p + r else 0.0
        return cls(p, r, f, actual, predicted)


@dataclass(frozen=True, slots=True)
class Confusion:
    """Counts of true class (rows) by predicted state (columns, ``unknown`` last)."""

    rows: tuple[str, ...]
    cols: tuple[str, ...]
    counts: tuple[tuple[int, ...], ...]

    def to_json(self) -> dict[str, Any]:
        """The JSON form."""
        return {
            "rows": list(self.rows),
            "cols": list(self.cols),
            "counts": [list(r) for r in self.counts],
        }


@dataclass(frozen=True, slots=True)
class LatencyFigures:
    """Total latency per frame in ms and the CPU share it implies at the frame rate."""

    width: int
    height: int
    mean_ms: float
    std_ms: float
    p50_ms: float
    p95_ms: float
    p99_ms: float
    cpu_percent: float

    def to_json(self) -> dict[str, Any]:
        """The JSON form."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


@dataclass(frozen=True, slots=True)
class EvalScores:
    """Every figure of one profile over one set of labelled results."""

    frames: int
    warmup_frames: int
    unknown_rate: float
    unknown_rate_textured: float
    three_class: dict[str, ClassScores]
    two_class: dict[str, ClassScores]
    confusion3: Confusion
    confusion2: Confusion
    unsafe_by_band: dict[str, tuple[int, int]] = field(default_factory=dict)
    latency: tuple[LatencyFigures, ...] = ()
    # The same with every ``unknown`` frame counted as a miss of its true class, so a
    # profile cannot score by declining to decide the hard frames.
    three_class_strict: dict[str, ClassScores] = field(default_factory=dict)
    two_class_strict: dict[str, ClassScores] = field(default_factory=dict)

    def unsafe_rate(self, min_kmh: float = 0.0) -> float:
        """Share of truly moving frames at or above ``min_kmh`` called static or vibration.

        Moving frames labelled without a speed (``UNLABELLED_BAND``) count at any ``min_kmh``.
        """
        bad = total = 0
        for band, (b, n) in self.unsafe_by_band.items():
            if band == UNLABELLED_BAND or band_floor(band) >= min_kmh:
                bad, total = bad + b, total + n
        return bad / total if total else 0.0

    def to_json(self) -> dict[str, Any]:
        """The JSON form."""

        def scores(d: dict[str, ClassScores]) -> dict[str, Any]:
            return {
                k: {"precision": v.precision, "recall": v.recall, "f1": v.f1, "support": v.support}
                for k, v in d.items()
            }

        return {
            "frames": self.frames,
            "warmup_frames": self.warmup_frames,
            "unknown_rate": self.unknown_rate,
            "unknown_rate_textured": self.unknown_rate_textured,
            "three_class": scores(self.three_class),
            "two_class": scores(self.two_class),
            "three_class_unknown_as_miss": scores(self.three_class_strict),
            "two_class_unknown_as_miss": scores(self.two_class_strict),
            "confusion3": self.confusion3.to_json(),
            "confusion2": self.confusion2.to_json(),
            "unsafe_by_band": {
                k: {"unsafe": b, "moving": n} for k, (b, n) in self.unsafe_by_band.items()
            },
            "unsafe_rate_from_0_3_kmh": self.unsafe_rate(0.3),
            "latency": [f.to_json() for f in self.latency],
        }


def band_name(lo: float, hi: float) -> str:
    """``0.3-1`` style name of a speed band."""
    return f"{lo:g}+" if math.isinf(hi) else f"{lo:g}-{hi:g}"


def band_floor(name: str) -> float:
    """The lower bound of the band ``band_name`` named (km/h)."""
    return float(name.rstrip("+").split("-")[0])


def _unmoving(state: MotionState) -> str:
    if state is MotionState.MOVING:
        return "moving"
    if state is MotionState.UNKNOWN:
        return "unknown"
    return "unmoving"


def _latency(items: Sequence[LabelledResult], fps: float, cores: int) -> tuple[LatencyFigures, ...]:
    by_size: dict[tuple[int, int], list[float]] = {}
    for item in items:
        by_size.setdefault(item.size, []).append(item.result.latency.total)
    out = []
    for (w, h), values in sorted(by_size.items()):
        a = np.asarray(values, np.float64)
        p50, p95, p99 = (float(v) for v in np.percentile(a, [50, 95, 99]))
        cpu = float(a.mean()) * fps / 1000.0 / max(cores, 1) * 100.0
        out.append(LatencyFigures(w, h, float(a.mean()), float(a.std()), p50, p95, p99, cpu))
    return tuple(out)


def _per_class(
    counts: dict[tuple[str, str], int], names: Sequence[str]
) -> tuple[dict[str, ClassScores], dict[str, ClassScores]]:
    """Per-class scores over the decided frames, and with ``unknown`` counted as a miss."""
    decided: dict[str, ClassScores] = {}
    strict: dict[str, ClassScores] = {}
    for c in names:
        tp = counts[(c, c)]
        predicted = sum(counts[(t, c)] for t in names)
        actual = sum(counts[(c, p)] for p in names)
        decided[c] = ClassScores.of(tp, predicted, actual)
        strict[c] = ClassScores.of(tp, predicted, actual + counts[(c, "unknown")])
    return decided, strict


def score(items: Iterable[LabelledResult], *, fps: float = 25.0, cores: int = 1) -> EvalScores:
    """Score labelled results (of one profile) as in the paper's tables 3, 4 and 5."""
    all_items = list(items)
    warm = [i for i in all_items if i.result.reason is UnknownReason.WARMUP]
    kept = [i for i in all_items if i.result.reason is not UnknownReason.WARMUP]
    names3 = [c.value for c in CLASSES]
    counts3 = {(t, p): 0 for t in names3 for p in [*names3, "unknown"]}
    for i in kept:
        counts3[(i.truth.value, i.result.state.value)] += 1
    three, three_strict = _per_class(counts3, names3)
    names2 = ["unmoving", "moving"]
    counts2 = {(t, p): 0 for t in names2 for p in [*names2, "unknown"]}
    for i in kept:
        counts2[(_unmoving(i.truth), _unmoving(i.result.state))] += 1
    two, two_strict = _per_class(counts2, names2)
    unknown = sum(1 for i in kept if i.result.state is MotionState.UNKNOWN)
    textured = [i for i in kept if i.textured]
    unknown_tex = sum(1 for i in textured if i.result.state is MotionState.UNKNOWN)
    bands: dict[str, tuple[int, int]] = {}
    for lo, hi in SPEED_BANDS:
        moving = [i for i in kept if i.truth is MotionState.MOVING and lo <= i.speed_kmh < hi]
        bad = sum(1 for i in moving if i.result.state.standing)
        bands[band_name(lo, hi)] = (bad, len(moving))
    unlabelled = [i for i in kept if i.truth is MotionState.MOVING and math.isnan(i.speed_kmh)]
    if unlabelled:
        bad = sum(1 for i in unlabelled if i.result.state.standing)
        bands[UNLABELLED_BAND] = (bad, len(unlabelled))
    cols3 = (*names3, "unknown")
    cols2 = (*names2, "unknown")
    return EvalScores(
        frames=len(kept),
        warmup_frames=len(warm),
        unknown_rate=unknown / len(kept) if kept else 0.0,
        unknown_rate_textured=unknown_tex / len(textured) if textured else 0.0,
        three_class=three,
        two_class=two,
        confusion3=Confusion(
            tuple(names3), cols3, tuple(tuple(counts3[(t, p)] for p in cols3) for t in names3)
        ),
        confusion2=Confusion(
            tuple(names2), cols2, tuple(tuple(counts2[(t, p)] for p in cols2) for t in names2)
        ),
        unsafe_by_band=bands,
        latency=_latency(kept, fps, cores),
        three_class_strict=three_strict,
        two_class_strict=two_strict,
    )
