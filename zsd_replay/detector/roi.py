"""The region of interest and the dynamic ROI: profiles chosen by rules on vehicle signals."""

from __future__ import annotations

from zsd_replay.config import RoiConfig, RoiProfile, RoiRule
from zsd_replay.detector.result import Roi, VehicleSignals

__all__ = ["roi_pixels", "rule_matches", "select_profile"]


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
