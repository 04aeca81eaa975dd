"""The frame's state: the dual-threshold matrix (paper section 3.4) and the rules we add.

:func:`decide` is the one place a frame's final state and reason are chosen, from named
evidence the detector measured (:class:`Evidence`) and the thresholds of the frame
(:class:`~zsd_replay.detector.result.Thresholds`); :func:`classify` is the matrix with the
mean, onset, return and shake terms that it starts from, and :func:`explain` says in one
line which rule gave a stored result its state.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

from zsd_replay.config import DecisionConfig
from zsd_replay.detector.result import DetectorResult, MotionState, Thresholds, UnknownReason

__all__ = [
    "Decision",
    "Evidence",
    "Onset",
    "Thresholds",
    "came_back",
    "classify",
    "decide",
    "explain",
    "frame_thresholds",
    "onset_bar",
    "onset_fires",
]


class Onset(NamedTuple):
    """What the onset rule looks at (``statistics.onset_excess``), all in px."""

    last: float = 0.0  # the latest frame-to-frame motion
    excess: float = 0.0  # how far it carried the image past where it has been
    envelope: float = 0.0  # the extent of where it has been


_NO_ONSET = Onset()


@dataclass(frozen=True, slots=True)
class Evidence:
    """What the detector measured on one frame, as the decision takes it."""

    mean: float  # the trajectories' mean displacement over the window
    sigma: float  # their spread (sigma_x, sigma_y combined)
    shake: float = 0.0  # RMS of the window's global motions about their mean
    onset: Onset = _NO_ONSET
    returned: bool = False  # the window's motions reverse and the image is back
    launch_holds: bool = False  # the image is still past the envelope a launch left
    steady: bool = False  # a full window of steady one-way global motion over the mean bar
    parallax: bool = False  # the trajectories' spread is parallax over decision.parallax_px
    problem: UnknownReason = UnknownReason.NONE  # why the evidence cannot decide, if it cannot
    health: UnknownReason = UnknownReason.NONE  # a camera fault at this frame (health.py)
    # The tracker's noise spreads the trajectories (decision.noise_spread): the spread
    # does not tell vibration from static.
    noise_limited: bool = False


@dataclass(frozen=True, slots=True)
class Decision:
    """The frame's final state, why it is unknown (if it is) and whether a launch held it."""

    state: MotionState
    reason: UnknownReason
    held: bool = False


def onset_bar(onset_excess: float, envelope_share: float, envelope: float) -> float:
    """The onset rule's bar: the fixed margin, or the share of the envelope when larger."""
    return max(onset_excess, envelope_share * envelope)


def onset_fires(
    onset: tuple[float, float, float], threshold: float, excess: float, envelope_share: float
) -> bool:
    """The onset rule: a latest motion that carried the image well past its envelope.

    True when the latest motion is over ``threshold`` and carried the image past its
    envelope by more than the bar (``excess``, or ``envelope_share`` of the envelope's
    extent when larger). ``onset``: (latest motion, excess, envelope) as
    ``statistics.onset_excess`` gives them. An ``excess`` of 0 is the rule off.
    """
    last, past, envelope = onset
    return excess > 0.0 and last > threshold and past > onset_bar(excess, envelope_share, envelope)


def frame_thresholds(
    decision: DecisionConfig, window: int, width: int, times: Sequence[int]
) -> Thresholds:
    """Scale the configured thresholds to a frame ``width`` px wide and the window's rate.

    The motion thresholds (mean, shake, stuck, onset, return) scale with
    ``width / reference_width``; the mean, onset and return ones also with the window's
    mean frame period times ``reference_fps`` (``times``: the log times of the window's
    frames, ns). The spread is mostly localisation noise, a floor in pixels at any
    resolution, so it is not scaled.
    """
    d = decision
    k = width / d.reference_width if d.reference_width > 0 and width > 0 else 1.0
    k_time = 1.0
    if d.reference_fps > 0.0 and len(times) >= 2:
        span = (times[-1] - times[0]) / (len(times) - 1)  # mean frame period, ns
        k_time = span * d.reference_fps / 1e9 if span > 0 else 1.0
    mean = d.mean_threshold_px * k * k_time
    per_interval = mean / max(1, window - 1)
    onset = d.onset_rate * per_interval
    return Thresholds(
        steady_moving=d.steady_moving,
        steady_without_tracks=d.steady_without_tracks,
        spread_max=d.spread_max_px,
        spread_state=d.spread_state,
        standing_resolvable=d.standing_resolvable,
        mean=mean,
        sigma=d.sigma_threshold_px,
        shake=d.shake_threshold_px * k,
        stuck=d.stuck_px * k,
        per_interval=per_interval,
        onset=onset,
        onset_excess=d.onset_margin * per_interval if d.onset_history > 0 else 0.0,
        onset_envelope_share=d.onset_envelope_share,
        return_margin=d.return_margin * per_interval if d.return_history > 0 else None,
        min_tracks=d.min_tracks,
    )


def came_back(
    th: Thresholds, mean: float, gap: float, reverses: bool, extent: float = math.inf
) -> bool:
    """The return rule: a window over the mean threshold that is a shake come back.

    True when the rule is on, ``mean`` is over the mean threshold, the window's motions
    reverse, the image is no more than the return margin past where it was some frames
    ago (``gap``, see ``statistics.return_gap``), and the trajectories moved with the
    image: ``mean`` is no more than the return margin beyond ``extent``, how far apart two
    points of the image's own path over the window lie (``statistics.path_extent``). A cab
    shake carries every trajectory with the image, so its mean stays within that extent
    (on the simulator's strongest shake, 0.1 px beyond it at most). Trajectories that went
    well beyond it did not follow the image that came back: the scene moved under a global
    motion held by something else, the truck's parts or a forward view's far field whose
    image expands about where the truck heads, and their mean is the truck's motion.
    """
    return (
        th.return_margin is not None
        and mean > th.mean
        and reverses
        and gap <= th.return_margin
        and mean <= extent + th.return_margin
    )


def decide(ev: Evidence, th: Thresholds) -> Decision:
    """The frame's final state and reason, from what was measured and the frame's thresholds.

    In order: the matrix (:func:`classify`); a launch the onset rule saw that still holds
    turns standing into moving; with ``steady_moving`` a steady one-way global motion
    does too. Then the evidence's problem: with too few trajectories a steady motion is
    still moving (``steady_without_tracks``), and any other problem is ``unknown``. A
    standing window spread wider than ``spread_max`` is ``spread_state``; a standing window
    on a camera that cannot resolve standing is ``unknown``; last, a camera fault makes the
    frame ``unknown`` whatever the rest says.
    """
    state = classify(
        ev.mean,
        0.0 if ev.noise_limited else ev.sigma,
        mean_threshold=th.mean,
        sigma_threshold=th.sigma,
        shake=ev.shake,
        shake_threshold=th.shake,
        onset=ev.onset,
        onset_threshold=th.onset,
        onset_excess=th.onset_excess,
        onset_envelope_share=th.onset_envelope_share,
        returned=ev.returned,
    )
    held = ev.launch_holds and state.standing
    if held:
        state = MotionState.MOVING
    if th.steady_moving and ev.steady and state.standing:
        state = MotionState.MOVING
    if ev.parallax and state.standing:
        # The image's motion depends on where in it one looks: the camera travels.
        state = MotionState.MOVING
    reason = ev.problem
    if reason is UnknownReason.FEW_TRACKS and th.steady_without_tracks and ev.steady:
        state, reason = MotionState.MOVING, UnknownReason.NONE
    elif reason is not UnknownReason.NONE:
        state = MotionState.UNKNOWN
    if th.spread_max > 0.0 and state.standing and ev.sigma > th.spread_max:
        # Trajectories that disagree this much are no cab shake.
        if th.spread_state == "moving":
            state = MotionState.MOVING
        else:
            state, reason = MotionState.UNKNOWN, UnknownReason.SPREAD
    if not th.standing_resolvable and state.standing:
        # Calibration found this camera's image moves less at 0.3 km/h than the tracker
        # resolves: its "standing" is no evidence of a standstill (when in doubt, brake).
        state, reason = MotionState.UNKNOWN, UnknownReason.UNRESOLVED
    if ev.health is not UnknownReason.NONE:
        # The window restarted at this frame: its own fault is why it is unknown.
        state, reason = MotionState.UNKNOWN, ev.health
    return Decision(state, reason, held)


def classify(
    mean_displacement: float,
    sigma: float,
    *,
    mean_threshold: float = 2.05,  # paper 3.4: kCumulativeThresh = 2.05 px
    sigma_threshold: float = 0.23,  # paper 3.4: kSdThresh = 0.23 px
    shake: float = 0.0,
    shake_threshold: float = 0.0,
    onset: tuple[float, float, float] = (0.0, 0.0, 0.0),
    onset_threshold: float = 0.0,
    onset_excess: float = 0.0,
    onset_envelope_share: float = 0.0,
    returned: bool = False,
) -> MotionState:
    """Moving above the mean threshold; else vibration above the spread (or shake) one.

    Paper: moving if mean > 2.05 px; vibration if mean <= 2.05 px and sigma > 0.23 px;
    static if mean <= 2.05 px and sigma <= 0.23 px. A ``shake_threshold`` of 0 leaves the
    shake term out, which is the paper's matrix.

    ``onset`` is (latest frame-to-frame motion, how far it carried the image past where it
    has been, the extent of where it has been; see ``statistics.onset_excess``): a motion
    above ``onset_threshold`` with an excess above ``onset_excess`` and above
    ``onset_envelope_share`` times the envelope is a truck pulling away, moving before the
    window's mean says so. An ``onset_excess`` of 0 leaves the rule out (the paper's).

    ``returned``: the window's motions reverse and the image is back where it was some
    frames ago (see ``statistics.return_gap``): a shake, so the mean rule does not say
    moving, whatever the window's ends show. False is the paper's matrix.
    """
    if mean_displacement > mean_threshold and not returned:
        return MotionState.MOVING
    if onset_fires(onset, onset_threshold, onset_excess, onset_envelope_share):
        return MotionState.MOVING
    if sigma > sigma_threshold:
        return MotionState.VIBRATION
    if shake_threshold > 0.0 and shake > shake_threshold:
        return MotionState.VIBRATION
    return MotionState.STATIC


def explain(result: DetectorResult, th: Thresholds | None = None) -> str:
    """One line: the state of ``result`` and the rule of :func:`decide` that gave it.

    ``th``: the thresholds to explain against; by default those the result carries. A
    result without them (made by hand, or read from an older file) gets its state only.
    """
    if not result.valid:
        return f"unknown ({result.reason.value or 'invalid'})"
    th = th if th is not None else result.thresholds
    if th is None:
        return f"{result.state.value} (no thresholds recorded with this result)"
    mean, sigma, shake = result.mean_displacement_px, result.sigma_px, result.shake_px
    if mean > th.mean and not result.returned:
        return f"moving: mean displacement {mean:.2f} px > {th.mean:.2f}"
    if result.state is MotionState.MOVING and result.full_tracks < th.min_tracks:
        return (
            f"moving: {result.full_tracks} full tracks < {th.min_tracks}, but the image moved "
            f"steadily {result.window_motion_px:.2f} px over the window > {th.mean:.2f}"
        )
    if (
        result.state is MotionState.MOVING
        and th.spread_max > 0.0
        and th.spread_state == "moving"
        and result.sigma_px > th.spread_max
        and mean <= th.mean
    ):
        return (
            f"moving: the trajectories spread {result.sigma_px:.3f} px > {th.spread_max:.3f}, "
            "far beyond any cab shake"
        )
    if result.onset_held:
        return (
            "moving: held from the onset rule's launch, the image still past the edge of "
            "the envelope it left"
        )
    onset = (result.last_motion_px, result.onset_excess_px, result.onset_envelope_px)
    fired = onset_fires(onset, th.onset, th.onset_excess, th.onset_envelope_share)
    if result.state is MotionState.MOVING and not fired and result.window_motion_px <= th.mean:
        # No rule on the global motion said it: the parallax rule did (the result does not
        # carry its measure).
        return (
            f"moving: the trajectories' spread ({result.sigma_px:.3f} px) follows where they "
            "are in the image (parallax, expansion): a travelling camera"
        )
    if result.state is MotionState.MOVING and not fired:
        return (
            f"moving: the image moved steadily {result.window_motion_px:.2f} px over the "
            f"window > {th.mean:.2f}, whatever the trajectories' mean"
        )
    if result.state is MotionState.MOVING:
        return (
            f"moving: onset, {result.last_motion_px:.2f} px per frame > {th.onset:.2f}, "
            f"{result.onset_excess_px:.2f} px past the envelope "
            f"> max({th.onset_excess:.2f}, {th.onset_envelope_share:g} x "
            f"{result.onset_envelope_px:.2f})"
        )
    if result.returned:
        head = (
            f"{result.state.value}: mean {mean:.2f} px > {th.mean:.2f}, but the window's motions "
            f"reverse and the image is back, {result.return_gap_px:.2f} px past where it was "
            f"<= {th.return_margin or 0.0:.2f}"
        )
    else:
        head = f"{result.state.value}: mean {mean:.2f} px <= {th.mean:.2f}"
    if sigma > th.sigma and result.state is not MotionState.STATIC:
        return f"{head}, sigma {sigma:.3f} px > {th.sigma:.3f}"
    if sigma > th.sigma:
        # Static over the spread threshold: the tracker was noise-limited (noise_spread).
        head = f"{head}, sigma {sigma:.3f} px > {th.sigma:.3f} is the tracker's noise"
    else:
        head = f"{head}, sigma {sigma:.3f} px <= {th.sigma:.3f}"
    if th.shake <= 0.0:
        return head
    rel = ">" if shake > th.shake else "<="
    return f"{head}, shake {shake:.3f} px {rel} {th.shake:.3f}"
