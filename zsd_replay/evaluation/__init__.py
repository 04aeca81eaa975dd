"""Evaluation against ground truth: the paper's tables, the unsafe rate, reports."""

from zsd_replay.evaluation.metrics import (
    CLASSES,
    SPEED_BANDS,
    ClassScores,
    Confusion,
    EvalScores,
    LabelledResult,
    LatencyFigures,
    score,
)
from zsd_replay.evaluation.run import EvalRun, evaluate, evaluate_recording

__all__ = [
    "CLASSES",
    "SPEED_BANDS",
    "ClassScores",
    "Confusion",
    "EvalRun",
    "EvalScores",
    "LabelledResult",
    "LatencyFigures",
    "evaluate",
    "evaluate_recording",
    "score",
]
