"""The region of interest and the dynamic ROI: profiles chosen by rules on vehicle signals."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from zsd_replay.config import RoiConfig, RoiProfile, RoiRule
from zsd_replay.detector.result import Roi, VehicleSignals

__all__ = ["mask_pixels", "roi_pixels", "rule_matches", "select_profile"]


def roi_pixels(profile: RoiProfile, width: int, height: int) -> Roi:
    """The profile's fractions of a ``width`` x ``height`` frame, in whole pixels."""
    x0 = round(profile.left * width)
    x1 = round(profile.right * width)
    y0 = round(profile.top * height)
    y1 = round(profile.bottom * height)
    return Roi(
        x0=max(0, x0),
        y0=max(0, y0),
        x1=min(width, max(x1, x0 + 1)),
        y1=min(height, max(y1, y0 + 1)),
    )


def mask_pixels(profile: RoiProfile, width: int, height: int) -> npt.NDArray[np.uint8] | None:
    """The ROI's pixels the detector may look at: 255 in the ROI crop, 0 where masked.

    None when the profile masks nothing, so that an unmasked profile runs exactly as before.
    A mask rectangle covers every pixel it touches (rounded outward): a pixel half on the
    hood is no road.
    """
    if not profile.mask:
        return None
    roi = roi_pixels(profile, width, height)
    keep = np.full((roi.y1 - roi.y0, roi.x1 - roi.x0), 255, np.uint8)
    for left, top, right, bottom in profile.mask:
        x0 = max(0, int(np.floor(left * width)) - roi.x0)
        y0 = max(0, int(np.floor(top * height)) - roi.y0)
        x1 = min(keep.shape[1], int(np.ceil(right * width)) - roi.x0)
        y1 = min(keep.shape[0], int(np.ceil(bottom * height)) - roi.y0)
        if x1 > x0 and y1 > y0:
            keep[y0:y1, x0:x1] = 0
    return keep


def rule_matches(rule: RoiRule, signals: VehicleSignals) -> bool:
    """Whether every condition of ``rule`` holds; an unknown signal fails its condition."""
    speed = signals.speed_kmh
    if rule.speed_min_kmh is not None and (speed is None or speed < rule.speed_min_kmh):
        return False
    if rule.speed_max_kmh is not None and (speed is None or speed >= rule.speed_max_kmh):
        return False
    if rule.gear is not None and signals.gear != rule.gear:
        return False
    return rule.turn_signal is None or signals.turn_signal == rule.turn_signal


def select_profile(cfg: RoiConfig, signals: VehicleSignals | None) -> str:
    """The first rule that matches names the profile; none matching, the default profile."""
    if signals is not None:
        for rule in cfg.rules:
            if rule_matches(rule, signals):
                return rule.profile
    return cfg.default_profile
