"""The traffic compositor: a held frame, noise, a shake, textured movers crossing it."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from zsd_replay.errors import ConfigError
from zsd_replay.synth.traffic import TrafficSpec, compose_traffic, plan_traffic

SCRIPT = Path(__file__).parents[2] / "scripts" / "traffic_clip.py"


def _clip(
    seed: int, n: int = 6, size: tuple[int, int] = (120, 200), blur: float = 1.5
) -> list[np.ndarray]:
    """Textured BGR frames: blurred noise, corners and gradients at every scale."""
    rng = np.random.default_rng(seed)
    frames = []
    for _ in range(n):
        raw = rng.integers(0, 256, (*size, 3), dtype=np.uint8)
        frames.append(np.asarray(cv2.GaussianBlur(raw, (0, 0), blur), np.uint8))
    return frames


def _images(spec: TrafficSpec) -> list[np.ndarray]:
    return [f.image for f in compose_traffic(_clip(1), _clip(2), spec)]


def test_the_same_seed_gives_the_same_pixels_and_another_seed_others() -> None:
    spec = TrafficSpec(frames=12, shake_px=0.6, seed=5)
    a, b = _images(spec), _images(spec)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    c = _images(TrafficSpec(frames=12, shake_px=0.6, seed=6))
    assert not any(np.array_equal(x, y) for x, y in zip(a, c, strict=True))


def test_the_background_away_from_the_movers_stands_still() -> None:
    source = _clip(1)
    spec = TrafficSpec(frames=30, cover=0.33, noise_std=0.0, seed=3)
    plan = plan_traffic(source, _clip(2), spec)
    frames = list(compose_traffic(source, _clip(2), spec))
    never = ~np.any([f.touched for f in frames], axis=0)
    assert 0.1 < never.mean() < 0.95, never.mean()  # the movers pass, and leave some be
    for f in frames:
        assert np.array_equal(f.image[never], plan.background[never])
        assert f.state == "static"


def test_a_live_sensor_is_never_bit_identical() -> None:
    spec = TrafficSpec(frames=3, cover=0.0, noise_std=1.5, seed=3)
    a, b, _ = _images(spec)
    diff = a.astype(np.int16) - b.astype(np.int16)
    assert np.mean(diff != 0) > 0.5
    assert abs(float(diff.mean())) < 0.05 and 1.5 < float(diff.std()) < 2.7  # sqrt(2) x 1.5


def test_the_movers_cross_from_edge_to_edge_and_cover_no_more_than_asked() -> None:
    source = _clip(1)
    spec = TrafficSpec(frames=80, cover=0.33, noise_std=0.0, seed=4)
    plan = plan_traffic(source, _clip(2), spec)
    frames = list(compose_traffic(source, _clip(2), spec))
    width = plan.background.shape[1]
    assert len(plan.movers) >= 3
    assert max(f.movers for f in frames) >= 2  # sometimes more than one at once
    assert all(f.covered <= spec.cover for f in frames)
    assert max(f.covered for f in frames) > 0.15
    for m in plan.movers:
        assert 2.0 <= abs(m.speed) <= 40.0
        assert 0.10 * width - 1 <= m.alpha.shape[1] <= 0.35 * width + 1
        # it starts just outside the edge it enters from, and leaves by the other
        assert not m.in_view(m.start, width) and m.in_view(m.start + 1, width)
        assert (m.left(m.start) < 0) == (m.speed > 0)


def test_a_mover_moves_by_its_speed_with_sub_pixel_steps() -> None:
    # over a black road the picture is the mover alone: its centroid is where it is
    source = [np.zeros((120, 200, 3), np.uint8)] * 3
    spec = TrafficSpec(frames=60, cover=0.15, noise_std=0.0, max_movers=1, seed=8)
    plan = plan_traffic(source, _clip(2), spec)
    frames = list(compose_traffic(source, _clip(2), spec))
    width = plan.background.shape[1]
    steps = 0
    for i in range(1, len(frames)):
        a, b = frames[i - 1], frames[i]
        inside = [
            f.touched.any() and not (f.touched[:, 0].any() or f.touched[:, -1].any())
            for f in (a, b)
        ]
        if not all(inside):
            continue
        (m,) = [m for m in plan.movers if m.in_view(i, width)]
        ca, cb = (_centroid_x(f.image) for f in (a, b))
        assert cb - ca == pytest.approx(m.speed, abs=0.05)
        steps += 1
    assert steps >= 5
    assert any(m.speed != round(m.speed) for m in plan.movers)  # sub-pixel


def _centroid_x(image: np.ndarray) -> float:
    mass = image.astype(np.float64).sum(axis=(0, 2))
    return float((mass * np.arange(mass.size)).sum() / mass.sum())


def test_the_shake_moves_the_whole_image_by_the_planned_offsets() -> None:
    source = _clip(1, blur=4.0)  # smooth: two linear interpolations hardly blur it
    spec = TrafficSpec(frames=10, cover=0.0, shake_px=0.8, noise_std=0.0, seed=9)
    plan = plan_traffic(source, _clip(2), spec)
    frames = list(compose_traffic(source, _clip(2), spec))
    assert {f.state for f in frames} == {"vibration"}
    assert 0.0 < np.abs(plan.shake).max() <= 0.8
    bg = plan.background.astype(np.float64)[4:-4, 4:-4]
    for f, (dx, dy) in zip(frames, plan.shake, strict=True):
        err = {}
        for sign in (-1.0, 1.0):
            back = np.array([[1.0, 0.0, sign * dx], [0.0, 1.0, sign * dy]])
            undone = cv2.warpAffine(f.image.astype(np.float64), back, f.image.shape[1::-1])
            err[sign] = float(np.abs(undone[4:-4, 4:-4] - bg).mean())
        # shifted back by the planned offset the frame is the background again, to the
        # rounding to 8 bits (0.25 levels); shifted the other way it is not
        assert err[-1.0] < 0.35, err
        if max(abs(dx), abs(dy)) > 0.2:
            assert err[-1.0] < 0.6 * err[1.0], err


@pytest.mark.parametrize(
    "spec",
    [
        TrafficSpec(cover=1.5),
        TrafficSpec(frames=0),
        TrafficSpec(shake_px=-1.0),
        TrafficSpec(speed_px=(40.0, 2.0)),
        TrafficSpec(width=(0.0, 0.3)),
    ],
)
def test_a_bad_spec_is_refused_naming_the_value(spec: TrafficSpec) -> None:
    with pytest.raises(ConfigError, match="traffic"):
        plan_traffic(_clip(1), [], spec)


def test_the_script_refuses_bad_input_in_one_line(tmp_path: Path) -> None:
    out = tmp_path / "x.mp4"
    missing = tmp_path / "none.mp4"
    for args in (["--source", str(missing)], ["--source", str(SCRIPT), "--donor", str(SCRIPT)]):
        run = subprocess.run(
            [sys.executable, str(SCRIPT), str(out), *args], capture_output=True, text=True
        )
        assert run.returncode == 1
        assert run.stderr.count("\n") == 1 and run.stderr.startswith("traffic_clip: ")
        assert "Traceback" not in run.stderr
    assert not out.exists()
