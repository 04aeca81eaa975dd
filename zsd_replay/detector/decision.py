"""The dual-threshold state decision matrix (paper section 3.4), with our shake term."""

from __future__ import annotations

from zsd_replay.detector.result import MotionState

__all__ = ["decide"]


def decide(
    mean_displacement: float,
    sigma: float,
    *,
    mean_threshold: float = 2.05,  # paper 3.4: kCumulativeThresh = 2.05 px
    sigma_threshold: float = 0.23,  # paper 3.4: kSdThresh = 0.23 px
    shake: float = 0.0,
    shake_threshold: float = 0.0,
) -> MotionState:
    """Moving above the mean threshold; else vibration above the spread (or shake) one.

    Paper: moving if mean > 2.05 px; vibration if mean <= 2.05 px and sigma > 0.23 px;
    static if mean <= 2.05 px and sigma <= 0.23 px. A ``shake_threshold`` of 0 leaves the
    shake term out, which is the paper's matrix.
    """
    if mean_displacement > mean_threshold:
        return MotionState.MOVING
    if sigma > sigma_threshold:
        return MotionState.VIBRATION
    if shake_threshold > 0.0 and shake > shake_threshold:
        return MotionState.VIBRATION
    return MotionState.STATIC
