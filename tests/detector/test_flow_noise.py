"""The backward check's allowance follows the image's noise: night and rain keep their points.

A fixed 0.05 px allowance dropped 85 % of the points a frame of a standing camera at night
(sensor gain), so few trajectories lasted the window and standing read ``few_tracks``.
"""

from __future__ import annotations

import dataclasses
from functools import cache

import numpy as np
import pytest

from zsd_replay.config import DetectorConfig, load_profile
from zsd_replay.detector import MotionState, UnknownReason, ZeroSpeedDetector
from zsd_replay.detector.decision import explain
from zsd_replay.detector.flow import fb_allowance
from zsd_replay.detector.result import DetectorResult
from zsd_replay.synth import ClipSpec, generate_clip
from zsd_replay.synth.clip import FrameLabel
from zsd_replay.synth.scene import ShakeSpec

WINDOW = 5
SIZE = (704, 576)


def _rayleigh(scale: float, n: int = 400, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).rayleigh(scale, n)


def test_the_allowance_is_the_fixed_one_on_still_texture():
    fb = _rayleigh(0.003)  # still texture by day: misses of a few thousandths
    assert fb_allowance(fb, fb_max_px=0.05, noise_factor=1.5, noisy_max_px=0.3) == 0.05


def test_the_allowance_follows_the_noise_scale_between_its_bounds():
    fb = _rayleigh(0.08)  # a standing camera at night: misses of about 0.1 px
    got = fb_allowance(fb, fb_max_px=0.05, noise_factor=1.5, noisy_max_px=0.3)
    assert got == pytest.approx(1.5 * 0.08, rel=0.1)
    # Never beyond the bound, however noisy.
    assert fb_allowance(_rayleigh(0.25), fb_max_px=0.05, noise_factor=1.5, noisy_max_px=0.3) == 0.3


def test_failed_points_do_not_raise_the_allowance():
    """Occlusions and rain streaks miss by pixels, a mean of the misses would follow them;
    the lower quartile moves little while most points track."""
    clean = _rayleigh(0.03)
    failed = np.random.default_rng(1).uniform(1.0, 9.0, 400)
    a = fb_allowance(clean, fb_max_px=0.02, noise_factor=1.5, noisy_max_px=0.3)
    # A quarter failed: the quartile is the clean points' third (0.90 scales, not 0.76).
    b = fb_allowance(
        np.concatenate([clean[:300], failed[:100]]),
        fb_max_px=0.02,
        noise_factor=1.5,
        noisy_max_px=0.3,
    )
    assert b == pytest.approx(a, rel=0.3)
    # Most failed (a vehicle passing close): the quartile is a failure, not the noise.
    c = fb_allowance(
        np.concatenate([clean[:50], failed[:350]]),
        fb_max_px=0.02,
        noise_factor=1.5,
        noisy_max_px=0.3,
    )
    assert c == 0.02


def test_no_factor_or_too_few_points_keep_the_fixed_allowance():
    fb = _rayleigh(0.08)
    assert fb_allowance(fb, fb_max_px=0.05) == 0.05
    assert fb_allowance(fb[:19], fb_max_px=0.05, noise_factor=1.5, noisy_max_px=0.3) == 0.05


def _fixed(cfg: DetectorConfig) -> DetectorConfig:
    """``cfg`` with the backward check's fixed allowance, as before the noise rule."""
    return dataclasses.replace(cfg, flow=dataclasses.replace(cfg.flow, fb_noise_factor=0.0))


@cache
def _clip(spec: ClipSpec) -> tuple[tuple[int, np.ndarray, FrameLabel], ...]:
    return tuple((f.log_time, f.image, f.label) for f in generate_clip(spec).frames())


def _run(spec: ClipSpec, cfg: DetectorConfig) -> list[tuple[DetectorResult, FrameLabel]]:
    det = ZeroSpeedDetector(cfg)
    return [(det.process(image, t), label) for t, image, label in _clip(spec)]


NIGHT_SHAKE = ClipSpec("idle", 4, 2.0, SIZE, 25.0, ("night",), shake=ShakeSpec(1.0, 1.5))


def test_a_standing_camera_at_night_under_a_strong_shake_reads_unmoving():
    cfg = load_profile("default")
    after = _run(NIGHT_SHAKE, cfg)[WINDOW - 1 :]
    assert all(label.speed_kmh == 0.0 for _, label in after)
    assert all(r.state.standing for r, _ in after), [r.reason for r, _ in after]
    assert min(r.full_tracks for r, _ in after) >= 2 * cfg.decision.min_tracks
    # The fixed allowance loses most points to the noise: standing was few_tracks then.
    before = _run(NIGHT_SHAKE, _fixed(cfg))[WINDOW - 1 :]
    assert any(r.reason is UnknownReason.FEW_TRACKS for r, _ in before)


def test_a_standing_camera_in_rain_reads_unmoving():
    spec = ClipSpec("static", 3, 2.0, SIZE, 25.0, ("rain",))
    after = _run(spec, load_profile("default"))[WINDOW - 1 :]
    assert all(r.state.standing for r, _ in after), [r.reason for r, _ in after]


def _first_moving(results: list[tuple[DetectorResult, FrameLabel]]) -> int:
    return next(i for i, (r, _) in enumerate(results) if r.state is MotionState.MOVING)


@pytest.mark.parametrize(
    "spec",
    [
        ClipSpec("creep", 3, 2.0, SIZE, 25.0, ("night",)),
        ClipSpec("creep", 4, 2.0, SIZE, 25.0, ("rain",)),
    ],
    ids=["night", "rain"],
)
def test_a_creep_reads_moving_as_early_as_with_the_fixed_allowance(spec):
    """The noise let into trajectories raises their spread, never hides the creep's mean."""
    cfg = load_profile("default")
    after = _run(spec, cfg)
    before = _run(spec, _fixed(cfg))
    assert _first_moving(after) <= _first_moving(before)
    moving = [(r, label) for r, label in after[WINDOW - 1 :] if label.speed_kmh >= 0.3]
    assert moving
    assert not any(r.state.standing for r, _ in moving)


def _spread_decides(cfg: DetectorConfig) -> DetectorConfig:
    """``cfg`` with the spread deciding vibration even while the tracker is noise-limited."""
    return dataclasses.replace(cfg, decision=dataclasses.replace(cfg.decision, noise_spread=False))


def test_a_still_camera_at_night_reads_static_and_an_idling_one_vibration():
    """At night the tracker's own error spreads a still camera's trajectories 0.35-0.5 px,
    over the 0.30 px spread threshold; the global motion's shake, a median over the
    points, is not spread by it and tells the two apart."""
    cfg = load_profile("default")
    still = ClipSpec("static", 3, 2.0, SIZE, 25.0, ("night",))
    idling = ClipSpec("idle", 3, 2.0, SIZE, 25.0, ("night",))
    static = _run(still, cfg)[WINDOW - 1 :]
    assert {r.state for r, _ in static} == {MotionState.STATIC}
    assert any("the tracker's noise" in explain(r) for r, _ in static)
    assert {r.state for r, _ in _run(idling, cfg)[WINDOW - 1 :]} == {MotionState.VIBRATION}
    assert {r.state for r, _ in _run(NIGHT_SHAKE, cfg)[WINDOW - 1 :]} == {MotionState.VIBRATION}
    # The spread alone calls the still camera vibration.
    spread = _run(still, _spread_decides(cfg))[WINDOW - 1 :]
    assert {r.state for r, _ in spread} == {MotionState.VIBRATION}
