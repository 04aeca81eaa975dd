"""The simulator's depth, movers and mounts: exact geometry, exact labels, the default kept."""

from __future__ import annotations

import hashlib

import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from zsd_replay.cli import main
from zsd_replay.detector.result import MotionState
from zsd_replay.errors import ConfigError
from zsd_replay.synth import ClipSpec, Confounder, generate_clip
from zsd_replay.synth.clip import HELD_OUT_SEEDS, select_seeds, world_set
from zsd_replay.synth.confounders import parse_confounders
from zsd_replay.synth.mounts import MOUNTS, Mount
from zsd_replay.synth.props import Mover, Prop, Scenery, pole, vehicle_side
from zsd_replay.synth.scene import ZERO_OFFSET, CameraOffset
from zsd_replay.synth.world import MountScene, Quad, box_quads, draw_quads

SIZE = (320, 240)


def _digest(spec: ClipSpec) -> str:
    h = hashlib.sha256()
    for frame in generate_clip(spec).frames():
        h.update(frame.image.tobytes())
    return h.hexdigest()


@pytest.mark.parametrize(
    ("spec", "digest"),
    [
        (
            ClipSpec("creep", seed=3, seconds=0.4, size=(160, 128)),
            "4165d25db795e38d7182ee4923ba11acdf98c29bab19435fb6fa24849bbbbb0a",
        ),
        (
            ClipSpec(
                "idle",
                seed=1,
                seconds=0.4,
                size=(160, 128),
                confounders=parse_confounders(("vehicles", "pedestrians", "rain", "osd", "jpeg")),
            ),
            "4ac90e759ef8b16111f8dd5ff5c4957aca9296b14c738cfba29d0ae38bc5d600",
        ),
    ],
)
def test_default_mount_renders_byte_identical_to_main(spec: ClipSpec, digest: str) -> None:
    """Digests taken on main (63a9969) before the mounts existed."""
    assert spec.mount is Mount.BLIND_SPOT
    assert _digest(spec) == digest


def test_bad_mount_is_a_config_error_and_one_cli_line(tmp_path: object) -> None:
    with pytest.raises(ConfigError, match="mount 'roof' is unknown"):
        ClipSpec("idle", mount="roof")  # type: ignore[arg-type]
    out = CliRunner().invoke(main, ["synth", "idle", "-o", "x.mcap", "--mount", "roof"])
    assert out.exit_code == 2  # a bad option value, pointing at --help
    lines = [line for line in out.output.splitlines() if line.strip()]
    assert len(lines) == 1 and "'roof' is not one of 'blind_spot', 'side'" in lines[0]
    assert "Traceback" not in out.output


def _column_centroid(diff: np.ndarray, row: int) -> float:
    band = np.abs(diff[row - 2 : row + 3]).sum(axis=0)
    xs = np.arange(band.size)
    return float((band * xs).sum() / band.sum())


@pytest.mark.parametrize("distance_m", [8.0, 16.0])
def test_a_pole_at_depth_d_moves_f_v_dt_over_d(distance_m: float) -> None:
    """Side camera, truck moving 0.4 m: the pole's image moves f * 0.4 / depth pixels."""
    mount = MOUNTS[Mount.SIDE]
    scene = MountScene(SIZE, mount, seed=0)
    rng = np.random.default_rng(0)
    y = mount.y_m + distance_m
    tex = pole(rng, 9.0)
    quads = box_quads((0.0, y), (0.3, 0.3, 9.0), {"-y": tex})  # its face, no sides
    travel = 0.4
    at_eye = np.array([[0.0, y - 0.15, mount.height_m]])  # the pole's face at camera height
    shifts = []
    for position in (0.0, travel):
        pose = scene.pose(position)
        bare = scene.render(position)
        with_pole = bare.copy()
        draw_quads(with_pole, quads, pose)
        row = round(float(pose.project(at_eye)[0, 1]))
        shifts.append(_column_centroid(with_pole - bare, row))
    depth = float(scene.pose(0.0).depth(at_eye)[0])
    expected = scene.focal_px * travel / depth
    # The truck moves along +X, which is image right's direction: the pole moves left.
    assert shifts[0] - shifts[1] == pytest.approx(expected, abs=0.15)
    assert expected > 2.0


def test_a_passing_car_moves_at_its_speed_while_the_ground_stands_still() -> None:
    mount = MOUNTS[Mount.SIDE]
    scene = MountScene(SIZE, mount, seed=1)
    rng = np.random.default_rng(1)
    lane = 9.0
    side = vehicle_side(rng, 12.0, 3.8, 120.0, truck=True)
    quads = tuple(box_quads((0.0, 0.0), (12.0, 2.5, 3.8), {"-y": side, "+y": side}))
    v = 10.0  # m/s, 36 km/h
    car = Mover(
        Confounder.TRAFFIC, np.array([-1.0, lane, 0.0]), np.array([v, 0.0, 0.0]), (quads,), 7.0
    )
    world = Scenery(movers=[car])
    dt = 0.02
    frames = []
    pose = scene.pose(0.0)  # the truck stands
    for t in (0.0, dt):
        img = scene.render(0.0)
        draw_quads(img, world.quads(t, 0.0), pose)
        frames.append(img)
    ground_rows = slice(SIZE[1] - 30, SIZE[1])
    car_face = np.array([[0.0, lane - 1.25, 1.8]])
    cx, cy = (round(c) for c in pose.project(car_face)[0])
    assert cy < SIZE[1] - 40  # the patch below is on the car, the rows above on the ground
    np.testing.assert_array_equal(frames[0][ground_rows], frames[1][ground_rows])
    patch = (slice(cy - 32, cy + 32), slice(cx - 64, cx + 64))
    window = cv2.createHanningWindow((128, 64), cv2.CV_64F)
    (dx, dy), _ = cv2.phaseCorrelate(
        np.ascontiguousarray(frames[0][patch], np.float64),
        np.ascontiguousarray(frames[1][patch], np.float64),
        window,
    )
    depth = float(pose.depth(car_face)[0])
    assert dx == pytest.approx(scene.focal_px * v * dt / depth, abs=0.2)
    assert abs(dy) < 0.2


def test_labels_are_the_trucks_not_the_traffics() -> None:
    spec = ClipSpec(
        "static",
        seed=2,
        seconds=1.0,
        size=(96, 80),
        confounders=(Confounder.TRAFFIC,),
        mount=Mount.SIDE,
    )
    rec = generate_clip(spec)
    assert all(lab.state is MotionState.STATIC and lab.speed_kmh == 0.0 for lab in rec.labels)
    seen = [Confounder.TRAFFIC in lab.confounders for lab in rec.labels]
    assert any(seen)  # a vehicle passes during the clip, and the label says when
    moving = generate_clip(
        ClipSpec(
            "highway",
            seed=2,
            seconds=0.4,
            size=(96, 80),
            confounders=(Confounder.DEPTH,),
            mount=Mount.REAR,
        )
    )
    assert all(lab.state is MotionState.MOVING for lab in moving.labels)
    assert all(40.0 <= lab.speed_kmh <= 90.0 for lab in moving.labels)


def test_the_hood_and_visor_stay_fixed_in_the_image() -> None:
    spec = ClipSpec("fast", seed=0, seconds=0.4, size=(96, 80), mount=Mount.FORWARD)
    rec = generate_clip(spec)
    assert rec.parts is not None
    a, b = rec._scene_at(0.0, 1.0), rec._scene_at(0.2, 1.0)
    assert not np.array_equal(a, b)
    rec.parts.draw(a)
    rec.parts.draw(b)
    hood = rec.parts.alpha >= 1.0
    assert hood[-1].all() and hood[0].all()  # the bottom row is hood, the top row visor
    np.testing.assert_array_equal(a[hood], b[hood])


def test_world_set_covers_every_mount_and_held_out_seeds_are_apart() -> None:
    specs = world_set(seconds=1.0, size=(96, 80), seeds=(0,))
    assert {s.mount for s in specs} == set(Mount)
    assert len({s.name for s in specs}) == len(specs)
    assert select_seeds((0, 7), held_out=True) == (HELD_OUT_SEEDS.start, HELD_OUT_SEEDS.start + 7)
    with pytest.raises(ConfigError, match="held-out"):
        select_seeds((HELD_OUT_SEEDS.start,))


def test_world_props_wrap_along_the_road() -> None:
    tex = pole(np.random.default_rng(0), 2.0)
    quads = tuple(box_quads((5.0, 3.0), (0.2, 0.2, 2.0), {"-y": tex}))
    world = Scenery(props=[Prop(5.0, quads, 0.5)])
    near = world.quads(0.0, 0.0)
    far = world.quads(0.0, 160.0)
    assert len(near) == len(far) == 1
    assert far[0].origin[0] - near[0].origin[0] == pytest.approx(160.0)
    assert isinstance(far[0], Quad)


def test_a_rolling_shutter_reads_lower_rows_later() -> None:
    """At speed, a pole's lower rows are read later than its upper ones: they sit further
    back by f * v * (row time difference) / depth, with no motion blur to smear it."""
    spec = ClipSpec("highway", seed=0, seconds=0.2, size=SIZE, mount=Mount.SIDE, exposure_ms=0.0)
    rec = generate_clip(spec)
    assert rec.spec.readout_s > 0.0
    t = 0.1
    speed = float(rec.profile.speed_kmh_at(t)) / 3.6
    mount = MOUNTS[Mount.SIDE]
    x = float(rec.profile.position_m_at(t)) + mount.x_m
    y = mount.y_m + 12.0
    tex = pole(np.random.default_rng(3), 12.0)
    rec.world = Scenery(props=[Prop(x, tuple(box_quads((x, y), (0.3, 0.3, 12.0), {"-y": tex})), 1)])
    lit = rec._exposed(t, 0.0)
    rec.world = Scenery()
    bare = rec._exposed(t, 0.0)
    pose = rec._pose(float(rec.profile.position_m_at(t)), ZERO_OFFSET)
    rows, cols = [], []
    for height in (6.0, 0.8):
        point = np.array([[x, y - 0.15, height]])
        row = round(float(pose.project(point)[0, 1]))
        rows.append(row)
        cols.append(_column_centroid(lit - bare, row))
    bands = 6
    band_t = [((r * bands // SIZE[1]) + 0.5) / bands * rec.spec.readout_s for r in rows]
    assert band_t[1] > band_t[0]
    depth = float(pose.depth(np.array([[x, y - 0.15, mount.height_m]]))[0])
    expected = scene_focal(rec) * speed * (band_t[1] - band_t[0]) / depth
    # Read later, the truck has gone further along +X: the pole sits further left.
    assert cols[0] - cols[1] == pytest.approx(expected, abs=0.3)
    assert expected > 1.0


def scene_focal(rec: object) -> float:
    return float(rec.scene.focal_px)  # type: ignore[attr-defined]


def test_the_truth_does_not_depend_on_the_mount() -> None:
    def states(mount: Mount) -> list[MotionState]:
        spec = ClipSpec("stop_and_go", seed=4, seconds=2.0, size=(64, 48), mount=mount)
        return [lab.state for lab in generate_clip(spec).labels]

    assert states(Mount.BLIND_SPOT) == states(Mount.FORWARD) == states(Mount.REAR)


def test_sun_glare_moves_with_the_camera_turning_not_with_the_truck_driving() -> None:
    spec = ClipSpec(
        "fast",
        seed=1,
        seconds=0.4,
        size=(96, 80),
        confounders=(Confounder.GLARE,),
        mount=Mount.FORWARD,
    )
    rec = generate_clip(spec)
    assert rec.glare is not None
    scene = rec.scene
    assert isinstance(scene, MountScene)
    at_rest = rec.glare.sun_pixel(scene.pose(0.0))
    driven = rec.glare.sun_pixel(scene.pose(25.0))
    assert at_rest is not None and at_rest == pytest.approx(driven)
    shaken = rec.glare.sun_pixel(scene.pose(0.0, CameraOffset(yaw_rad=0.01)))
    assert shaken is not None
    # A turn of 0.01 rad moves a direction at infinity f * 0.01 px at the centre, more off it.
    assert scene.focal_px * 0.01 <= abs(shaken[0] - at_rest[0]) < 2 * scene.focal_px * 0.01
