"""Detector configuration: TOML parsed once, at the edge, into frozen dataclasses.

Every value is checked here, with an error that names the key, the value and what is
allowed, so that nothing below this module ever sees a bad setting. The two shipped
profiles live in ``configs/``: ``paper`` reproduces the paper as written, ``default`` is
ours.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar, get_args, get_origin, get_type_hints

from zsd_replay.errors import ConfigError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on 3.10 only
    import tomli as tomllib

__all__ = [
    "PROFILES",
    "DecisionConfig",
    "DetectorConfig",
    "EnhanceConfig",
    "FeaturesConfig",
    "FlowConfig",
    "HealthConfig",
    "MatchingConfig",
    "RoiConfig",
    "RoiProfile",
    "RoiRule",
    "TracksConfig",
    "check_float",
    "check_int",
    "config_digest",
    "config_from_table",
    "config_to_toml",
    "load_config",
    "load_profile",
    "parse_config",
    "profile_path",
    "read_toml",
]

PROFILES = ("default", "paper")
"""The profiles shipped in ``configs/``."""


def _range(lo: float | None = None, hi: float | None = None, *, lo_open: bool = False) -> Any:
    """Field metadata: the allowed closed (or left-open) range of a number."""
    return {"lo": lo, "hi": hi, "lo_open": lo_open}


def _choices(*values: str) -> Any:
    """Field metadata: the allowed values of a string."""
    return {"choices": values}


@dataclass(frozen=True, slots=True)
class EnhanceConfig:
    """Grayscale and self-adaptive CLAHE (paper section 3.1)."""

    clahe_grid: tuple[int, int] = field(default=(8, 8), metadata=_range(1, 64))  # paper: 8 x 8
    # The paper gives no clip limit: 2.0 is OpenCV's common choice.
    clahe_clip: float = field(default=2.0, metadata=_range(0.0, 40.0, lo_open=True))
    # Adaptive clip: scale the clip by target_std / frame std, inside [clip_min, clip_max].
    adaptive: bool = True
    target_std: float = field(default=48.0, metadata=_range(1.0, 128.0))
    clip_min: float = field(default=1.0, metadata=_range(0.0, 40.0, lo_open=True))
    clip_max: float = field(default=6.0, metadata=_range(0.0, 40.0, lo_open=True))
    # Ours: shrink the ROI to at most this width (INTER_AREA) before CLAHE and SIFT, then map
    # keypoints back to full-frame pixels. SIFT's cost grows with the pixel count; 0 is off.
    work_width: int = field(default=0, metadata=_range(0, 100_000))


@dataclass(frozen=True, slots=True)
class RoiProfile:
    """An ROI as fractions of the frame (paper section 3.1: 5 %, 90 %, 15 %, 86 %)."""

    top: float = field(default=0.05, metadata=_range(0.0, 1.0))
    bottom: float = field(default=0.90, metadata=_range(0.0, 1.0))
    left: float = field(default=0.15, metadata=_range(0.0, 1.0))
    right: float = field(default=0.86, metadata=_range(0.0, 1.0))
    # Ours: rectangles [left, top, right, bottom] in frame fractions that the detector does
    # not look at: the vehicle's own hood, cab, mirror arms, visor and burned-in text, which
    # stand still in the image while the truck moves (``zsd-replay calibrate`` finds them
    # from a drive and writes them into the vehicle file). Empty (every profile's default)
    # it stays out of the digest, so that adding it left every expected output as it was.
    mask: tuple[tuple[float, float, float, float], ...] = field(
        default=(), metadata={**_range(0.0, 1.0), "digest_unless": ()}
    )


@dataclass(frozen=True, slots=True)
class RoiRule:
    """Choose ``profile`` while every given condition on the vehicle signals holds."""

    profile: str
    speed_min_kmh: float | None = field(default=None, metadata=_range(0.0, 400.0))
    speed_max_kmh: float | None = field(default=None, metadata=_range(0.0, 400.0))
    gear: int | None = field(default=None, metadata=_range(-5, 30))
    turn_signal: bool | None = None


@dataclass(frozen=True, slots=True)
class RoiConfig:
    """Static ROI profiles and the rules that pick one at run time (the dynamic ROI)."""

    default_profile: str = "default"
    profiles: dict[str, RoiProfile] = field(default_factory=lambda: {"default": RoiProfile()})
    rules: tuple[RoiRule, ...] = ()


@dataclass(frozen=True, slots=True)
class FeaturesConfig:
    """SIFT with self-adjusting thresholds (paper section 3.1)."""

    max_features: int = field(default=1000, metadata=_range(10, 100_000))  # paper: 1000
    contrast_threshold: float = field(default=0.04, metadata=_range(0.0, 1.0, lo_open=True))
    edge_threshold: float = field(default=15.0, metadata=_range(1.0, 100.0))  # paper: 15.0
    # The paper adjusts both thresholds under blur, noise or uneven light but gives no rule.
    # Ours keeps the feature count inside [target_min, max_features]: each relax step scales
    # contrast by relax_factor and edge by 1 / relax_factor, up to max_relax steps.
    adaptive: bool = True
    target_min: int = field(default=300, metadata=_range(0, 100_000))
    relax_factor: float = field(default=0.7, metadata=_range(0.0, 1.0, lo_open=True))
    max_relax: int = field(default=4, metadata=_range(0, 20))


@dataclass(frozen=True, slots=True)
class MatchingConfig:
    """Brute-force KNN matching with Lowe's ratio test, then RANSAC (paper section 3.2)."""

    knn_k: int = field(default=2, metadata=_range(2, 2))  # paper: k = 2
    ratio: float = field(default=0.75, metadata=_range(0.0, 1.0, lo_open=True))
    model: str = field(default="homography", metadata=_choices("homography", "affine"))
    ransac_threshold_px: float = field(default=1.0, metadata=_range(0.0, 50.0, lo_open=True))
    ransac_max_iters: int = field(default=2000, metadata=_range(1, 100_000))
    ransac_confidence: float = field(default=0.995, metadata=_range(0.0, 1.0, lo_open=True))
    seed: int = field(default=0, metadata=_range(0, 2**31 - 1))
    min_matches: int = field(default=8, metadata=_range(4, 100_000))
    # Ours: a still background against independent movers (detector/background.py). When
    # RANSAC's motion moves and the pairs it rejected hold a translation spread over the
    # ROI (more than half of a 4 x 4 grid, the mover at most half) with a quarter of the
    # pairs, for a whole window, and that background went nowhere over it, the background
    # is the frame's motion: a car filling a third of the view is not the truck moving.
    background: bool = field(default=False, metadata={"digest_unless": False})
    # Ours: RANSAC's still motion is the truck's own parts (visor, hood, arms) when hardly a
    # point in the middle of the ROI stayed put over the window: RANSAC is run again on the
    # pairs it rejected, the scene's (detector/parts.py).
    parts: bool = field(default=False, metadata={"digest_unless": False})
    # Ours: the background's window carried over (detector/background.py). A still
    # background that was the dominant motion itself, spread over the ROI, counts toward
    # that window, and a background found among the rejected pairs continues it when it
    # kept its points: at least background_keep of the pairs that were the background a
    # frame before are in it now (a car entering brings points of its own; a launch takes
    # the background's points along). 0: off, the window starts when a mover wins RANSAC.
    background_keep: float = field(default=0.0, metadata={**_range(0.0, 1.0), "digest_unless": 0.0})


@dataclass(frozen=True, slots=True)
class TracksConfig:
    """Trajectory management (paper section 3.3)."""

    window: int = field(default=5, metadata=_range(2, 100))  # kWindowSize = 5
    max_missed: int = field(default=2, metadata=_range(1, 100))  # dropped after 2 misses
    # The 1 px gate is read as a gate on association: the match's point in the previous
    # frame must lie within gate_px of the track's end point. Read as a gate on motion, a
    # moving truck could never extend a track.
    gate_px: float = field(default=1.0, metadata=_range(0.0, 100.0, lo_open=True))
    # Ours: a track missed in the last frame is re-associated at its end point carried
    # forward by the last global motion, instead of where it was.
    predict_missed: bool = False


@dataclass(frozen=True, slots=True)
class FlowConfig:
    """Ours: how points go from frame to frame (the paper: SIFT + KNN on every frame).

    ``lk`` tracks Shi-Tomasi corners with pyramidal Lucas-Kanade on the work image
    (``enhance.work_width``) and detects corners only to replace the points lost; the
    matching stage's RANSAC and everything after it are the same. Lengths are in pixels
    of the work image.
    """

    method: str = field(default="sift", metadata=_choices("sift", "lk"))
    # Which image Lucas-Kanade tracks: "enhanced" after CLAHE, "raw" the work image before
    # it, "normalised" the work image with its grey levels scaled to a mean of 128 and a
    # standard deviation of enhance.target_std. CLAHE's tiles are fixed to the image, so
    # equalised frames carry a pattern that stays put and pulls the measured motion toward
    # zero (0.2-0.6 % on a test texture); raw frames break Lucas-Kanade's constant
    # brightness under flicker; one gain and offset for the whole frame does neither.
    # Corners are always found in the enhanced image, where CLAHE spreads them.
    track_on: str = field(default="enhanced", metadata=_choices("enhanced", "raw", "normalised"))
    # How many points to keep; the trajectories' statistics average over them.
    max_points: int = field(default=400, metadata=_range(10, 100_000))
    # Shi-Tomasi: a corner's smaller eigenvalue at least this share of the strongest's.
    quality: float = field(default=0.01, metadata=_range(0.0, 1.0, lo_open=True))
    # Corners (new ones against the tracked ones too) at least this far apart.
    min_distance_px: float = field(default=7.0, metadata=_range(1.0, 100.0))
    block_px: int = field(default=5, metadata=_range(3, 31))  # corner measure's window
    # Lucas-Kanade window, and pyramid levels: a level doubles the reach.
    win_px: int = field(default=13, metadata=_range(5, 99))
    levels: int = field(default=3, metadata=_range(0, 8))
    # A point whose backward track lands further than this from its start is dropped.
    fb_max_px: float = field(default=0.5, metadata=_range(0.0, 50.0, lo_open=True))
    # On a noisy image the allowance follows the noise: this many Rayleigh scales of the
    # frame's backward misses (measured by their lower quartile), between fb_max_px and
    # fb_noisy_max_px. 0: the fixed fb_max_px.
    fb_noise_factor: float = field(default=0.0, metadata=_range(0.0, 10.0))
    fb_noisy_max_px: float = field(default=0.0, metadata=_range(0.0, 50.0))
    # Detect new corners every redetect_every frames, or when fewer than redetect_below
    # points are left.
    redetect_every: int = field(default=5, metadata=_range(1, 10_000))
    redetect_below: int = field(default=300, metadata=_range(0, 100_000))


@dataclass(frozen=True, slots=True)
class DecisionConfig:
    """Displacement statistics and the dual-threshold decision matrix (paper section 3.4)."""

    # The gate suppresses brakes only on standing, so the mean threshold bounds what the
    # camera can still call moving: CCVS1 reads 0 below 3 km/h, where a truck moves about
    # 32 px over the window at 704 px and 25 fps (0.3 km/h: 0.8 px a frame). Above 16 px
    # (8 x the paper's) the camera would miss creeping that CAN cannot see either.
    mean_threshold_px: float = field(default=2.05, metadata=_range(0.0, 16.0))  # kCumulative
    # Static against vibration, both standing; a spread of 5 px is no localisation noise.
    sigma_threshold_px: float = field(default=0.23, metadata=_range(0.0, 5.0))  # kSdThresh
    # The paper does not say how sigma_x and sigma_y combine; "max" makes either axis
    # count, "norm" is sqrt(sx^2 + sy^2).
    sigma_combine: str = field(default="max", metadata=_choices("max", "norm"))
    # Ours: "robust" uses the median displacement and 1.4826 * MAD instead of mean and std.
    statistics: str = field(default="paper", metadata=_choices("paper", "robust"))
    min_tracks: int = field(default=10, metadata=_range(4, 100_000))
    # Ours: with fewer than min_tracks full trajectories, a window whose frame-to-frame
    # global motions each exceed mean_threshold_px / (window - 1), all one way, and sum to
    # more than mean_threshold_px is moving rather than unknown (moving is the safe side).
    steady_without_tracks: bool = False
    # Ours: a window whose global motion is steady (as steady_without_tracks reads it) is
    # moving whatever its trajectories' mean says. Under heavy JPEG only a few
    # trajectories last the window and their mean is noise: a creep at 0.4 km/h read
    # 1.5 px against 2.05 while the image moved 3.4 px. A shake reverses and never passes.
    steady_moving: bool = False
    min_keypoints: int = field(default=30, metadata=_range(0, 100_000))
    # Ours: rigid cab shake moves all features together, which the spread cannot see. The
    # RMS of the frame-to-frame global motion about its mean over the window, in px, above
    # shake_threshold_px is vibration. 0 disables it.
    shake_threshold_px: float = field(default=0.0, metadata=_range(0.0, 5.0))
    # Ours: the frame-to-frame global motion (the median of the inliers' displacements,
    # which the shake, onset, return and steady rules use) leaves out inliers that moved
    # less than stuck_px while they are no more than half of them: features stuck to the
    # image (heavy compression's block pattern, burned-in text, the truck's body) stay put
    # while the road creeps by and would pull the median toward 0. Scaled with width like
    # the motion thresholds, not with the frame rate: it sits on the localisation noise of
    # a feature that did not move. 0 keeps every inlier; 2 px a frame (0.75 km/h at 704 px)
    # is no feature at rest.
    stuck_px: float = field(default=0.0, metadata=_range(0.0, 2.0))
    # Ours: and out of the trajectories' statistics. While the image (its global motions
    # summed over the window) gets more than 4 x stuck_px from where the window began, a
    # full trajectory that stayed within 2 x stuck_px (its jitter) of its start did not
    # move with the scene: it is stuck to the image and is left out of the mean and the
    # spread, so that four stuck features cannot outvote a moving road. Too few left:
    # unknown.
    stuck_tracks: bool = field(default=False, metadata={"digest_unless": False})
    # Ours: a spread of the trajectories' displacements above spread_max_px is far beyond
    # any cab shake (a rigid shake moves every feature together: its spread is the
    # localisation noise, a few tenths of a pixel), so the window is not standing: it is
    # spread_state ("moving": a forward camera's divergent flow; "unknown"). 0: off.
    spread_max_px: float = field(default=0.0, metadata={**_range(0.0, 5.0), "digest_unless": 0.0})
    # Ours: while the tracker is noise-limited (the backward check widened by the image's
    # noise in most of the window's frames: night gain), the trajectories' spread is the
    # tracker's own error, not a shake: the global motion's shake alone tells vibration
    # from static. The spread bound above still applies.
    noise_spread: bool = field(default=False, metadata={"digest_unless": False})
    spread_state: str = field(
        default="moving", metadata={**_choices("moving", "unknown"), "digest_unless": "moving"}
    )
    # Ours, per vehicle: False when the camera cannot tell standing from creeping at all
    # (``calibrate`` found that 0.3 km/h moves its image less than the tracker resolves):
    # every standing window is then unknown (reason "unresolved"), so the gate never
    # suppresses a brake on this camera. Left at True in the profiles; out of the digest.
    standing_resolvable: bool = field(default=True, metadata={"digest_unless": True})
    # Ours, per vehicle: the window (frames) a calibrated ``mean_threshold_px`` was learned
    # over. The threshold is px over the window, so a shorter window would read a creep
    # the calibration saw as standing: another ``tracks.window`` is refused. 0: none.
    calibrated_window: int = field(default=0, metadata={**_range(0, 64), "digest_unless": 0})
    # Ours: a spread that is parallax, not shake. A rigid cab shake moves the image nearly
    # uniformly; a camera that travels sees near things move more than far ones, and a
    # forward camera's image expands about where it goes. The trajectories' start-to-end
    # displacements fitted as an affine function of where they started: when the fitted
    # field's own spread (RMS about its mean) exceeds parallax_px (at reference_width), a
    # standing window is moving. Development sets: standing windows at most 0.62 px (the
    # strongest shake), creeping forward cameras read standing 0.55 px at the median.
    # 0: off.
    parallax_px: float = field(default=0.0, metadata={**_range(0.0, 16.0), "digest_unless": 0.0})
    # Ours: motion onset. The image's position (the frame-to-frame global motions summed)
    # over the last onset_history frames draws an envelope; a cab shake stays inside it. A
    # latest motion above onset_rate times the mean threshold's per-interval share
    # (mean_threshold_px / (window - 1)) that carries the image past the envelope by more
    # than onset_margin times that share, and by more than onset_envelope_share of its own
    # extent (a shake growing in amplitude pushes its envelope out a little each swing), is
    # moving, before the window's mean catches up. Until the history is full (after a
    # start or a lost frame) the rule runs only on a window whose motions all go one
    # way. 0 frames disables it.
    onset_history: int = field(default=0, metadata=_range(0, 1000))
    onset_rate: float = field(default=1.0, metadata=_range(0.0, 10.0))
    onset_margin: float = field(default=0.5, metadata=_range(0.0, 10.0))
    onset_envelope_share: float = field(default=0.4, metadata=_range(0.0, 10.0))
    # Ours: once the onset rule says moving, the truck stays moving for up to onset_hold
    # frames while the image stays past the edge of the envelope it left by the bar it
    # cleared. A truck pulling away keeps going while the window's mean catches up; out
    # of a strong shake its next swing would otherwise hide it for a frame or two. A
    # shake's swing that set the rule off comes straight back, and that ends the hold.
    # 0 disables it.
    onset_hold: int = field(default=0, metadata=_range(0, 1000))
    # Ours: a shake that has come back. A strong cab shake (1-1.5 px) carries the image
    # more than mean_threshold_px between the window's ends, so the mean rule reads
    # idling as moving. When the window's frame-to-frame motions reverse (one of them
    # points against their sum) and the image now lies, along that sum, no further than
    # return_margin times the per-interval share past every position it had between
    # return_history and return_recent frames ago, it has been here before: not moving
    # by the mean rule (the onset rule may still say moving). A truck at 0.3 km/h
    # (about 0.8 px per frame at 704 px) is 6 px past where it was 8 frames ago, more than
    # a 1.5 px shake can take back. 0 frames disables it. The rule withholds moving, so it
    # is bounded: at least 4 recent frames (a 0.3 km/h truck is 3.2 px on) and a margin of
    # at most 2 shares (1 px at 704 px).
    return_history: int = field(default=0, metadata=_range(0, 1000))
    return_recent: int = field(default=8, metadata=_range(4, 1000))
    return_margin: float = field(default=0.5, metadata=_range(0.0, 2.0))
    # Ours: the motion thresholds (mean, shake) hold at reference_width px and scale with
    # frame width / reference_width; the spread threshold does not, as it sits on the
    # localisation noise floor. 0 disables scaling (thresholds in raw pixels, as the paper).
    reference_width: int = field(default=0, metadata=_range(0, 4096))
    # Ours: the mean threshold holds at reference_fps; at another frame rate it is scaled by
    # the window's real duration over (window - 1) / reference_fps. 0 disables it.
    reference_fps: float = field(default=0.0, metadata=_range(0.0, 60.0))
    # Ours: a jump of the ROI's mean brightness larger than this (0..255) between frames
    # makes the next window frames unknown. 0 disables it.
    light_jump: float = field(default=0.0, metadata=_range(0.0, 255.0))
    # Ours: a change of light (the sun from behind a cloud, a tunnel, a lamp) changes the
    # brightness all over the ROI; a car entering it changes the region the car covers.
    # With light_cells > 0 the jump counts only when at least this share of the 16 cells
    # of a 4 x 4 grid over the ROI moved the same way by more than a quarter of
    # light_jump each (a car filling a third of the view moves 5-8 of them). 0: the
    # mean's jump alone, as before.
    light_cells: float = field(default=0.0, metadata={**_range(0.0, 1.0), "digest_unless": 0.0})


@dataclass(frozen=True, slots=True)
class HealthConfig:
    """Camera health: frames that are no evidence of the scene (``detector/health.py``).

    Ours (the paper has none); the same in every profile, as a frozen or black camera is
    no question of the paper's method. No key turns a check off: each range stops short
    of the value that would.
    """

    # A frame whose ROI differs from the frame before in at most this share of its pixels
    # is frozen. A live sensor changes 80-96 % of them between frames, 6-59 % after JPEG
    # q35 (low texture to asphalt); a frozen buffer none, 0.1-0.25 % with a live clock
    # burned in after it. Exact equality (0) is always frozen.
    frozen_share: float = field(default=0.005, metadata=_range(0.0, 0.02))
    # A frame equal (within frozen_share) to any of this many frames seen before it is
    # frozen: a capture that hangs can keep cycling through its ring of buffers (V4L2's
    # usual 4; two with double buffering) instead of repeating the last one, and a ring
    # of N gives the same pixels every N frames. 1 compares with the frame before only.
    repeat_frames: int = field(default=8, metadata=_range(1, 32))
    # An ROI with at least extreme_share of its pixels at or below black_level (video
    # black is 16) is black: a capped lens, a dead sensor, "no signal"; at or above
    # saturated_level (video white is 235), saturated: blinded.
    black_level: int = field(default=24, metadata=_range(0, 64))
    saturated_level: int = field(default=235, metadata=_range(192, 255))
    extreme_share: float = field(default=0.98, metadata=_range(0.5, 1.0))
    # An ROI flatter than this (standard deviation, 0..255) is blank: nothing to track.
    blank_std: float = field(default=2.0, metadata=_range(0.5, 20.0))
    # A frame more than this many frame periods (the median of the recent ones) after the
    # window's last frame restarts the window: 2.5 keeps one lost frame and restarts on
    # two, when the paper discards a trajectory unmatched in 2 consecutive frames.
    max_gap_periods: float = field(default=2.5, metadata=_range(1.5, 10.0))


@dataclass(frozen=True, slots=True)
class DetectorConfig:
    """Every parameter of the zero-speed detector."""

    name: str = "default"
    enhance: EnhanceConfig = EnhanceConfig()
    roi: RoiConfig = RoiConfig()
    features: FeaturesConfig = FeaturesConfig()
    matching: MatchingConfig = MatchingConfig()
    tracks: TracksConfig = TracksConfig()
    decision: DecisionConfig = DecisionConfig()
    # Off (the paper's SIFT + KNN) it stays out of the digest, so that adding the stage
    # left every earlier configuration's digest, and its expected outputs, as they were.
    flow: FlowConfig = field(default=FlowConfig(), metadata={"digest_unless": FlowConfig()})
    # At its defaults (every profile's) it stays out of the digest, like the keys below
    # marked so: adding them left the paper's digest and expected outputs as they were.
    health: HealthConfig = field(default=HealthConfig(), metadata={"digest_unless": HealthConfig()})


_T = TypeVar("_T")
_NO_DEFAULT = object()  # no "digest_unless": the key is always in the digest


def _type_name(tp: Any) -> str:
    names = {bool: "a boolean", int: "an integer", float: "a number", str: "a string"}
    return names.get(tp, getattr(tp, "__name__", str(tp)))


def _check_number(key: str, value: Any, tp: type, meta: Any) -> Any:
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key} = {value!r}: must be true or false")
        return value
    ok = isinstance(value, int) if tp is int else isinstance(value, (int, float))
    if isinstance(value, bool) or not ok:
        raise ConfigError(f"{key} = {value!r}: must be {_type_name(tp)}")
    number = tp(value)
    if isinstance(number, float) and not math.isfinite(number):
        raise ConfigError(f"{key} = {value!r}: must be a finite number")
    lo, hi = meta.get("lo"), meta.get("hi")
    lo_open = meta.get("lo_open", False)
    below = lo is not None and (number <= lo if lo_open else number < lo)
    above = hi is not None and number > hi
    if below or above:
        left = "(" if lo_open else "["
        lo_text = "-inf" if lo is None else f"{lo:g}"
        hi_text = "inf" if hi is None else f"{hi:g}"
        raise ConfigError(f"{key} = {value!r}: must be in {left}{lo_text}, {hi_text}]")
    return number


def check_int(key: str, value: object, lo: int, hi: int) -> None:
    """Reject ``value`` unless it is an integer in ``[lo, hi]``, naming ``key``."""
    _check_number(key, value, int, _range(lo, hi))


def check_float(key: str, value: object, lo: float, hi: float) -> None:
    """Reject ``value`` unless it is a finite number in ``[lo, hi]``, naming ``key``."""
    _check_number(key, value, float, _range(lo, hi))


def _convert(key: str, value: Any, tp: Any, meta: Any) -> Any:
    origin = get_origin(tp)
    args = get_args(tp)
    if origin is not None and type(None) in args:  # Optional[X]
        inner = next(a for a in args if a is not type(None))
        return _convert(key, value, inner, meta)
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ConfigError(f"{key} = {value!r}: must be a table")
        return _parse_table(tp, value, key)  # type: ignore[arg-type]
    if origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(f"{key} = {value!r}: must be a table")
        return {
            name: _convert(f"{key}.{name}", item, args[1], meta) for name, item in value.items()
        }
    if origin is tuple:
        if not isinstance(value, list):
            raise ConfigError(f"{key} = {value!r}: must be an array")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(
                _convert(f"{key}[{i}]", item, args[0], meta) for i, item in enumerate(value)
            )
        if len(value) != len(args):
            raise ConfigError(f"{key} = {value!r}: must be an array of {len(args)} values")
        return tuple(
            _convert(f"{key}[{i}]", item, sub, meta)
            for i, (item, sub) in enumerate(zip(value, args, strict=True))
        )
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key} = {value!r}: must be a string")
        choices = meta.get("choices")
        if choices and value not in choices:
            raise ConfigError(f"{key} = {value!r}: must be one of {', '.join(choices)}")
        return value
    if tp in (bool, int, float):
        return _check_number(key, value, tp, meta)
    raise ConfigError(f"{key}: unsupported type {tp!r}")  # pragma: no cover - a bug


def _parse_table(cls: type[_T], table: dict[str, Any], prefix: str) -> _T:
    hints = get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    kwargs: dict[str, Any] = {}
    for name, value in table.items():
        key = f"{prefix}.{name}" if prefix else name
        if name not in fields:
            allowed = ", ".join(sorted(fields))
            raise ConfigError(f"{key}: unknown key (allowed here: {allowed})")
        kwargs[name] = _convert(key, value, hints[name], fields[name].metadata)
    for name, f in fields.items():
        no_default = f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
        if no_default and name not in kwargs:
            key = f"{prefix}.{name}" if prefix else name
            raise ConfigError(f"{key}: missing (required)")
    return cls(**kwargs)


_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_-]{0,63}")


def _validate(cfg: DetectorConfig) -> None:
    """Checks that span several keys."""
    # The name goes into file names (NAME.P.expected.tsv, results headers): a word, no
    # dots or slashes, so that it can never name a path elsewhere.
    if not isinstance(cfg.name, str) or not _NAME.fullmatch(cfg.name):
        raise ConfigError(
            f"name = {cfg.name!r}: want 1-64 letters, digits, '_' or '-' (it names files)"
        )
    for name, prof in cfg.roi.profiles.items():
        key = f"roi.profiles.{name}"
        if prof.top >= prof.bottom:
            raise ConfigError(
                f"{key}: top = {prof.top!r} must be less than bottom = {prof.bottom!r}"
            )
        if prof.left >= prof.right:
            raise ConfigError(
                f"{key}: left = {prof.left!r} must be less than right = {prof.right!r}"
            )
        for i, (x0, y0, x1, y1) in enumerate(prof.mask):
            if x0 >= x1 or y0 >= y1:
                raise ConfigError(
                    f"{key}.mask[{i}] = {[x0, y0, x1, y1]!r}: want [left, top, right, bottom] "
                    "with left < right and top < bottom"
                )
    known = ", ".join(sorted(cfg.roi.profiles))
    if cfg.roi.default_profile not in cfg.roi.profiles:
        raise ConfigError(
            f"roi.default_profile = {cfg.roi.default_profile!r}: no such profile (have: {known})"
        )
    for i, rule in enumerate(cfg.roi.rules):
        if rule.profile not in cfg.roi.profiles:
            raise ConfigError(
                f"roi.rules[{i}].profile = {rule.profile!r}: no such profile (have: {known})"
            )
        lo, hi = rule.speed_min_kmh, rule.speed_max_kmh
        if lo is not None and hi is not None and lo >= hi:
            raise ConfigError(
                f"roi.rules[{i}]: speed_min_kmh = {lo!r} must be less than speed_max_kmh = {hi!r}"
            )
    e = cfg.enhance
    if e.clip_min > e.clip_max:
        raise ConfigError(
            f"enhance.clip_min = {e.clip_min!r} must not exceed enhance.clip_max = {e.clip_max!r}"
        )
    cw, window = cfg.decision.calibrated_window, cfg.tracks.window
    if cw and cw != window:
        raise ConfigError(
            f"decision.calibrated_window = {cw}: the calibrated threshold was learned over "
            f"{cw} frames and tracks.window = {window}: calibrate the vehicle again"
        )
    fl = cfg.flow
    if fl.redetect_below > fl.max_points:
        raise ConfigError(
            f"flow.redetect_below = {fl.redetect_below!r} must not exceed "
            f"flow.max_points = {fl.max_points!r}"
        )
    f = cfg.features
    if f.target_min > f.max_features:
        raise ConfigError(
            f"features.target_min = {f.target_min!r} must not exceed "
            f"features.max_features = {f.max_features!r}"
        )
    d = cfg.decision
    # The motion thresholds are multiplied by width / reference_width and by the frame
    # period x reference_fps: a reference far from any camera's would scale them out of
    # reach (reference_width = 1 makes 2.05 px at 704 px wide 1443 px).
    for key, value, lo, hi in (
        ("reference_width", d.reference_width, 160, 4096),
        ("reference_fps", d.reference_fps, 5.0, 60.0),
    ):
        if value != 0 and not lo <= value <= hi:
            raise ConfigError(f"decision.{key} = {value!r}: must be 0 (off) or in [{lo:g}, {hi:g}]")
    if d.return_history > 0 and d.return_recent >= d.return_history:
        raise ConfigError(
            f"decision.return_recent = {d.return_recent!r} must be less than "
            f"decision.return_history = {d.return_history!r}"
        )


def parse_config(text: str, *, source: str = "<config>") -> DetectorConfig:
    """Parse and validate a TOML configuration; unknown keys and bad values are errors."""
    try:
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{source}: not valid TOML: {err}") from err
    return config_from_table(table, source=source)


def config_from_table(table: dict[str, Any], *, source: str = "<config>") -> DetectorConfig:
    """Parse and validate an already-read TOML table (for a vehicle file's merged one)."""
    try:
        cfg = _parse_table(DetectorConfig, table, "")
        _validate(cfg)
    except ConfigError as err:
        raise ConfigError(f"{source}: {err}") from err
    return cfg


def read_toml(path: Path) -> dict[str, Any]:
    """A TOML file's table; an unreadable or malformed file is one ConfigError naming it."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise ConfigError(f"{path}: cannot read: {err.strerror or err}") from err
    except UnicodeDecodeError as err:
        raise ConfigError(
            f"{path}: not UTF-8 text (byte {err.object[err.start : err.start + 1]!r} at offset "
            f"{err.start}); a configuration is a UTF-8 TOML file"
        ) from err
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{path}: not valid TOML: {err}") from err


def load_config(path: Path) -> DetectorConfig:
    """Read and validate a TOML configuration file."""
    return config_from_table(read_toml(path), source=str(path))


def profile_path(name: str) -> Path:
    """Where the shipped profile ``name`` lives (``configs/NAME.toml``)."""
    if name not in PROFILES:
        raise ConfigError(f"profile {name!r}: unknown (known: {', '.join(PROFILES)})")
    packaged = Path(__file__).parent / "_configs" / f"{name}.toml"
    if packaged.is_file():
        return packaged
    return Path(__file__).resolve().parent.parent / "configs" / f"{name}.toml"


def load_profile(name: str) -> DetectorConfig:
    """Load a shipped profile by name (``paper`` or ``default``)."""
    return load_config(profile_path(name))


def _plain(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value


def _prune(value: Any, plain: Any) -> None:
    """Drop from ``plain`` (``value``'s plain form) every key at its ``digest_unless``."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        for f in dataclasses.fields(value):
            sub = getattr(value, f.name)
            if sub == f.metadata.get("digest_unless", _NO_DEFAULT):
                del plain[f.name]
            else:
                _prune(sub, plain[f.name])
    elif isinstance(value, dict):
        for key, sub in value.items():
            _prune(sub, plain[key])


def config_digest(cfg: DetectorConfig) -> str:
    """SHA-256 of the configuration's canonical JSON form: equal settings, equal digest."""
    plain = _plain(cfg)
    _prune(cfg, plain)
    text = json.dumps(plain, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(value)  # pragma: no cover - a bug


def config_to_toml(cfg: DetectorConfig) -> str:
    """The configuration as TOML that ``parse_config`` reads back to an equal value."""
    plain = _plain(cfg)
    lines = [f"name = {_toml_value(plain.pop('name'))}"]
    for section, table in plain.items():
        scalars = {k: v for k, v in table.items() if not isinstance(v, dict) and k != "rules"}
        lines += ["", f"[{section}]"]
        lines += [f"{k} = {_toml_value(v)}" for k, v in scalars.items() if v is not None]
        for key, sub in table.items():
            if isinstance(sub, dict):
                for name, prof in sub.items():
                    lines += ["", f"[{section}.{key}.{name}]"]
                    # An empty mask is left out, as from the digest: the attached config
                    # of a recording stays what it was before masks existed.
                    lines += [
                        f"{k} = {_toml_value(v)}"
                        for k, v in prof.items()
                        if v is not None and v != []
                    ]
        for rule in table.get("rules", []) if section == "roi" else []:
            lines += ["", "[[roi.rules]]"]
            lines += [f"{k} = {_toml_value(v)}" for k, v in rule.items() if v is not None]
    return "\n".join(lines) + "\n"
