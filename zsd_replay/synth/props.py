"""What stands and moves around the truck, each a set of textured quads in the world.

Kerbs, bollards, poles, walls, parked vehicles and vegetation stand; traffic, cyclists and
groups of pedestrians move.

Every layout is drawn from its own seeded stream, so switching one confounder on does not
move the others. Movers move in the world (metres per second along the road or across it),
so their image motion is right under any camera motion. A mover is placed so that it passes
the camera's view at a seeded moment of the clip.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

import cv2
import numpy as np
import numpy.typing as npt

from zsd_replay.synth.confounders import Confounder
from zsd_replay.synth.mounts import Mount, MountSpec
from zsd_replay.synth.world import CameraPose, Quad, TexturePyramid, box_quads, pyramid

__all__ = ["PERIOD_M", "WORLD_CONFOUNDERS", "Mover", "Prop", "Scenery", "build_scenery"]

FloatImage = npt.NDArray[np.float32]
Vec = npt.NDArray[np.float64]

PERIOD_M = 160.0
"""The roadside repeats along the road with this period (beyond the haze both ways)."""
KMH = 1.0 / 3.6
WORLD_CONFOUNDERS = frozenset(
    {Confounder.DEPTH, Confounder.TRAFFIC, Confounder.CYCLISTS, Confounder.CROWD}
)
"""Confounders drawn as objects in the world by :class:`Scenery`."""
_RES = 0.01  # metres per texel of the props' textures (at most; long ones are coarser)


# -- textures --------------------------------------------------------------------------------


def _noise(rng: np.random.Generator, shape: tuple[int, int], sigma: float) -> FloatImage:
    """Unit-variance white noise blurred by ``sigma`` texels."""
    if sigma > 4.0:
        # Smooth noise is drawn coarse and enlarged: the same look at a hundredth of the work.
        k = sigma / 2.0
        small = (max(2, round(shape[0] / k)), max(2, round(shape[1] / k)))
        coarse = _noise(rng, small, 2.0)
        white = np.asarray(
            cv2.resize(coarse, (shape[1], shape[0]), interpolation=cv2.INTER_CUBIC), np.float32
        )
    else:
        white = rng.standard_normal(shape).astype(np.float32)
    if 0.3 < sigma <= 4.0:
        white = np.asarray(cv2.GaussianBlur(white, (0, 0), sigma), np.float32)
    std = float(white.std())
    out: FloatImage = white / (std if std > 0 else 1.0)
    return out


def _texels(length_m: float, res: float = _RES, cap: int = 1600) -> tuple[int, float]:
    n = max(4, round(length_m / res))
    if n > cap:
        return cap, length_m / cap
    return n, res


def brick(rng: np.random.Generator, length_m: float, height_m: float) -> TexturePyramid:
    """A brick wall: bricks of varied tone in mortar, with grime, sometimes windows."""
    cols, res = _texels(length_m, 0.02)
    rows = max(4, round(height_m / res))
    yy, xx = np.mgrid[0:rows, 0:cols].astype(np.float32)
    bh, bw = 0.075 / res, 0.24 / res
    course = np.floor(yy / bh)
    shifted = xx + (course % 2) * (bw / 2)
    col = np.floor(shifted / bw)
    tones = rng.uniform(70.0, 150.0, (int(course.max()) + 2, int(col.max()) + 2))
    tex = tones[course.astype(np.int64), col.astype(np.int64)].astype(np.float32)
    mortar = (np.mod(yy, bh) < max(1.0, 0.012 / res)) | (
        np.mod(shifted, bw) < max(1.0, 0.012 / res)
    )
    tex = np.where(mortar, 175.0, tex).astype(np.float32)
    tex += 8.0 * _noise(rng, (rows, cols), 1.0) + 14.0 * _noise(rng, (rows, cols), 25.0)
    if height_m > 2.5:
        for _ in range(int(rng.integers(0, 3 + int(length_m // 3)))):
            wx, wy = rng.uniform(0.0, length_m - 1.2), rng.uniform(0.6, max(0.7, height_m - 2.0))
            x0, y0 = int(wx / res), int(wy / res)
            cv2.rectangle(tex, (x0, y0), (x0 + int(1.0 / res), y0 + int(1.3 / res)), 40.0, -1)
            cv2.rectangle(tex, (x0, y0), (x0 + int(1.0 / res), y0 + int(1.3 / res)), 200.0, 2)
    return pyramid(np.clip(tex, 0.0, 255.0))


def concrete(rng: np.random.Generator, w_m: float, h_m: float, tone: float) -> TexturePyramid:
    """Grey concrete or metal: fine grain, stains, joints every metre."""
    cols, res = _texels(w_m)
    rows = max(4, round(h_m / res))
    tex = tone + 6.0 * _noise(rng, (rows, cols), 1.0) + 10.0 * _noise(rng, (rows, cols), 15.0)
    for x in range(0, cols, max(2, int(1.0 / res))):
        tex[:, x : x + 2] -= 35.0
    return pyramid(np.clip(tex, 0.0, 255.0).astype(np.float32))


def pole(rng: np.random.Generator, h_m: float) -> TexturePyramid:
    """A painted or galvanised pole: grain, bands, a sticker or two."""
    rows = max(8, round(h_m / 0.02))
    cols = 16
    tone = float(rng.uniform(80.0, 170.0))
    tex = tone + 8.0 * _noise(rng, (rows, cols), 1.0) + 12.0 * _noise(rng, (rows, cols), 8.0)
    for _ in range(int(rng.integers(2, 6))):
        y = int(rng.integers(0, rows - 4))
        tex[y : y + int(rng.integers(2, 10))] = float(rng.choice([30.0, 230.0]))
    return pyramid(np.clip(tex, 0.0, 255.0).astype(np.float32))


def paint(rng: np.random.Generator, w_m: float, h_m: float, tone: float) -> TexturePyramid:
    """A vehicle's roof or bonnet: paint with a little dirt."""
    cols, res = _texels(w_m, 0.02)
    rows = max(4, round(h_m / res))
    tex = tone + 4.0 * _noise(rng, (rows, cols), 1.5) + 6.0 * _noise(rng, (rows, cols), 12.0)
    return pyramid(np.clip(tex, 0.0, 255.0).astype(np.float32))


def vehicle_side(
    rng: np.random.Generator, length_m: float, height_m: float, tone: float, *, truck: bool
) -> TexturePyramid:
    """A vehicle's side: body, windows, wheels, doors; a truck's trailer has ribs and a logo."""
    cols, res = _texels(length_m, 0.015)
    rows = max(8, round(height_m / res))
    tex = tone + 4.0 * _noise(rng, (rows, cols), 1.5) + 5.0 * _noise(rng, (rows, cols), 20.0)
    r = int(0.45 / res) if truck else int(0.32 / res)
    if truck:
        cab = int(2.3 / res)
        tex[: int(0.45 * rows), cols - cab + int(0.3 / res) : cols - int(0.3 / res)] = 45.0
        for x in range(0, cols - cab, max(2, int(0.3 / res))):
            tex[int(0.05 * rows) : int(0.75 * rows), x : x + 2] -= 30.0
        (tw, _th), _ = cv2.getTextSize("LOGISTIK", cv2.FONT_HERSHEY_SIMPLEX, 1.0, 2)
        s = 0.5 * (cols - cab) / max(tw, 1)
        # putText draws on 8-bit images only: draw a mask, then paint through it.
        logo = np.zeros((rows, cols), np.uint8)
        org = (int(0.2 * cols), int(0.4 * rows))
        cv2.putText(logo, "LOGISTIK", org, cv2.FONT_HERSHEY_SIMPLEX, s, 255, max(2, int(3 * s)))
        tex = np.where(logo > 0, 230.0, tex).astype(np.float32)
        wheels = [int(1.2 / res), int(2.6 / res), cols - int(4.2 / res), cols - int(1.0 / res)]
    else:
        y1 = int(0.42 * rows)
        cv2.rectangle(tex, (int(0.18 * cols), int(0.05 * rows)), (int(0.82 * cols), y1), 50.0, -1)
        for fx in (0.18, 0.5, 0.82):
            cv2.line(
                tex, (int(fx * cols), int(0.05 * rows)), (int(fx * cols), rows - r), tone - 40.0, 2
            )
        cv2.line(tex, (0, int(0.6 * rows)), (cols - 1, int(0.6 * rows)), tone + 35, 2)
        wheels = [int(0.2 * cols), int(0.8 * cols)]
    for x in wheels:
        cv2.circle(tex, (x, rows - r), r, 20.0, -1)
        cv2.circle(tex, (x, rows - r), r // 2, 150.0, -1)
        cv2.circle(tex, (x, rows - r), r // 5, 60.0, -1)
    return pyramid(np.clip(tex, 0.0, 255.0).astype(np.float32))


def vehicle_end(
    rng: np.random.Generator, width_m: float, height_m: float, tone: float, *, front: bool
) -> TexturePyramid:
    """A vehicle's front (windscreen, grille, lights) or back (window, lights, plate)."""
    cols, res = _texels(width_m, 0.015)
    rows = max(8, round(height_m / res))
    tex = tone + 4.0 * _noise(rng, (rows, cols), 1.5)
    cv2.rectangle(
        tex, (int(0.08 * cols), int(0.06 * rows)), (int(0.92 * cols), int(0.42 * rows)), 45.0, -1
    )
    ly = int(0.62 * rows)
    light = 235.0 if front else 70.0
    for x0 in (0.04, 0.8):
        cv2.rectangle(
            tex, (int(x0 * cols), ly), (int((x0 + 0.16) * cols), ly + int(0.08 * rows)), light, -1
        )
    cv2.rectangle(
        tex, (int(0.38 * cols), int(0.78 * rows)), (int(0.62 * cols), int(0.86 * rows)), 225.0, -1
    )
    if front:
        for y in range(int(0.5 * rows), int(0.72 * rows), 4):
            cv2.line(tex, (int(0.3 * cols), y), (int(0.7 * cols), y), 30.0, 1)
    return pyramid(np.clip(tex, 0.0, 255.0).astype(np.float32))


def foliage(rng: np.random.Generator, w_m: float, h_m: float) -> TexturePyramid:
    """A bush or a tree's crown: leafy noise, ragged outline (alpha)."""
    cols, res = _texels(w_m, 0.02)
    rows = max(8, round(h_m / res))
    yy, xx = np.mgrid[0:rows, 0:cols].astype(np.float32)
    r2 = ((xx - cols / 2) / (cols / 2)) ** 2 + ((yy - rows / 2) / (rows / 2)) ** 2
    edge = 1.0 - r2 + 0.35 * _noise(rng, (rows, cols), 3.0)
    alpha = np.clip(edge * 4.0, 0.0, 1.0).astype(np.float32)
    tex = 70.0 + 22.0 * _noise(rng, (rows, cols), 0.8) + 18.0 * _noise(rng, (rows, cols), 4.0)
    tex -= 25.0 * (yy / rows)
    return pyramid(np.clip(tex, 0.0, 255.0).astype(np.float32), alpha)


def person(rng: np.random.Generator, height_m: float, phases: int = 4) -> list[TexturePyramid]:
    """A pedestrian seen front-on or side-on, in ``phases`` frames of a walking gait."""
    res = 0.01
    rows = round(height_m / res)
    cols = round(0.55 / res)
    shirt = float(rng.uniform(40.0, 220.0))
    trousers = float(rng.uniform(20.0, 120.0))
    grain = 1.0 + 0.08 * _noise(rng, (rows, cols), 1.0)
    frames = []
    for k in range(phases):
        swing = math.sin(2 * math.pi * k / phases)
        tex = np.zeros((rows, cols), np.float32)
        alpha = np.zeros((rows, cols), np.float32)
        cx = cols // 2
        hip = (cx, int(0.52 * rows))
        leg = int(0.47 * rows)
        thick = max(3, cols // 6)
        for sgn in (1.0, -1.0):
            a = 0.35 * swing * sgn
            foot = (int(cx + leg * math.sin(a)), min(rows - 1, int(hip[1] + leg * math.cos(a))))
            for img, val in ((tex, trousers), (alpha, 1.0)):
                cv2.line(img, hip, foot, val, thick)
        body = (max(3, int(0.3 * cols)), int(0.18 * rows))
        for img, val in ((tex, shirt), (alpha, 1.0)):
            cv2.ellipse(img, (cx, int(0.36 * rows)), body, 0, 0, 360, val, -1)
            cv2.circle(
                img,
                (cx, int(0.09 * rows)),
                max(3, int(0.065 * rows)),
                val if img is alpha else 150.0,
                -1,
            )
        frames.append(pyramid(tex * grain, alpha))
    return frames


def cyclist(rng: np.random.Generator, side_view: bool) -> TexturePyramid:
    """A cyclist seen from the side (1.8 m long) or end-on (0.6 m wide), 1.75 m tall."""
    rows = 175  # a texel a centimetre
    cols = 180 if side_view else 60
    tex = np.zeros((rows, cols), np.float32)
    alpha = np.zeros((rows, cols), np.float32)
    jacket = float(rng.uniform(40.0, 230.0))
    if side_view:
        for x in (35, 145):
            for img, val in ((tex, 25.0), (alpha, 1.0)):
                cv2.circle(img, (x, rows - 36), 34, val, 3)
        for img, val in ((tex, 60.0), (alpha, 1.0)):
            cv2.line(img, (35, rows - 36), (90, rows - 80), val, 3)
            cv2.line(img, (90, rows - 80), (145, rows - 36), val, 3)
            cv2.line(img, (90, rows - 80), (80, 60), val, 4)
        for img, val in ((tex, jacket), (alpha, 1.0)):
            cv2.ellipse(img, (85, 55), (18, 32), -20, 0, 360, val, -1)
            cv2.circle(img, (95, 18), 13, val if img is alpha else 140.0, -1)
    else:
        for img, val in ((tex, 25.0), (alpha, 1.0)):
            cv2.line(img, (30, rows - 70), (30, rows - 1), val, 6)
        for img, val in ((tex, jacket), (alpha, 1.0)):
            cv2.ellipse(img, (30, 60), (20, 34), 0, 0, 360, val, -1)
            cv2.circle(img, (30, 18), 13, val if img is alpha else 140.0, -1)
    tex *= 1.0 + 0.08 * _noise(rng, (rows, cols), 1.0)
    return pyramid(tex, alpha)


# -- objects ---------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True, eq=False)
class Prop:
    """A static object: its quads around its anchor ``x_m`` along the road (wraps by PERIOD_M)."""

    x_m: float
    quads: tuple[Quad, ...]
    radius_m: float


@dataclass(frozen=True, slots=True, eq=False)
class Mover:
    """An object moving in the world at constant velocity; gait frames for walkers.

    At time ``t`` its quads (``frames[k]``, ``k`` from the gait) are shifted by
    ``start + velocity * t``.
    """

    kind: Confounder
    start: Vec
    velocity: Vec
    frames: tuple[tuple[Quad, ...], ...]
    radius_m: float
    gait_hz: float = 0.0
    phase: float = 0.0

    def position(self, t_s: float) -> Vec:
        """The mover's anchor at ``t_s``."""
        p: Vec = self.start + self.velocity * t_s
        return p

    def quads_at(self, t_s: float) -> tuple[Quad, ...]:
        """Its quads in the world at ``t_s``."""
        k = 0
        if len(self.frames) > 1:
            k = int((self.gait_hz * t_s + self.phase) * len(self.frames)) % len(self.frames)
        at = self.position(t_s)
        return tuple(q.moved(at) for q in self.frames[k])


def _facing_quad(
    heading: tuple[float, float], width_m: float, height_m: float, tex: TexturePyramid
) -> Quad:
    """An upright two-sided sprite centred on its anchor, facing a camera's heading."""
    dx, dy = heading
    right = np.array([dy, -dx, 0.0])  # heading x up
    origin = -0.5 * width_m * right + np.array([0.0, 0.0, height_m])
    return Quad(origin, width_m * right, np.array([0.0, 0.0, -height_m]), tex, 0.95, True)


@dataclass(slots=True)
class Scenery:
    """Props and movers of a clip, and the code that puts them in a frame."""

    props: list[Prop] = field(default_factory=list)
    movers: list[Mover] = field(default_factory=list)
    _shifted: dict[tuple[int, int], tuple[Quad, ...]] = field(default_factory=dict)

    def quads(self, t_s: float, camera_x_m: float, *, reach_m: float = 85.0) -> list[Quad]:
        """Every quad near enough to matter at ``t_s`` with the camera at ``camera_x_m``."""
        out: list[Quad] = []
        for i, prop in enumerate(self.props):
            k = round((camera_x_m - prop.x_m) / PERIOD_M)
            x = prop.x_m + PERIOD_M * k
            if abs(x - camera_x_m) > reach_m + prop.radius_m:
                continue
            if k == 0:
                out.extend(prop.quads)
                continue
            moved = self._shifted.get((i, k))
            if moved is None:
                shift = np.array([PERIOD_M * k, 0.0, 0.0])
                moved = self._shifted[(i, k)] = tuple(q.moved(shift) for q in prop.quads)
            out.extend(moved)
        for mover in self.movers:
            p = mover.position(t_s)
            if abs(p[0] - camera_x_m) > reach_m + mover.radius_m:
                continue
            out.extend(mover.quads_at(t_s))
        return out

    def active(self, t_s: float, pose: CameraPose, size: tuple[int, int]) -> set[Confounder]:
        """The world confounders with something in view at ``t_s``."""
        found: set[Confounder] = set()
        if self.props:
            found.add(Confounder.DEPTH)
        for mover in self.movers:
            if mover.kind in found:
                continue
            if _in_view(mover.quads_at(t_s), pose, size):
                found.add(mover.kind)
        return found


def _in_view(quads: Iterable[Quad], pose: CameraPose, size: tuple[int, int]) -> bool:
    w, h = size
    for q in quads:
        corners = np.array([q.origin, q.origin + q.u, q.origin + q.u + q.v, q.origin + q.v])
        z = pose.depth(corners)
        if np.all(z < 0.1):
            continue
        pts = pose.project(corners[z >= 0.1])
        if len(pts) < len(corners):
            return True  # straddles the camera: it covers the view's edge at least
        x_in = pts[:, 0].max() >= 0 and pts[:, 0].min() < w
        if x_in and pts[:, 1].max() >= 0 and pts[:, 1].min() < h:
            return True
    return False


# -- layouts ---------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class _Side:
    """Where things stand across the road on one side (Y, left +)."""

    sign: float
    kerb: float
    bollard: float
    pole: float
    parked: float
    tree: float
    wall: float


# The blind-spot camera sees the ground from 0.8 to 5 m out: a kerbside yard. The horizon
# mounts see the street: a lane of traffic beside the truck, a kerb, a pavement, buildings.
_NEAR = (_Side(1.0, 4.2, 4.6, 4.9, 6.0, 5.3, 7.5),)
_FAR = (
    _Side(1.0, 5.3, 5.6, 5.8, 6.8, 8.3, 10.5),
    _Side(-1.0, 5.3, 5.6, 5.8, 6.8, 8.3, 10.5),
)


def _static_props(rng: np.random.Generator, mount: MountSpec) -> list[Prop]:
    sides = _NEAR if mount.mount is Mount.BLIND_SPOT else _FAR
    props: list[Prop] = []
    for side in sides:
        s = side.sign

        def y(v: float, sign: float = s) -> float:
            return sign * v

        # Kerb stones, 14 cm high, 25 cm deep, in 8 m runs (joints every metre).
        kerb_tex = concrete(rng, 8.0, 0.4, float(rng.uniform(130.0, 170.0)))
        faces = {"+y": kerb_tex, "-y": kerb_tex, "top": kerb_tex}
        for x in np.arange(0.0, PERIOD_M, 8.0):
            quads = box_quads((x + 4.0, y(side.kerb + 0.125)), (8.0, 0.25, 0.14), faces)
            props.append(Prop(x + 4.0, tuple(quads), 4.1))
        x = float(rng.uniform(0.0, 4.0))
        while x < PERIOD_M:  # bollards
            tex = pole(rng, 1.0)
            f = {k: tex for k in ("+y", "-y", "+x", "-x", "top")}
            props.append(
                Prop(x, tuple(box_quads((x, y(side.bollard)), (0.14, 0.14, 0.95), f)), 0.2)
            )
            x += float(rng.uniform(4.0, 12.0))
        x = float(rng.uniform(0.0, 10.0))
        while x < PERIOD_M:  # lamp posts and sign poles
            height = float(rng.uniform(3.5, 8.0))
            tex = pole(rng, height)
            f = {k: tex for k in ("+y", "-y", "+x", "-x", "top")}
            quads = box_quads((x, y(side.pole)), (0.16, 0.16, height), f)
            if rng.uniform() < 0.5:  # a sign board on it
                sign_tex = concrete(rng, 0.7, 0.7, float(rng.choice([60.0, 200.0])))
                quads.append(
                    Quad(
                        np.array([x - 0.35, y(side.pole) - 0.1 * s, 2.6]),
                        np.array([0.7, 0.0, 0.0]),
                        np.array([0.0, 0.0, -0.7]),
                        sign_tex,
                        1.0,
                        True,
                    )
                )
            props.append(Prop(x, tuple(quads), 0.5))
            x += float(rng.uniform(9.0, 25.0))
        x = float(rng.uniform(0.0, 8.0))
        while x < PERIOD_M:  # parked vehicles, with gaps
            if rng.uniform() < 0.6:
                big = rng.uniform() < 0.25
                size = (9.0, 2.5, 3.4) if big else (4.4, 1.8, 1.45)
                tone = float(rng.uniform(40.0, 210.0))
                side_tex = vehicle_side(rng, size[0], size[2], tone, truck=big)
                end_f = vehicle_end(rng, size[1], size[2], tone, front=True)
                end_b = vehicle_end(rng, size[1], size[2], tone, front=False)
                roof = paint(rng, size[0], size[1], tone)
                faces = {"+y": side_tex, "-y": side_tex, "+x": end_f, "-x": end_b, "top": roof}
                quads = box_quads((x + size[0] / 2, y(side.parked)), size, faces)
                props.append(Prop(x + size[0] / 2, tuple(quads), size[0] / 2 + 0.5))
                x += size[0] + float(rng.uniform(0.8, 3.0))
            else:
                x += float(rng.uniform(3.0, 9.0))
        x = float(rng.uniform(0.0, 6.0))
        while x < PERIOD_M:  # bushes and trees: crossed sprites, a trunk for a tree
            tree = rng.uniform() < 0.5 and mount.mount is not Mount.BLIND_SPOT
            w = float(rng.uniform(1.0, 2.2) * (2.0 if tree else 1.0))
            hgt = float(rng.uniform(0.8, 1.5) * (2.5 if tree else 1.0))
            base = 2.0 if tree else 0.0
            crown = foliage(rng, w, hgt)
            yc = y(side.tree)
            quads = [
                Quad(np.array([x - w / 2, yc, base + hgt]), np.array([w, 0, 0.0]),
                     np.array([0, 0, -hgt]), crown, 1.0, True),
                Quad(np.array([x, yc - w / 2, base + hgt]), np.array([0, w, 0.0]),
                     np.array([0, 0, -hgt]), crown, 0.9, True),
            ]  # fmt: skip
            if tree:
                bark = pole(rng, base + 0.3)
                f = {k: bark for k in ("+y", "-y", "+x", "-x")}
                quads += box_quads((x, yc), (0.25, 0.25, base + 0.3), f)
            props.append(Prop(x, tuple(quads), w))
            x += float(rng.uniform(4.0, 14.0))
        if mount.mount is not Mount.BLIND_SPOT:
            x = 0.0
            while x < PERIOD_M:  # building fronts in 5 m pieces, with gaps
                height = float(rng.uniform(3.0, 14.0))
                length = 5.0 * int(rng.integers(1, 4))
                if rng.uniform() < 0.8:
                    depth = 1.0
                    # One facade per building, repeating every 5 m as real ones do.
                    tex = brick(rng, 5.0, height)
                    ends = concrete(rng, depth, height, 120.0)
                    for k in range(int(length // 5)):
                        faces = {"+y": tex, "-y": tex, "+x": ends, "-x": ends}
                        xc = x + 5.0 * k + 2.5
                        quads = box_quads(
                            (xc, y(side.wall + depth / 2)), (5.0, depth, height), faces
                        )
                        props.append(Prop(xc, tuple(quads), 3.0))
                x += length + float(rng.uniform(0.0, 6.0))
    return props


def _view_x(mount: MountSpec, camera_x: float) -> float:
    """Where along the road a mover is best seen by the camera."""
    hx, _hy = mount.heading
    return camera_x + 12.0 * hx


def _place(
    rng: np.random.Generator,
    seconds: float,
    camera_x_at: Callable[[float], float],
    mount: MountSpec,
    speed_mps: float,
) -> tuple[float, float]:
    """A start X and a signed speed so that the mover is in view at a seeded moment."""
    direction = float(rng.choice([-1.0, 1.0]))
    t_c = float(rng.uniform(0.1, 0.9)) * seconds
    v = direction * speed_mps
    return _view_x(mount, camera_x_at(t_c)) - v * t_c, v


def _traffic(
    rng: np.random.Generator,
    mount: MountSpec,
    seconds: float,
    camera_x_at: Callable[[float], float],
) -> list[Mover]:
    movers = []
    lanes = [3.5] if mount.mount in (Mount.BLIND_SPOT, Mount.SIDE) else [3.5, -3.5]
    for _ in range(int(rng.integers(2, 5))):
        kind = rng.choice(["car", "car", "van", "truck", "bus"])
        size = {
            "car": (4.4, 1.8, 1.45),
            "van": (5.4, 2.0, 2.3),
            "truck": (12.0, 2.5, 3.8),
            "bus": (12.0, 2.55, 3.2),
        }[str(kind)]
        tone = float(rng.uniform(30.0, 230.0))
        heavy = kind in ("truck", "bus")
        side_tex = vehicle_side(rng, size[0], size[2], tone, truck=heavy)
        faces = {
            "+y": side_tex,
            "-y": side_tex,
            "+x": vehicle_end(rng, size[1], size[2], tone, front=True),
            "-x": vehicle_end(rng, size[1], size[2], tone, front=False),
            "top": paint(rng, size[0], size[1], tone),
        }
        x0, v = _place(rng, seconds, camera_x_at, mount, float(rng.uniform(5.0, 60.0)) * KMH)
        lane = float(rng.choice(lanes))
        if v < 0.0:  # it drives the other way: its front faces -X
            faces["+x"], faces["-x"] = faces["-x"], faces["+x"]
        quads = tuple(box_quads((0.0, 0.0), size, faces))
        movers.append(
            Mover(
                Confounder.TRAFFIC,
                np.array([x0, lane, 0.0]),
                np.array([v, 0.0, 0.0]),
                (quads,),
                size[0] / 2 + 1.0,
            )
        )
    return movers


def _cyclists(
    rng: np.random.Generator,
    mount: MountSpec,
    seconds: float,
    camera_x_at: Callable[[float], float],
) -> list[Mover]:
    side_view = abs(mount.heading[1]) > 0.5
    movers = []
    for _ in range(int(rng.integers(1, 3))):
        tex = cyclist(rng, side_view)
        width = 1.8 if side_view else 0.6
        x0, v = _place(rng, seconds, camera_x_at, mount, float(rng.uniform(10.0, 25.0)) * KMH)
        quad = _facing_quad(mount.heading, width, 1.75, tex)
        y = float(rng.uniform(2.3, 2.8))
        movers.append(
            Mover(
                Confounder.CYCLISTS,
                np.array([x0, y, 0.0]),
                np.array([v, 0.0, 0.0]),
                ((quad,),),
                1.5,
            )
        )
    return movers


def _crowd(
    rng: np.random.Generator,
    mount: MountSpec,
    seconds: float,
    camera_x_at: Callable[[float], float],
) -> list[Mover]:
    movers = []
    near = mount.mount is Mount.BLIND_SPOT
    for _ in range(int(rng.integers(1, 3))):
        speed = float(rng.uniform(3.0, 6.0)) * KMH
        x0, v = _place(rng, seconds, camera_x_at, mount, speed)
        lane = float(rng.uniform(2.0, 3.8) if near else rng.uniform(6.0, 8.0))
        velocity = np.array([v, 0.0, 0.0])
        if not near and mount.mount is not Mount.SIDE and rng.uniform() < 0.4:
            # A group crossing the road in front of (or behind) the truck.
            velocity = np.array([0.0, -np.sign(lane) * speed, 0.0])
            x0 = _view_x(mount, camera_x_at(0.5 * seconds))
        for _k in range(int(rng.integers(3, 7))):
            frames = person(rng, float(rng.uniform(1.55, 1.9)))
            offset = np.array([rng.uniform(-1.5, 1.5), rng.uniform(-0.6, 0.6), 0.0])
            sprites = tuple(
                (_facing_quad(mount.heading, 0.55, q.levels[0].shape[0] / 100.0, q),)
                for q in frames
            )
            movers.append(
                Mover(
                    Confounder.CROWD,
                    np.array([x0, lane, 0.0]) + offset,
                    velocity,
                    sprites,
                    1.0,
                    gait_hz=float(rng.uniform(1.6, 2.1)),
                    phase=float(rng.uniform(0.0, 1.0)),
                )
            )
    return movers


def build_scenery(
    mount: MountSpec,
    enabled: Iterable[Confounder],
    *,
    seed: int,
    seconds: float,
    camera_x_at: Callable[[float], float],
) -> Scenery:
    """The props and movers of the enabled world confounders, for ``mount``.

    ``camera_x_at(t)`` is the camera's X at time ``t`` (the truck's travel), so that each
    mover is placed to pass the view during the clip.
    """
    on = set(enabled)
    scenery = Scenery()
    streams = {
        c: np.random.default_rng([seed, 30 + i]) for i, c in enumerate(sorted(WORLD_CONFOUNDERS))
    }
    if Confounder.DEPTH in on:
        scenery.props = _static_props(streams[Confounder.DEPTH], mount)
    if Confounder.TRAFFIC in on:
        scenery.movers += _traffic(streams[Confounder.TRAFFIC], mount, seconds, camera_x_at)
    if Confounder.CYCLISTS in on:
        scenery.movers += _cyclists(streams[Confounder.CYCLISTS], mount, seconds, camera_x_at)
    if Confounder.CROWD in on:
        scenery.movers += _crowd(streams[Confounder.CROWD], mount, seconds, camera_x_at)
    return scenery
