"""A change of light against a car's brightness (``detector/light.py``)."""

from __future__ import annotations

import dataclasses

import numpy as np

from tests.framegen import quantize, texture
from zsd_replay.config import load_profile
from zsd_replay.detector import UnknownReason, ZeroSpeedDetector
from zsd_replay.detector.light import cell_levels, light_changed

W, H = 352, 288
PERIOD = 40_000_000


def _cfg(cells: float):
    cfg = load_profile("default")
    return dataclasses.replace(cfg, decision=dataclasses.replace(cfg.decision, light_cells=cells))


def _run(cfg, frames):
    det = ZeroSpeedDetector(cfg)
    return [det.process(f, i * PERIOD) for i, f in enumerate(frames)]


def _road() -> np.ndarray:
    # a dark, textured road (mean about 70) under a standing truck's camera
    return 70.0 + (texture(H, W, seed=1) - 128.0) * 0.35


def _light(gain: float, at: int = 12, frames: int = 24):
    """A standing camera; from frame ``at`` on the light over the whole scene is ``gain``."""
    rng = np.random.default_rng(0)
    road = _road()
    for i in range(frames):
        yield quantize(road * (gain if i >= at else 1.0), rng, 1.0)


def _car(at: int = 12, frames: int = 30, v: float = 6.0):
    """A standing camera; at frame ``at`` a bright textured car (mean about 200), a third of
    the view, is there (it came round a corner, or its lamps came on), then drives on at
    ``v`` px a frame."""
    rng = np.random.default_rng(0)
    road = _road()
    car = 200.0 + (texture(120, 170, seed=5) - 128.0) * 0.3
    for i in range(frames):
        img = road.copy()
        if i >= at:
            x = round(60 + v * (i - at))
            x1 = min(W, x + 170)
            if x1 > x:
                img[90:210, x:x1] = car[:, : x1 - x]
        yield quantize(img, rng, 1.0)


def test_the_light_over_the_whole_view_changing_is_a_light_change():
    """The sun from behind a cloud (x 1.8) or into a tunnel (x 0.5): every cell moves, and
    the next window is unknown, with the cell rule as without it."""
    for gain in (0.5, 1.8):
        for cells in (0.0, 0.75):
            res = _run(_cfg(cells), list(_light(gain)))
            assert [r.reason for r in res[12:17]] == [UnknownReason.LIGHT_CHANGE] * 5
            assert all(r.reason is not UnknownReason.LIGHT_CHANGE for r in res[:12])


def test_a_bright_car_in_a_third_of_the_view_is_no_light_change():
    """The car moves the ROI's mean by more than 30 levels in one frame (the rule without
    cells says light_change for a window); it is one region, and with the cells the
    standing truck reads standing or the mover's moving, never light_change."""
    frames = list(_car())
    roi = [f[14:259, 53:303] for f in frames]  # the default profile's ROI at 352 x 288
    assert 0.3 < (120 * 170) / roi[0].size < 0.35
    assert float(roi[12].mean()) - float(roi[11].mean()) > 30.0
    off = _run(_cfg(0.0), frames)
    on = _run(_cfg(0.75), frames)
    assert [r.reason for r in off[12:17]] == [UnknownReason.LIGHT_CHANGE] * 5
    assert all(r.reason is not UnknownReason.LIGHT_CHANGE for r in on)
    assert [r.state for r in on[:12]] == [r.state for r in off[:12]]
    assert all(r.state.standing for r in on[5:12])


def test_light_changed_counts_the_cells_that_moved_with_the_mean():
    before = np.full((4, 4), 60.0)
    assert light_changed(before, before * 1.8, 48.0, 30.0, 0.75)
    assert light_changed(before, before * 0.5, -30.0, 30.0, 0.75)
    car = before.copy()
    car[1:3, 0:3] += 150.0  # 6 of 16 cells
    assert not light_changed(before, car, 56.0, 30.0, 0.75)
    # the cells moving against the mean do not count for it
    mixed = before.copy()
    mixed[:, :2] += 120.0
    mixed[:, 2:] -= 20.0
    assert not light_changed(before, mixed, 50.0, 30.0, 0.75)
    # no cells of the frame before, or the rule off: the mean alone (the safe side)
    assert light_changed(None, car, 56.0, 30.0, 0.75)
    assert light_changed(before, car, 56.0, 30.0, 0.0)


def test_cell_levels_are_the_cells_means():
    img = np.zeros((8, 8), np.uint8)
    img[:4, :4] = 200
    cells = cell_levels(img)
    assert cells.shape == (4, 4)
    assert np.allclose(cells[:2, :2], 200.0) and np.allclose(cells[2:, :], 0.0)
    assert cell_levels(np.full((2, 2), 9, np.uint8)).tolist() == [[9.0] * 4] * 4
