from __future__ import annotations

import cv2
import numpy as np
import numpy.typing as npt
import pytest

from zsd_replay.errors import ConfigError
from zsd_replay.synth import CameraSpec, GroundScene, generate
from zsd_replay.synth.scene import CameraOffset

SIZE = (320, 256)


def gray(img: npt.NDArray[np.uint8]) -> npt.NDArray[np.float32]:
    return cv2.cvtColor(img, cv2.COLOR_BGR2GRAY).astype(np.float32)


def shift(a: npt.NDArray[np.float32], b: npt.NDArray[np.float32]) -> tuple[float, float]:
    window = cv2.createHanningWindow((a.shape[1], a.shape[0]), cv2.CV_32F)
    (dx, dy), _ = cv2.phaseCorrelate(a, b, window)
    return float(dx), float(dy)


def test_frames_are_bgr_uint8_of_the_asked_size() -> None:
    rec = generate("idle", seed=0, seconds=0.4, size=SIZE)
    frames = list(rec.frames())
    assert len(frames) == 10
    index, t_ns, image, label = frames[3]
    assert (index, t_ns, label.frame_index) == (3, 120_000_000, 3)
    assert image.shape == (256, 320, 3) and image.dtype == np.uint8


def test_same_seed_gives_identical_bytes_and_another_seed_differs() -> None:
    a = [f.image.tobytes() for f in generate("slow", seed=4, seconds=0.4, size=SIZE).frames()]
    b = [f.image.tobytes() for f in generate("slow", seed=4, seconds=0.4, size=SIZE).frames()]
    c = [f.image.tobytes() for f in generate("slow", seed=5, seconds=0.4, size=SIZE).frames()]
    assert a == b
    assert all(x != y for x, y in zip(a, c, strict=True))


def test_frames_render_in_any_order_identically() -> None:
    rec = generate("mixed", seed=2, seconds=1.0, size=SIZE, confounders=["rain", "flicker"])
    forward = [rec.render(i).tobytes() for i in range(0, 25, 6)]
    backward = [rec.render(i).tobytes() for i in reversed(range(0, 25, 6))]
    assert forward == backward[::-1]


def test_frames_iterator_is_lazy_and_sliceable() -> None:
    rec = generate("static", seed=0, seconds=2.0, size=SIZE)
    it = rec.frames(start=10, stop=13)
    assert [f.frame_index for f in it] == [10, 11, 12]


def test_static_scene_shows_no_motion() -> None:
    rec = generate("static", seed=1, seconds=0.6, size=SIZE)
    imgs = [gray(f.image) for f in rec.frames()]
    shifts = [shift(imgs[0], im) for im in imgs[1:]]
    assert max(np.hypot(dx, dy) for dx, dy in shifts) < 0.05
    # Sensor noise is there: the frames are not bit-identical.
    assert not np.array_equal(imgs[0], imgs[1])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_idle_shake_moves_the_image_by_sub_pixel_amounts(seed: int) -> None:
    idle = generate("idle", seed=seed, seconds=1.6, size=SIZE)
    # Same seed, same road, engine off: the camera's rest pose.
    rest = gray(generate("static", seed=seed, seconds=0.2, size=SIZE).render(0))
    amps = [np.hypot(*shift(rest, gray(f.image))) for f in idle.frames()]
    assert 0.2 <= max(amps) <= 1.5
    # The shake is not a constant offset: frame to frame motion is visible too.
    assert np.std(amps) > 0.03
    # The label's shake estimate agrees with what is measured, roughly.
    labelled = max(lab.shake_px for lab in idle.labels)
    assert abs(labelled - max(amps)) < 0.5


def test_shake_spans_roll_so_motion_differs_across_the_image() -> None:
    scene = GroundScene(SIZE, seed=0)
    off = CameraOffset(roll_rad=0.004)
    left = scene.image_shift_px(off, (40.0, 128.0))
    right = scene.image_shift_px(off, (280.0, 128.0))
    assert left[1] * right[1] < 0  # opposite vertical motion on the two sides


def test_forward_motion_moves_near_rows_more_than_far_rows() -> None:
    rec = generate("slow", seed=0, seconds=0.4, size=SIZE)
    a, b = gray(rec.render(4)), gray(rec.render(5))
    far = shift(a[20:84], b[20:84])
    near = shift(a[170:234], b[170:234])
    # The ground moves left (the truck drives toward image right) ...
    assert far[0] < -0.5 and near[0] < -0.5
    # ... and, by perspective, much faster near the truck than far away.
    assert abs(near[0]) > 1.8 * abs(far[0])
    scene = rec.scene
    step = float(rec.profile.position_m_at(0.2) - rec.profile.position_m_at(0.16))
    expected_near = scene.ground_displacement_px((160.0, 202.0), step)
    assert abs(abs(near[0]) - expected_near) < 0.25 * expected_near


def lk_flow(
    a: npt.NDArray[np.uint8], b: npt.NDArray[np.uint8], rows: slice
) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]:
    """Lucas-Kanade flow of corners in ``rows``: points and their displacement."""
    pts = cv2.goodFeaturesToTrack(a[rows], 200, 0.01, 5)
    pts[:, 0, 1] += rows.start
    criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 50, 1e-4)
    nxt, st, _ = cv2.calcOpticalFlowPyrLK(
        a, b, pts, None, winSize=(21, 21), maxLevel=0, criteria=criteria
    )
    ok = st[:, 0] == 1
    return pts[ok, 0], (nxt - pts)[ok, 0]


@pytest.mark.parametrize("travel_m", [0.0005, 0.001, 0.003])
def test_warp_is_sub_pixel_faithful(travel_m: float) -> None:
    # Phase correlation underestimates shifts well below a pixel; Lucas-Kanade does not.
    scene = GroundScene(SIZE, seed=0)
    base = np.clip(scene.render(0.0) + 0.5, 0, 255).astype(np.uint8)
    moved = np.clip(scene.render(travel_m) + 0.5, 0, 255).astype(np.uint8)
    pts, flow = lk_flow(base, moved, slice(60, 200))
    expected = np.median(
        [scene.ground_displacement_px((float(x), float(y)), travel_m) for x, y in pts]
    )
    measured = float(np.median(-flow[:, 0]))
    assert 0.04 < expected < 0.5
    assert abs(measured - expected) < 0.02 + 0.1 * expected
    assert abs(float(np.median(flow[:, 1]))) < 0.02


def test_static_frames_have_no_sub_pixel_drift() -> None:
    rec = generate("static", seed=3, seconds=0.4, size=SIZE)
    first, last = rec.render(0), rec.render(9)
    _, flow = lk_flow(gray(first).astype(np.uint8), gray(last).astype(np.uint8), slice(40, 220))
    assert float(np.hypot(*np.median(flow, axis=0))) < 0.05


def test_render_is_linear_in_position_not_a_flat_shift() -> None:
    scene = GroundScene(SIZE, seed=0)
    h = scene.ground_to_image(0.0)
    # A flat image shift would be an affine map; the ground homography has perspective terms.
    assert abs(h[2, 1] / h[2, 2]) > 1e-3


def test_camera_that_sees_the_sky_is_rejected() -> None:
    with pytest.raises(ConfigError, match="pitch_deg"):
        GroundScene(SIZE, camera=CameraSpec(pitch_deg=25.0, hfov_deg=90.0))
