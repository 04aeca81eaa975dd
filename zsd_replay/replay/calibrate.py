"""``calibrate``: the vehicle's mask, learned from a drive (the parts of the image fixed to it).

The truck's own hood, cab, mirror arms, a sun visor and burned-in text stand still in the
image while the truck moves; features on them say "standing" whatever the truck does. They
are found here per grid cell, from frame pairs ``lag`` frames apart in which the scene
clearly moves (CAN speed at or above ``min_speed_kmh`` at both frames; without a CAN speed,
the detector's ``moving`` at both), and the image as a whole changed:

- a cell is **still** in a pair when its pixels (less their mean) correlate with the same
  cell ``lag`` frames later by at least ``min_ncc`` and better, by ``peak_margin``, than
  with the cell shifted by 2 px in any of 8 directions. The shift test is what keeps the
  road out: a lane line or a kerb sliding along itself looks unchanged at zero shift, and
  just as unchanged shifted along its length; a pattern fixed to the image matches best
  where it was. Brightness and gain changes (auto-exposure) drop out of the correlation.
- a cell is **fixed** when it is textured (its pixels' spread at least ``min_texture`` grey
  level, the quantisation step of 8-bit video: on a flatter cell nothing can be told, and
  no feature is found there either; the detector's corner finder works on the normalised
  and CLAHE image, which lifts a cell of 1-2 grey levels to corners it tracks: a sun visor
  of 1.7 laid over the real dashcam clip held 230 of its 300 tracked features and read a
  drive at 50 km/h `vibration`, and a floor of 2 left it unmasked) and
  still in at least ``min_still_share`` of the pairs. A fixed cell with no fixed
  neighbour is dropped (the vehicle's parts are regions, a lone cell is a coincidence).

The mask is written as rectangles in frame fractions into every ROI profile of the vehicle
file (``RoiProfile.mask``), so the dynamic ROI's profiles all leave it out.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from zsd_replay.config import DetectorConfig, read_toml
from zsd_replay.detector import MotionState
from zsd_replay.errors import ConfigError, ZsdError
from zsd_replay.recording import RecordingReader
from zsd_replay.recording import topics as t
from zsd_replay.recording.records import present
from zsd_replay.replay.engine import FrameStep, decode_image, replay_steps
from zsd_replay.replay.toml_edit import loads_edited, rounded, section_end, section_name

__all__ = [
    "Calibration",
    "CalibrationError",
    "StillCells",
    "calibrate_recording",
    "cells_to_rects",
    "check_written",
    "read_toml_text",
    "set_mask",
    "vehicle_text_with_mask",
]

F32Array = npt.NDArray[np.float32]
BoolArray = npt.NDArray[np.bool_]

_BLOCK = 12  # pixels a cell is shrunk to on each side: the correlation's support
_SHIFT = 2  # px (shrunk image) of the shift test
_SHIFTS = tuple(
    (dx, dy) for dx in (-_SHIFT, 0, _SHIFT) for dy in (-_SHIFT, 0, _SHIFT) if (dx, dy) != (0, 0)
)


class CalibrationError(ZsdError):
    """A recording that cannot teach a mask (too little motion, no camera)."""


def _blocks(image: F32Array, rows: int, cols: int) -> F32Array:
    """The image's cells as (rows, cols, pixels), each less its mean."""
    b = image.reshape(rows, _BLOCK, cols, _BLOCK).transpose(0, 2, 1, 3).reshape(rows, cols, -1)
    return np.asarray(b - b.mean(axis=-1, keepdims=True), np.float32)


def _ncc(a: F32Array, b: F32Array) -> F32Array:
    num = (a * b).sum(axis=-1)
    den = np.sqrt((a * a).sum(axis=-1) * (b * b).sum(axis=-1)) + 1e-6
    return np.asarray(num / den, np.float32)


class StillCells:
    """Per grid cell, in how many scene-moving frame pairs it stayed still (pure: arrays in).

    Feed grey frames in order with :meth:`add`, each with whether the scene moves at it;
    :meth:`fixed` says which cells are fixed to the vehicle.
    """

    def __init__(
        self,
        *,
        cols: int = 64,
        rows: int = 36,
        lag: int = 5,
        min_ncc: float = 0.5,
        peak_margin: float = 0.03,
        min_texture: float = 1.0,
        min_still_share: float = 0.6,
        min_changed_share: float = 0.3,
    ) -> None:
        self.cols, self.rows, self.lag = cols, rows, lag
        self.min_ncc, self.peak_margin = min_ncc, peak_margin
        self.min_texture, self.min_still_share = min_texture, min_still_share
        self.min_changed_share = min_changed_share
        self._recent: list[tuple[F32Array, bool]] = []
        self._still = np.zeros((rows, cols), np.int64)
        self._texture: list[F32Array] = []
        self.pairs = 0
        self.shape: tuple[int, int] | None = None

    def add(self, gray: npt.NDArray[np.uint8], moving: bool) -> None:
        """Take the next grey frame; ``moving``: the scene moves at it (speed or detector)."""
        if self.shape is not None and gray.shape != self.shape:
            self._recent.clear()  # a new resolution: pairs across it mean nothing
        self.shape = (int(gray.shape[0]), int(gray.shape[1]))
        size = (self.cols * _BLOCK, self.rows * _BLOCK)
        small = np.asarray(cv2.resize(gray, size, interpolation=cv2.INTER_AREA), np.float32)
        blocks = _blocks(small, self.rows, self.cols)
        if len(self._texture) < 1000 and len(self._recent) % 2 == 0:
            self._texture.append(blocks.std(axis=-1))
        self._recent.append((small, moving))
        if len(self._recent) <= self.lag:
            return
        before, moved = self._recent.pop(0)
        if not (moved and moving):
            return
        a = _blocks(before, self.rows, self.cols)
        here = _ncc(a, blocks)
        best = np.full(here.shape, -1.0, np.float32)
        for dx, dy in _SHIFTS:
            shifted = np.roll(small, (dy, dx), axis=(0, 1))
            best = np.maximum(best, _ncc(a, _blocks(shifted, self.rows, self.cols)))
        still = (here >= self.min_ncc) & (here >= best + self.peak_margin)
        textured = self.textured()
        # The rest of the image must move: a pair where most textured cells stayed is a
        # standstill the speed did not show (or a frozen camera), no evidence.
        n = int(np.count_nonzero(textured))
        if n == 0 or np.count_nonzero(~still & textured) < self.min_changed_share * n:
            return
        self._still += still
        self.pairs += 1

    def textured(self) -> BoolArray:
        """Cells with enough texture to tell still from moving (the median spread)."""
        if not self._texture:
            return np.zeros((self.rows, self.cols), bool)
        return np.asarray(np.median(self._texture, axis=0) >= self.min_texture)

    def fixed(self) -> BoolArray:
        """Cells fixed to the vehicle: textured, still in enough pairs, not alone."""
        if self.pairs == 0:
            return np.zeros((self.rows, self.cols), bool)
        cells = self.textured() & (self._still >= self.min_still_share * self.pairs)
        neighbours = cv2.filter2D(cells.astype(np.float32), -1, np.ones((3, 3), np.float32))
        return np.asarray(cells & (neighbours >= 2.0))


def cells_to_rects(cells: BoolArray) -> list[tuple[float, float, float, float]]:
    """Masked cells as few rectangles [left, top, right, bottom] in frame fractions.

    Runs of cells along each row, merged with the identical run of the row above.
    """
    rows, cols = cells.shape
    open_runs: dict[tuple[int, int], int] = {}  # (c0, c1) -> first row
    rects: list[tuple[int, int, int, int]] = []
    for r in range(rows + 1):
        runs: set[tuple[int, int]] = set()
        if r < rows:
            c = 0
            while c < cols:
                if cells[r, c]:
                    start = c
                    while c < cols and cells[r, c]:
                        c += 1
                    runs.add((start, c))
                else:
                    c += 1
        for run in list(open_runs):
            if run not in runs:
                rects.append((run[0], open_runs.pop(run), run[1], r))
        for run in runs:
            open_runs.setdefault(run, r)
    rects.sort(key=lambda q: (q[1], q[0]))
    return [
        (round(c0 / cols, 6), round(r0 / rows, 6), round(c1 / cols, 6), round(r1 / rows, 6))
        for c0, r0, c1, r1 in rects
    ]


@dataclass(frozen=True, slots=True)
class Calibration:
    """What ``calibrate`` learned: the mask, and the evidence it came from."""

    rects: tuple[tuple[float, float, float, float], ...]
    cells: int  # masked cells
    grid: tuple[int, int]  # cols, rows
    pairs: int  # frame pairs with the scene moving, used
    frames: int
    basis: str  # "can_speed" or "detector"

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready form."""
        return {
            "mask": [list(r) for r in self.rects],
            "cells": self.cells,
            "grid": list(self.grid),
            "pairs": self.pairs,
            "frames": self.frames,
            "basis": self.basis,
        }


def calibrate_recording(
    reader: RecordingReader,
    config: DetectorConfig,
    *,
    min_speed_kmh: float = 5.0,
    min_pairs: int = 100,
    cells: StillCells | None = None,
    on_frame: Callable[[FrameStep], None] | None = None,
) -> Calibration:
    """Learn the vehicle's mask from ``reader``'s drive; too little motion is an error.

    The detector runs with ``config`` only to say which frames move when the recording
    has no CAN speed; a mask already in ``config`` does not change what is learned, as the
    cells are measured on the whole frame.
    """
    still = cells if cells is not None else StillCells()
    frames = 0
    basis = "can_speed" if present(reader, t.VEHICLE_SPEED) else "detector"
    for step in replay_steps(reader, config):
        frames += 1
        if on_frame is not None:
            on_frame(step)
        gray = decode_image(step.jpeg, gray=True)
        if gray is None:
            continue
        if basis == "can_speed":
            kmh = step.speed.speed_kmh if step.speed is not None else None
            moving = kmh is not None and kmh >= min_speed_kmh
        else:
            moving = step.result.state is MotionState.MOVING
        still.add(gray, moving)
    if still.pairs < min_pairs:
        what = f"CAN speed >= {min_speed_kmh:g} km/h" if basis == "can_speed" else "detector moving"
        raise CalibrationError(
            f"only {still.pairs} frame pairs with the scene moving ({what}, {still.lag} frames "
            f"apart) in {frames} frames; calibrate needs {min_pairs}: give it a drive"
        )
    fixed = still.fixed()
    return Calibration(
        rects=tuple(cells_to_rects(fixed)),
        cells=int(np.count_nonzero(fixed)),
        grid=(still.cols, still.rows),
        pairs=still.pairs,
        frames=frames,
        basis=basis,
    )


def _mask_line(rects: Sequence[tuple[float, float, float, float]]) -> str:
    items = ", ".join("[" + ", ".join(f"{v:.6g}" for v in r) + "]" for r in rects)
    return f"mask = [{items}]  # zsd-replay calibrate: [left, top, right, bottom], frame fractions"


def _replace_in_section(lines: list[str], header: int, new: str) -> list[str]:
    """``lines`` with the section at ``header``'s ``mask = ...`` replaced by ``new``."""
    end = section_end(lines, header)
    body = lines[header + 1 : end]
    out: list[str] = []
    skipping = 0
    for line in body:
        if skipping > 0:
            skipping += line.count("[") - line.count("]")
            continue
        if re.match(r"^\s*mask\s*=", line):
            value = line.split("=", 1)[1].split("#", 1)[0]
            skipping = value.count("[") - value.count("]")
            continue
        out.append(line)
    return [*lines[: header + 1], new, *out, *lines[end:]]


def set_mask(
    text: str,
    profiles: Sequence[str],
    rects: Sequence[tuple[float, float, float, float]],
) -> str:
    """A vehicle file's ``text`` with ``mask`` set in ``[detector.roi.profiles.NAME]`` each.

    Everything else, comments too, is kept as written. Where the file writes a profile in a
    form this edit cannot follow (inline tables, dotted keys), it refuses rather than guess.
    """
    lines = text.splitlines()
    new = _mask_line(rects)
    for name in profiles:
        wanted = f"detector.roi.profiles.{name}"
        at = next((i for i, line in enumerate(lines) if section_name(line) == wanted), None)
        if at is None:
            lines += ["", f"[{wanted}]", new]
        else:
            lines = _replace_in_section(lines, at, new)
    return "\n".join(lines) + "\n"


def check_written(text: str, before: dict[str, Any], profiles: Sequence[str], rects: Any) -> None:
    """Refuse an edit that changed anything but the masks (a form ``set_mask`` misread)."""
    after = loads_edited(text, "the mask")
    expect = dict(before)
    det = dict(expect.get("detector", {}))
    roi = dict(det.get("roi", {}))
    profs = dict(roi.get("profiles", {}))
    for name in profiles:
        prof = dict(profs.get(name, {}))
        prof["mask"] = [list(r) for r in rects]
        profs[name] = prof
    roi["profiles"] = profs
    det["roi"] = roi
    expect["detector"] = det
    if rounded(after) != rounded(expect):
        raise ConfigError(
            "the vehicle file writes its ROI profiles in a form calibrate cannot edit safely "
            "(inline tables or dotted keys): write [detector.roi.profiles.NAME] tables"
        )


def vehicle_text_with_mask(
    output: Path,
    calibration: Calibration,
    *,
    base: Path | None = None,
    name: str = "vehicle",
    profile: str = "default",
) -> tuple[str, list[str]]:
    """A vehicle file's text with ``calibration``'s mask set, checked, and the profiles set.

    The file read is ``base`` (or ``output`` itself when it exists): every key and comment
    of it is kept, the mask is set in each of its detector's ROI profiles, and the result
    is checked to load as a vehicle (the caller writes it, atomically, to ``output``). With
    no file to start from, a new one names ``name`` and ``profile``.
    """
    from zsd_replay.vehicle_config import parse_vehicle

    source = base if base is not None else output if output.exists() else None
    if source is None:
        text = f'[vehicle]\nname = "{name}"\nprofile = "{profile}"\n'
        table = read_toml_text(text)
    else:
        text = source.read_text(encoding="utf-8")
        table = read_toml(source)
    # Which ROI profiles the vehicle's detector has: all of them get the mask, so that
    # the dynamic ROI (profiles chosen by speed) leaves the vehicle out in every one.
    origin = source or output
    vehicle = parse_vehicle(table, source=str(origin), base_dir=origin.parent)
    profiles = sorted(vehicle.detector.roi.profiles)
    edited = set_mask(text, profiles, calibration.rects)
    check_written(edited, table, profiles, calibration.rects)
    # The file must load as a vehicle before it replaces the old one.
    parse_vehicle(read_toml_text(edited), source=str(output), base_dir=output.parent)
    return edited, profiles


def read_toml_text(text: str) -> dict[str, Any]:
    """``text`` as a TOML table (text this module wrote)."""
    import tomllib

    return tomllib.loads(text)
