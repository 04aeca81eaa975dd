"""``calibrate``: the camera's motion sensitivity, learned from a drive with CAN speed.

The standing rule compares the trajectories' mean displacement over the window (in px at
``reference_width`` and ``reference_fps``, the units ``frame_thresholds`` scales from) with
``mean_threshold_px``. The profile's 2.05 px was set for a blind-spot camera looking down at
the ground 1-2 m away; a forward, side or rear camera sees the ground and objects 5-50 m
away and its image moves a fraction of that at the same speed. Here that statistic is
divided by the CAN speed over the window, frame by frame, where the speed is valid and
inside ``band_kmh``:

- 3 km/h and up: the wheel-speed sensors (CCVS1) read 0 below about 3 km/h, and OBD-II
  speed comes in 1 km/h steps; every frame of the window must have a valid speed in the
  band, so a window half under it is left out;
- 8 km/h at most: the ratio must be the one of a creep, where every feature tracks. Faster,
  a horizon camera's near field moves several px a frame and its features stop tracking:
  the simulator's forward camera keeps 180-240 full trajectories at 10-12 km/h against
  350-390 creeping at 1.5-2.5 km/h, and the survivors are the far field. Its rear camera
  gave 0.31 px per km/h at 9-12 km/h on one drive, 0.9-1.5 at 4 km/h on another (1.3 for
  a 2.5 km/h creep). A band reaching 20 km/h would learn the far field's ratio and could
  call a camera unresolved that sees creep well.

Of those ratios the ``quantile`` (5 %) is kept: the fewest px per km/h (open road, far
field, few near features) is the case in which a creep must still be seen, and the 5 %
quantile rather than the minimum keeps one window that lost its features from deciding.
The mean threshold becomes ``THRESHOLD_KMH`` (0.22 km/h) times that ratio, never above the
profile's own (a calibration may only move frames toward ``moving``, the side that lets the
brake through). 0.22 km/h, not the 0.3 km/h of the band the gate must never miss
(``STANDING_BELOW_KMH``), is the margin the profile itself has on the camera it was set
for: 2.05 px on the blind-spot camera's 9.3-9.5 px per km/h is 0.22 km/h. A horizon
camera needs it more: its px per km/h follows how far the scene beside it is, and the
drive's scenes are not every scene the truck will stand in. The simulator's side camera
learned 2.39 px per km/h on one drive, and crept at 0.36 km/h past another scene at
1.86 (0.78 of it): at 0.3 km/h x 2.39 = 0.72 px that creep read standing, at
0.22 km/h x 2.39 = 0.53 px it does not.

When that threshold is under ``RESOLVE_PX`` (0.2 px) the camera cannot tell standing from
creeping: a still scene's window mean is 0.05 px from the tracker's noise alone (0.03-0.04 px
a frame at both ends of every trajectory), an idling cab's shake 0.1-0.4 px on the horizon
mounts, and a threshold under four times the noise cannot hold a creep apart from it (the
forward camera: 0.11 px). The vehicle file then says
``standing_resolvable = false`` and keeps the profile's threshold: every window the
detector would call standing is ``unknown`` (reason ``unresolved``), so the gate never
suppresses a brake on this camera. When in doubt, brake.
"""

from __future__ import annotations

import copy
import math
import re
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from zsd_replay.config import DetectorConfig
from zsd_replay.errors import ConfigError
from zsd_replay.recording import RecordingReader
from zsd_replay.recording import topics as t
from zsd_replay.recording.records import present
from zsd_replay.replay.calibrate import CalibrationError
from zsd_replay.replay.engine import FrameStep, replay_steps
from zsd_replay.replay.toml_edit import loads_edited, rounded, section_end, section_name

__all__ = [
    "BAND_KMH",
    "CALIBRATED_KEYS",
    "QUANTILE",
    "RESOLVE_PX",
    "STANDING_BELOW_KMH",
    "THRESHOLD_KMH",
    "Sensitivity",
    "SpeedRatios",
    "calibrate_sensitivity",
    "measure_sensitivity",
    "resolves",
    "set_decision_keys",
    "without_calibrated_keys",
]

STANDING_BELOW_KMH = 0.3
"""The slowest creep the gate must never take for a standstill (the issue's band)."""
THRESHOLD_KMH = 0.22
"""The speed the calibrated mean threshold is set at: the profile's own margin under 0.3 km/h."""
BAND_KMH = (3.0, 8.0)
"""CAN speeds (km/h) at which the ratio is measured: see the module docstring."""
QUANTILE = 0.05
"""The low quantile of the drive's px per km/h that the threshold is set from."""
RESOLVE_PX = 0.2
"""Under this mean threshold (px at the reference size and rate) standing is not resolved."""
MIN_FRAMES = 50
"""Fewest frames in the band to learn from (2 s at 25 fps)."""
CALIBRATED_KEYS = ("mean_threshold_px", "standing_resolvable", "calibrated_window")
"""The ``[detector.decision]`` keys that calibrate owns in a vehicle file."""


class SpeedRatios:
    """Per frame, the window's mean displacement per km/h of CAN speed (pure: numbers in).

    Feed each frame with :meth:`add`; a ratio is kept only when every frame of the window
    had a valid CAN speed inside the band and the detector measured the window.
    """

    def __init__(self, window: int, band_kmh: tuple[float, float] = BAND_KMH) -> None:
        self.band_kmh = band_kmh
        self._speeds: deque[float | None] = deque(maxlen=window)
        self.ratios: list[float] = []
        self.speeds: list[float] = []

    def add(self, speed_kmh: float | None, mean_ref_px: float | None) -> None:
        """Take the next frame: its CAN speed and the window's mean at the reference size.

        ``speed_kmh`` None: not valid; ``mean_ref_px`` None: the window was not measured.
        """
        lo, hi = self.band_kmh
        ok = speed_kmh is not None and math.isfinite(speed_kmh) and lo <= speed_kmh <= hi
        self._speeds.append(speed_kmh if ok else None)
        full = len(self._speeds) == self._speeds.maxlen
        if mean_ref_px is None or not full or any(v is None for v in self._speeds):
            return
        speed = float(np.mean([v for v in self._speeds if v is not None]))
        self.ratios.append(mean_ref_px / speed)
        self.speeds.append(speed)


@dataclass(frozen=True, slots=True)
class Sensitivity:
    """What calibrate learned of the camera's motion sensitivity, and what it writes."""

    px_per_kmh: float  # at the quantile, px over the window at the reference size and rate
    median_px_per_kmh: float
    quantile: float
    frames: int  # frames whose ratio was used
    band_kmh: tuple[float, float]
    speed_range_kmh: tuple[float, float]  # the CAN speeds the used frames had
    learned_px: float  # THRESHOLD_KMH x px_per_kmh
    profile_px: float  # the profile's own mean threshold, the ceiling
    resolvable: bool  # learned_px >= RESOLVE_PX, at the reference size and at the camera's
    frame_scale: float = 1.0  # the camera's px per reference px over the window (size, rate)
    kept_px: float | None = None  # the threshold the vehicle file ran with: a lower one stays
    kept_unresolved: bool = False  # the file already said standing is not resolvable: stays
    window: int = 5  # the trajectory window (frames) the ratio was measured over

    @property
    def standing_resolvable(self) -> bool:
        """Whether the vehicle file lets this camera decide standing after the calibration."""
        return self.resolvable and not self.kept_unresolved

    @property
    def keeps_file_threshold(self) -> bool:
        """Whether the threshold written is the lower one the vehicle file already had."""
        return self.kept_px is not None and self.threshold_px == self.kept_px < self.profile_px

    @property
    def threshold_px(self) -> float:
        """The mean threshold the vehicle runs with: the lowest of profile, learned and kept."""
        candidates = [self.profile_px]
        if self.resolvable:
            candidates.append(self.learned_px)
        if self.kept_px is not None:
            candidates.append(self.kept_px)
        return min(candidates)

    def keys(self) -> dict[str, Any]:
        """The ``[detector.decision]`` keys to write; None: leave the key to the profile.

        A calibration never raises the threshold a vehicle file already had, nor lets a
        camera decide standing that the file said cannot: it only moves frames toward
        ``moving`` or ``unknown``, the sides that let the brake through.
        """
        px = self.threshold_px
        if px >= self.profile_px:
            value: float | None = None
        elif self.kept_px is not None and px == self.kept_px:
            value = self.kept_px  # as the file had it, unrounded: never a hair higher
        else:
            value = round(px, 4)
        keys: dict[str, Any] = {
            "mean_threshold_px": value,
            "standing_resolvable": None if self.standing_resolvable else False,
        }
        # What the threshold means depends on the window: say which, when one is written.
        keys["calibrated_window"] = self.window if value is not None else None
        return keys

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready form."""
        return {
            "px_per_kmh": self.px_per_kmh,
            "median_px_per_kmh": self.median_px_per_kmh,
            "quantile": self.quantile,
            "frames": self.frames,
            "band_kmh": list(self.band_kmh),
            "speed_range_kmh": list(self.speed_range_kmh),
            "standing_below_kmh": STANDING_BELOW_KMH,
            "threshold_kmh": THRESHOLD_KMH,
            "learned_px": self.learned_px,
            "profile_px": self.profile_px,
            "threshold_px": self.threshold_px,
            "resolvable": self.resolvable,
            "resolve_px": RESOLVE_PX,
            "frame_scale": self.frame_scale,
            "kept_px": self.kept_px,
            "kept_unresolved": self.kept_unresolved,
            "standing_resolvable": self.standing_resolvable,
            "window": self.window,
        }


def resolves(learned_px: float, frame_scale: float) -> bool:
    """Whether a mean threshold of ``learned_px`` (reference px) is one the tracker resolves.

    At least ``RESOLVE_PX`` at the reference size and rate, and at the camera's own
    (``frame_scale``: its px per reference px over the window) when that is smaller. NaN
    is not resolved.
    """
    return bool(learned_px >= RESOLVE_PX and learned_px * min(1.0, frame_scale) >= RESOLVE_PX)


def measure_sensitivity(
    reader: RecordingReader,
    config: DetectorConfig,
    *,
    profile_px: float,
    band_kmh: tuple[float, float] = BAND_KMH,
    quantile: float = QUANTILE,
    min_frames: int = MIN_FRAMES,
    on_frame: Callable[[FrameStep], None] | None = None,
) -> Sensitivity:
    """The camera's px per km/h over ``reader``'s drive, run with ``config``.

    ``config``: the vehicle's detector without calibrated keys (its mask in). No CAN
    speed, or fewer than ``min_frames`` frames in ``band_kmh``, is a CalibrationError.
    """
    if not present(reader, t.VEHICLE_SPEED):
        raise CalibrationError(
            "the recording has no CAN speed: no speed, no sensitivity (calibrate --mask-only "
            "learns the mask alone, from the detector's moving frames)"
        )
    ratios = SpeedRatios(config.tracks.window, band_kmh)
    ref = config.decision.mean_threshold_px
    frames = 0
    scales: list[float] = []
    for step in replay_steps(reader, config):
        frames += 1
        if on_frame is not None:
            on_frame(step)
        r = step.result
        th = r.thresholds
        mean_ref = None
        if r.valid and th is not None and th.mean > 0.0:
            mean_ref = r.mean_displacement_px * ref / th.mean
            if ref > 0.0:
                scales.append(th.mean / ref)
        ratios.add(step.speed.speed_kmh if step.speed is not None else None, mean_ref)
    used = len(ratios.ratios)
    if used < min_frames:
        lo, hi = band_kmh
        raise CalibrationError(
            f"only {used} frames with a valid CAN speed at {lo:g}-{hi:g} km/h over the whole "
            f"window in {frames} frames; the sensitivity needs {min_frames}: give it a drive "
            f"in that band (calibrate --mask-only learns the mask alone)"
        )
    values = np.asarray(ratios.ratios, np.float64)
    low = float(np.quantile(values, quantile))
    learned = THRESHOLD_KMH * low
    # The floor holds at the camera's own size and rate too: a frame narrower than the
    # reference (or a faster rate) scales the threshold down in its pixels while the
    # tracker's noise there does not shrink (0.06 px at 352 wide, 0.03 at 704). Wider
    # frames are shrunk to the same work image, so their noise in reference px stays.
    scale = float(np.median(scales)) if scales else 1.0
    resolvable = resolves(learned, scale)
    return Sensitivity(
        px_per_kmh=low,
        median_px_per_kmh=float(np.median(values)),
        quantile=quantile,
        frames=used,
        band_kmh=band_kmh,
        speed_range_kmh=(min(ratios.speeds), max(ratios.speeds)),
        learned_px=learned,
        profile_px=profile_px,
        resolvable=resolvable,
        frame_scale=scale,
        window=config.tracks.window,
    )


def without_calibrated_keys(table: dict[str, Any]) -> dict[str, Any]:
    """A vehicle file's table with the keys calibrate owns taken out (a deep copy)."""
    out = copy.deepcopy(table)
    decision = out.get("detector", {}).get("decision")
    if isinstance(decision, dict):
        for key in CALIBRATED_KEYS:
            decision.pop(key, None)
    return out


def _value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return f"{value:.6g}" if isinstance(value, float) else repr(value)


def set_decision_keys(
    text: str, keys: dict[str, Any], note: str, before: dict[str, Any] | None = None
) -> str:
    """``text`` with each of ``keys`` set (None: removed) in its ``[detector.decision]``.

    Each key set carries ``note`` as its comment; every other line is kept as written.
    With ``before`` (the file's table), an edit that changed anything but those keys (a
    file that writes the decision table inline or with dotted keys) is refused.
    """
    lines = text.splitlines()
    at = next(
        (i for i, line in enumerate(lines) if section_name(line) == "detector.decision"), None
    )
    if at is None:
        if all(v is None for v in keys.values()):
            kept = text if text.endswith("\n") else text + "\n"
            if before is not None:
                _check(kept, before, keys)  # the keys written some other way: refused
            return kept
        lines += ["", "[detector.decision]"]
        at = len(lines) - 1
    end = section_end(lines, at)
    pattern = re.compile(r"^\s*(" + "|".join(map(re.escape, keys)) + r")\s*=")
    body = [line for line in lines[at + 1 : end] if not pattern.match(line)]
    new = [f"{k} = {_value(v)}  # {note}" for k, v in keys.items() if v is not None]
    edited = "\n".join([*lines[: at + 1], *new, *body, *lines[end:]]) + "\n"
    if before is not None:
        _check(edited, before, keys)
    return edited


def _check(text: str, before: dict[str, Any], keys: dict[str, Any]) -> None:
    after = loads_edited(text, "it")
    expect = copy.deepcopy(before)
    decision = expect.setdefault("detector", {}).setdefault("decision", {})
    for key, value in keys.items():
        decision.pop(key, None)
        if value is not None:
            decision[key] = value
    if not expect["detector"]["decision"]:
        expect["detector"].pop("decision")
        if not expect["detector"]:
            expect.pop("detector")
    if rounded(after, drop_empty=True) != rounded(expect, drop_empty=True):
        raise ConfigError(
            "the vehicle file writes its [detector.decision] in a form calibrate cannot edit "
            "safely (inline tables or dotted keys): write a [detector.decision] table"
        )


def calibrate_sensitivity(
    reader: RecordingReader,
    text: str,
    output: Path,
    on_frame: Callable[[FrameStep], None] | None = None,
) -> tuple[str, Sensitivity]:
    """``text`` (a vehicle file, its mask learned) with the sensitivity learned from ``reader``.

    The detector runs as the file configures it less the keys calibrate owns (so a second
    calibration measures with the profile's threshold, not with its own earlier one), but
    what is written is never less strict than what the file had: a lower threshold and a
    ``standing_resolvable = false`` already there stay (remove them by hand to start over).
    The edited text is checked to load as a vehicle. ``output``: where it will be written.
    """
    import tomllib

    from zsd_replay.vehicle_config import parse_vehicle

    table = tomllib.loads(text)
    base = parse_vehicle(without_calibrated_keys(table), source=str(output), base_dir=output.parent)
    profile_px = base.detector.decision.mean_threshold_px
    found = measure_sensitivity(reader, base.detector, profile_px=profile_px, on_frame=on_frame)
    # What the file already says stays when it is the stricter: a calibration (on another
    # drive, or after a person set the keys by hand) may lower the threshold, never raise it.
    current = parse_vehicle(table, source=str(output), base_dir=output.parent).detector.decision
    found = replace(
        found,
        kept_px=current.mean_threshold_px,
        kept_unresolved=not current.standing_resolvable,
    )
    lo, hi = found.band_kmh
    note = (
        f"zsd-replay calibrate: {THRESHOLD_KMH:g} km/h x {found.px_per_kmh:.4g} px per km/h "
        f"(the {found.quantile:.0%} quantile of {found.frames} frames at {lo:g}-{hi:g} km/h)"
    )
    if not found.resolvable:
        note += f"; under {RESOLVE_PX:g} px the camera cannot resolve standing"
    elif found.kept_unresolved:
        note += "; the file already said the camera cannot resolve standing: kept"
    if found.keeps_file_threshold:
        note += f"; the file's lower {found.kept_px:g} px kept"
    edited = set_decision_keys(text, found.keys(), note, before=table)
    parse_vehicle(tomllib.loads(edited), source=str(output), base_dir=output.parent)
    return edited, found
