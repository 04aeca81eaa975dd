"""Objects above the ground at their own depth, as textured planar quads, and the horizon.

Each quad is drawn by its own homography (texture plane to image), so its image motion is
exact for any camera motion: parallax comes from the geometry, not from a rule. Objects are
composited far to near (painter's order) over the ground. :class:`MountScene` renders the
ground, the haze and the sky for a camera that looks out near the horizon; the blind-spot
camera keeps :class:`~zsd_replay.synth.scene.GroundScene`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from zsd_replay.errors import ConfigError
from zsd_replay.synth.mounts import MountSpec
from zsd_replay.synth.scene import (
    ROI_FRACTIONS,
    ZERO_OFFSET,
    CameraOffset,
    _rotation_x,
    _rotation_y,
    _rotation_z,
    warp_ground,
)
from zsd_replay.synth.texture import RoadTexture, TextureStyle, road_texture

__all__ = [
    "NEAR_M",
    "CameraPose",
    "MountScene",
    "Quad",
    "TexturePyramid",
    "TruckParts",
    "box_quads",
    "draw_quads",
    "pyramid",
]

FloatImage = npt.NDArray[np.float32]
Mat = npt.NDArray[np.float64]
Vec = npt.NDArray[np.float64]

NEAR_M = 0.05
"""Quads are clipped to this distance in front of the camera."""
HAZE_START_M = 35.0
HAZE_END_M = 80.0
"""Haze blends the scene into the sky between these distances: what lies beyond is sky."""
GROUND_SCALE = 2.0
"""The horizon mounts read the road texture at twice its size: they see 10-100 x more
ground than the blind-spot camera, and the texture's finer grain would only alias there."""
_LEVELS = 5


@dataclass(frozen=True, slots=True)
class CameraPose:
    """Intrinsics ``K``, world-to-camera rotation ``R`` and camera centre ``C`` (metres)."""

    K: Mat
    R: Mat
    C: Vec

    def project(self, points: npt.ArrayLike) -> Mat:
        """Image pixels of world points ``(N, 3)`` (in front of the camera)."""
        p = np.atleast_2d(np.asarray(points, np.float64))
        cam = (p - self.C) @ self.R.T
        hom = cam @ self.K.T
        return np.asarray(hom[:, :2] / hom[:, 2:3])

    def depth(self, points: npt.ArrayLike) -> Vec:
        """Distance along the optical axis of world points ``(N, 3)``."""
        p = np.atleast_2d(np.asarray(points, np.float64))
        return np.asarray((p - self.C) @ self.R[2])


@dataclass(frozen=True, slots=True, eq=False)
class TexturePyramid:
    """A grey texture (0-255) and its alpha (None: opaque), with ``cv2.pyrDown`` levels."""

    levels: tuple[FloatImage, ...]
    alpha: tuple[FloatImage, ...] | None


def pyramid(texture: FloatImage, alpha: FloatImage | None = None) -> TexturePyramid:
    """Build the levels of ``texture`` (and ``alpha``) down to a few texels."""
    levels = [np.ascontiguousarray(texture, np.float32)]
    alphas = None if alpha is None else [np.ascontiguousarray(alpha, np.float32)]
    while len(levels) < _LEVELS and min(levels[-1].shape[:2]) >= 8:
        levels.append(np.asarray(cv2.pyrDown(levels[-1]), np.float32))
        if alphas is not None:
            alphas.append(np.asarray(cv2.pyrDown(alphas[-1]), np.float32))
    return TexturePyramid(tuple(levels), None if alphas is None else tuple(alphas))


@dataclass(frozen=True, slots=True, eq=False)
class Quad:
    """A textured planar quad: corner ``origin``, edges ``u`` (texture x) and ``v`` (texture y).

    The texture's top-left texel sits at ``origin``; ``u`` runs along its rows, ``v`` down
    its columns. Seen from the side where ``u x v`` points away from the viewer, it is
    the front; the back is not drawn (``two_sided`` draws both, for thin sprites).
    """

    origin: Vec
    u: Vec
    v: Vec
    texture: TexturePyramid
    shade: float = 1.0
    two_sided: bool = False

    def moved(self, offset: Vec) -> Quad:
        """The same quad translated by ``offset`` (metres)."""
        return Quad(self.origin + offset, self.u, self.v, self.texture, self.shade, self.two_sided)

    @property
    def centre(self) -> Vec:
        """The quad's centre."""
        c: Vec = self.origin + 0.5 * (self.u + self.v)
        return c


def box_quads(
    centre_xy: tuple[float, float],
    size: tuple[float, float, float],
    faces: dict[str, TexturePyramid],
    *,
    base_z: float = 0.0,
) -> list[Quad]:
    """The five visible faces of a box standing on the ground (no bottom).

    ``size`` is (length along X, width along Y, height). ``faces`` maps ``"+x" "-x" "+y"
    "-y" "top"`` to textures; a face missing from it is not built. Sides are shaded
    darker than the top, as under daylight from above.
    """
    cx, cy = centre_xy
    lx, wy, h = size
    x0, x1, y0, y1 = cx - lx / 2, cx + lx / 2, cy - wy / 2, cy + wy / 2
    top = base_z + h
    down = np.array([0.0, 0.0, -h])
    spec = {
        "+y": (np.array([x1, y1, top]), np.array([-lx, 0.0, 0.0]), down, 0.8),
        "-y": (np.array([x0, y0, top]), np.array([lx, 0.0, 0.0]), down, 0.8),
        "+x": (np.array([x1, y0, top]), np.array([0.0, wy, 0.0]), down, 0.7),
        "-x": (np.array([x0, y1, top]), np.array([0.0, -wy, 0.0]), down, 0.7),
        "top": (np.array([x0, y1, top]), np.array([lx, 0.0, 0.0]), np.array([0.0, -wy, 0.0]), 1.0),
    }
    return [
        Quad(o, u, v, faces[name], shade)
        for name, (o, u, v, shade) in spec.items()
        if name in faces
    ]


def _clip_near(cam: Mat) -> Mat:
    """Clip a convex polygon (camera coordinates, ``(N, 3)``) to ``z >= NEAR_M``."""
    out: list[Vec] = []
    n = len(cam)
    for i in range(n):
        a, b = cam[i], cam[(i + 1) % n]
        ina, inb = a[2] >= NEAR_M, b[2] >= NEAR_M
        if ina:
            out.append(a)
        if ina != inb:
            s = (NEAR_M - a[2]) / (b[2] - a[2])
            out.append(a + s * (b - a))
    return np.array(out) if out else np.zeros((0, 3))


def _haze(distance_m: float) -> float:
    return min(1.0, max(0.0, (distance_m - HAZE_START_M) / (HAZE_END_M - HAZE_START_M)))


def _visible(
    quads: Sequence[Quad], pose: CameraPose, size: tuple[int, int], rows: tuple[int, int]
) -> list[tuple[float, Quad, Mat]]:
    """The quads that face the camera and reach into the view, far to near.

    Each with its distance and its corners in camera coordinates; tested all at once, as a
    frame holds hundreds of quads.
    """
    if not quads:
        return []
    origin = np.array([q.origin for q in quads])
    u = np.array([q.u for q in quads])
    v = np.array([q.v for q in quads])
    two_sided = np.array([q.two_sided for q in quads])
    rel = origin - pose.C
    facing = np.einsum("ij,ij->i", rel, np.cross(u, v)) > 0.0
    corners = np.stack([rel, rel + u, rel + u + v, rel + v], axis=1)  # (N, 4, 3)
    cam = corners @ pose.R.T
    z = cam[..., 2]
    centre = rel + 0.5 * (u + v)
    distance = np.linalg.norm(centre, axis=1)
    radius = 0.5 * np.linalg.norm(u + v, axis=1)
    keep = (facing | two_sided) & np.any(z >= NEAR_M, axis=1)
    keep &= distance - radius < HAZE_END_M  # beyond it the haze is the sky itself
    w, _h = size
    r0, r1 = rows
    ahead = np.all(z >= NEAR_M, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        hom = cam @ pose.K.T
        px = hom[..., 0] / hom[..., 2]
        py = hom[..., 1] / hom[..., 2]
    outside = (
        np.all(px < 0, axis=1)
        | np.all(px >= w, axis=1)
        | np.all(py < r0, axis=1)
        | np.all(py >= r1, axis=1)
    )
    keep &= ~(ahead & outside)
    found = [(float(distance[i]), quads[int(i)], cam[i]) for i in np.nonzero(keep)[0]]
    found.sort(key=lambda item: -item[0])
    return found


def draw_quads(
    img: FloatImage,
    quads: Sequence[Quad],
    pose: CameraPose,
    *,
    rows: tuple[int, int] | None = None,
    sky: float = 200.0,
) -> None:
    """Composite ``quads`` into ``img`` (grey or BGR float), far to near, in rows ``rows``.

    Painter's order by the distance of each quad's centre; split long objects so that
    the order is right. Back faces are left out (unless two-sided), as are quads beyond
    the haze, whose colour is the sky's.
    """
    h, w = img.shape[:2]
    r0, r1 = (0, h) if rows is None else rows
    for distance, quad, cam in _visible(quads, pose, (w, h), (r0, r1)):
        _draw_quad(img, quad, pose, cam, distance, r0, r1, w, sky)


def _draw_quad(
    img: FloatImage,
    quad: Quad,
    pose: CameraPose,
    cam: Mat,
    distance: float,
    r0: int,
    r1: int,
    w: int,
    sky: float,
) -> None:
    clipped = _clip_near(cam)
    if len(clipped) < 3:
        return
    hom = clipped @ pose.K.T
    pts = hom[:, :2] / hom[:, 2:3]
    bx0 = max(0, math.floor(float(pts[:, 0].min())) - 1)
    bx1 = min(w, math.ceil(float(pts[:, 0].max())) + 2)
    by0 = max(r0, math.floor(float(pts[:, 1].min())) - 1)
    by1 = min(r1, math.ceil(float(pts[:, 1].max())) + 2)
    if bx1 <= bx0 or by1 <= by0:
        return
    tex = quad.texture
    th, tw = tex.levels[0].shape[:2]
    # Texture plane (a, b) in texels to the image: K R [u / tw, v / th, origin - C].
    basis = np.column_stack([quad.u / tw, quad.v / th, quad.origin - pose.C])
    hmat = pose.K @ pose.R @ basis
    level = _mip_level(hmat, pts, len(tex.levels))
    scale = float(1 << level)
    shift = np.array([[1.0, 0.0, -bx0], [0.0, 1.0, -by0], [0.0, 0.0, 1.0]])
    m = shift @ hmat @ np.diag([scale, scale, 1.0])
    size = (bx1 - bx0, by1 - by0)
    value = cv2.warpPerspective(
        tex.levels[level], m, size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
    )
    cover = np.zeros((size[1], size[0]), np.uint8)
    poly = np.round((pts - [bx0, by0]) * 16.0).astype(np.int32)
    cv2.fillPoly(cover, [poly], 255, cv2.LINE_AA, shift=4)
    alpha = cover.astype(np.float32) * np.float32(1.0 / 255.0)
    if tex.alpha is not None:
        alpha *= cv2.warpPerspective(
            tex.alpha[level], m, size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT
        )
    fog = _haze(distance)
    value = value * np.float32(quad.shade * (1.0 - fog)) + np.float32(sky * fog)
    region = img[by0:by1, bx0:bx1]
    if region.ndim == 3:
        region += alpha[:, :, None] * (value[:, :, None] - region)
    else:
        region += alpha * (value - region)


def _mip_level(hmat: Mat, pts: Mat, levels: int) -> int:
    """The pyramid level whose texels are about one image pixel at the quad's visible centre."""
    c = pts.mean(axis=0)
    try:
        inv = np.linalg.inv(hmat)
    except np.linalg.LinAlgError:
        return 0
    probe = np.array([[c[0], c[1], 1.0], [c[0] + 1.0, c[1], 1.0], [c[0], c[1] + 1.0, 1.0]])
    t = probe @ inv.T
    if np.any(np.abs(t[:, 2]) < 1e-12):
        return 0
    ab = t[:, :2] / t[:, 2:3]
    du, dv = ab[1] - ab[0], ab[2] - ab[0]
    texels = math.sqrt(abs(float(du[0] * dv[1] - du[1] * dv[0])))
    if not math.isfinite(texels) or texels <= 1.0:
        return 0
    return min(levels - 1, math.floor(math.log2(texels)))


class MountScene:
    """Ground, haze and sky seen by a camera that looks out near the horizon."""

    def __init__(
        self,
        size: tuple[int, int],
        mount: MountSpec,
        *,
        seed: int = 0,
        style: TextureStyle = TextureStyle.ASPHALT,
    ) -> None:
        """Build the camera of ``mount`` and its (cached) road texture for ``size``."""
        width, height = size
        if width < 32 or height < 32:
            raise ConfigError(f"size={size!r}: expected at least 32 x 32 pixels")
        self.size = (int(width), int(height))
        self.mount = mount
        f = (width / 2.0) / math.tan(math.radians(mount.hfov_deg) / 2.0)
        self.focal_px = f
        self.K = np.array([[f, 0.0, (width - 1) / 2.0], [0.0, f, (height - 1) / 2.0], [0, 0, 1.0]])
        d = np.array([*mount.heading, 0.0])
        up = np.array([0.0, 0.0, 1.0])
        p = math.radians(mount.pitch_deg)
        z_cam = math.cos(p) * d - math.sin(p) * up
        x_cam = np.cross(d, up)
        y_cam = np.cross(z_cam, x_cam)
        self._r_base = np.array([x_cam, y_cam, z_cam])
        x0, y0, x1, y1 = ROI_FRACTIONS
        self.roi_center = ((x0 + x1) / 2.0 * width, (y0 + y1) / 2.0 * height)
        self.texture: RoadTexture = road_texture(int(seed), style, 0.0, 6.0)
        self._period = self.texture.period_m * GROUND_SCALE
        self._bands = self._ground_bands()
        self.sky_value = 200.0
        self._keep, self._sky = self._haze_maps(np.random.default_rng([seed, 40]))

    # -- geometry -----------------------------------------------------------------------------

    def rotation(self, offset: CameraOffset = ZERO_OFFSET) -> Mat:
        """World-to-camera rotation with the shake applied in the camera frame."""
        delta = (
            _rotation_z(offset.roll_rad)
            @ _rotation_x(offset.pitch_rad)
            @ _rotation_y(offset.yaw_rad)
        )
        r: Mat = delta @ self._r_base
        return r

    def centre(self, position_m: float, offset: CameraOffset = ZERO_OFFSET) -> Vec:
        """The camera centre in the world with the truck at ``position_m``."""
        m = self.mount
        return np.array(
            [position_m + m.x_m + offset.dx_m, m.y_m + offset.dy_m, m.height_m + offset.dz_m]
        )

    def pose(self, position_m: float, offset: CameraOffset = ZERO_OFFSET) -> CameraPose:
        """The camera's pose with the truck at ``position_m``."""
        return CameraPose(self.K, self.rotation(offset), self.centre(position_m, offset))

    def centre_distance_m(self) -> float:
        """Distance to what the ROI centre sees: the ground, or 20 m out above the horizon."""
        return float(np.linalg.norm(self._centre_point(0.0) - self.centre(0.0)))

    def _ray(self, pixel: tuple[float, float], offset: CameraOffset = ZERO_OFFSET) -> Vec:
        r = self.rotation(offset)
        ray: Vec = r.T @ np.linalg.inv(self.K) @ np.array([pixel[0], pixel[1], 1.0])
        return ray / np.linalg.norm(ray)

    def _centre_point(self, position_m: float) -> Vec:
        c = self.centre(position_m)
        ray = self._ray(self.roi_center)
        t = -c[2] / ray[2] if ray[2] < -1e-6 else math.inf
        t = min(t, 20.0)
        p: Vec = c + t * ray
        return p

    def ground_displacement_px(self, pixel: tuple[float, float], distance_m: float) -> float:
        """How far the scene point under ``pixel`` (ground, or 20 m out) moves in the image."""
        c = self.centre(0.0)
        ray = self._ray(pixel)
        t = -c[2] / ray[2] if ray[2] < -1e-6 else math.inf
        point = c + min(t, 20.0) * ray
        moved = self.pose(distance_m).project(point)[0]
        return float(np.hypot(moved[0] - pixel[0], moved[1] - pixel[1]))

    def image_shift_px(
        self, offset: CameraOffset, pixel: tuple[float, float] | None = None
    ) -> tuple[float, float]:
        """Image motion ``(dx, dy)`` at ``pixel`` (default the ROI centre) caused by ``offset``."""
        px = self.roi_center if pixel is None else pixel
        c = self.centre(0.0)
        ray = self._ray(px)
        t = -c[2] / ray[2] if ray[2] < -1e-6 else math.inf
        point = c + min(t, 20.0) * ray
        moved = self.pose(0.0, offset).project(point)[0]
        return (float(moved[0] - px[0]), float(moved[1] - px[1]))

    # -- rendering ----------------------------------------------------------------------------

    def _ground_h(self, position_m: float, offset: CameraOffset) -> Mat:
        """Homography from ground ``(X, Y, 1)`` in metres to image pixels."""
        r = self.rotation(offset)
        c = self.centre(math.fmod(position_m, self._period), offset)
        h: Mat = self.K @ np.column_stack([r[:, 0], r[:, 1], -r @ c])
        return h

    def _ground_bands(self) -> tuple[tuple[int, int, int], ...]:
        """Row bands ``(y0, y1, level)`` that see the ground within the haze (with a margin)."""
        w, h = self.size
        cx = (w - 1) / 2.0
        hmat = self._ground_h(0.0, ZERO_OFFSET)
        inv = np.linalg.inv(hmat)
        texel = self.texture.resolution_m * GROUND_SCALE
        levels = np.full(h, -1, np.int64)
        c = self.centre(0.0)
        for y in range(h):
            ray = self._ray((cx, float(y)))
            if ray[2] >= -1e-4:
                continue
            t = -c[2] / ray[2]
            if t * math.hypot(ray[0], ray[1]) > 1.5 * HAZE_END_M:
                continue
            pts = np.array([[cx, y, 1.0], [cx + 1.0, y, 1.0], [cx, y + 1.0, 1.0]]) @ inv.T
            g = pts[:, :2] / pts[:, 2:3]
            du, dv = g[1] - g[0], g[2] - g[0]
            texels = math.sqrt(abs(float(du[0] * dv[1] - du[1] * dv[0]))) / texel
            levels[y] = int(
                np.clip(math.floor(math.log2(max(texels, 1.0))), 0, len(self.texture.levels) - 1)
            )
        # A shake tilts and lifts the horizon by a few pixels: rows just above it get the
        # far ground too (the haze hides it).
        first = int(np.argmax(levels >= 0)) if np.any(levels >= 0) else h
        top = levels[first] if first < h else 0
        levels[max(0, first - 6) : first] = top
        bands: list[tuple[int, int, int]] = []
        start = 0
        for y in range(1, h + 1):
            if y == h or levels[y] != levels[start]:
                if levels[start] >= 0:
                    bands.append((start, y, int(levels[start])))
                start = y
        return tuple(bands)

    def _haze_maps(self, rng: np.random.Generator) -> tuple[FloatImage, FloatImage]:
        """Per pixel at rest: the scene's share kept, and the sky's share times the sky."""
        w, h = self.size
        yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
        pix = np.stack([xx.ravel(), yy.ravel(), np.ones(w * h)])
        rays = self.rotation().T @ np.linalg.inv(self.K) @ pix
        rays /= np.linalg.norm(rays, axis=0)
        rz = rays[2]
        horiz = np.hypot(rays[0], rays[1])
        c = self.centre(0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            dist = np.where(rz < -1e-6, -c[2] / rz * horiz, np.inf)
        fog = np.clip((dist - HAZE_START_M) / (HAZE_END_M - HAZE_START_M), 0.0, 1.0)
        elevation = np.arcsin(np.clip(rz, -1.0, 1.0))
        azimuth = np.arctan2(rays[1], rays[0])
        # Clouds fixed in direction: they do not move when the truck does, only when it turns
        # or shakes.
        white = np.tile(rng.standard_normal((64, 256)).astype(np.float32), (1, 3))
        # Blurred three times over side by side: the middle copy wraps round in azimuth.
        blurred = np.asarray(cv2.GaussianBlur(white, (0, 0), 3.0), np.float32)
        clouds = np.ascontiguousarray(blurred[:, 256:512]) / np.float32(blurred.std())
        cu = ((azimuth / (2 * math.pi)) % 1.0 * 256.0).astype(np.float32)
        cv = np.clip(elevation / (math.pi / 2) * 64.0, 0.0, 63.0).astype(np.float32)
        cloud = cv2.remap(
            clouds, cu.reshape(h, w), cv.reshape(h, w), cv2.INTER_LINEAR, borderMode=cv2.BORDER_WRAP
        )
        sky = self.sky_value - 45.0 * np.clip(elevation, 0.0, 1.0).reshape(h, w)
        sky = sky + 9.0 * cloud * np.clip(elevation * 8.0, 0.0, 1.0).reshape(h, w)
        fog = fog.reshape(h, w)
        keep = (1.0 - fog).astype(np.float32)
        return keep, (fog * sky).astype(np.float32)

    def render(
        self,
        position_m: float,
        offset: CameraOffset = ZERO_OFFSET,
        rows: tuple[int, int] | None = None,
    ) -> FloatImage:
        """Luminance (float32, 0-255) from truck position ``position_m``, rows ``rows`` only.

        Rows outside ``rows`` are left at zero (a rolling shutter renders band by band).
        """
        w, h = self.size
        r0, r1 = (0, h) if rows is None else rows
        tex = self.texture
        h_img = self._ground_h(position_m, offset)
        out = np.zeros((h, w), np.float32)
        warp_ground(tex, h_img, self._bands, out, ground_scale=GROUND_SCALE, rows=(r0, r1))
        keep, sky = self._keep, self._sky
        if offset != ZERO_OFFSET:
            # The haze and the sky hang on directions: a shake moves them as a rotation does.
            rot = self.K @ self.rotation(offset) @ self._r_base.T @ np.linalg.inv(self.K)
            keep = np.asarray(
                cv2.warpPerspective(keep, rot, (w, h), borderMode=cv2.BORDER_REPLICATE),
                np.float32,
            )
            sky = np.asarray(
                cv2.warpPerspective(sky, rot, (w, h), borderMode=cv2.BORDER_REPLICATE),
                np.float32,
            )
        band = slice(r0, r1)
        out[band] = out[band] * keep[band] + sky[band]
        return out


class TruckParts:
    """The truck's own parts fixed in a mount's image: the hood or bumper, a sun visor."""

    def __init__(self, size: tuple[int, int], mount: MountSpec, seed: int) -> None:
        """Draw the parts of ``mount`` for ``size`` once: a value and a coverage per pixel."""
        w, h = size
        rng = np.random.default_rng([seed, 41])
        value = np.zeros((h, w), np.float32)
        alpha = np.zeros((h, w), np.float32)
        yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
        if mount.hood > 0.0:
            # A bonnet edge bowed upward in the middle, a paint gradient, a wiper and a badge.
            edge = h * (1.0 - mount.hood) + 0.35 * mount.hood * h * ((xx / w - 0.5) * 2.0) ** 2
            cover = np.clip(yy - edge + 0.5, 0.0, 1.0)
            tone = float(rng.uniform(40.0, 90.0))
            paint = tone + 25.0 * (yy - edge) / max(1.0, mount.hood * h)
            paint += 3.0 * cv2.GaussianBlur(
                rng.standard_normal((h, w)).astype(np.float32), (0, 0), 2.0
            )
            value = np.where(cover > 0.0, paint, value).astype(np.float32)
            alpha = np.maximum(alpha, cover).astype(np.float32)
            y_wiper = int(h * (1.0 - 0.8 * mount.hood))
            cv2.line(value, (int(0.2 * w), h - 1), (int(0.55 * w), y_wiper), 15.0, max(2, w // 150))
            cv2.line(alpha, (int(0.2 * w), h - 1), (int(0.55 * w), y_wiper), 1.0, max(2, w // 150))
            cv2.circle(
                value, (w // 2, int(h * (1.0 - 0.4 * mount.hood))), max(3, w // 60), 190.0, -1
            )
        if mount.visor > 0.0:
            edge_y = mount.visor * h * (1.0 - 0.25 * ((xx / w - 0.5) * 2.0) ** 2)
            cover = np.clip(edge_y - yy + 0.5, 0.0, 1.0)
            fabric = 35.0 + 4.0 * rng.standard_normal((h, w)).astype(np.float32)
            fabric += 8.0 * np.sin(xx * 0.9).astype(np.float32)
            value = np.where(cover > 0.0, fabric, value).astype(np.float32)
            alpha = np.maximum(alpha, cover).astype(np.float32)
        self.value = value
        self.alpha = alpha
        rows = np.nonzero(alpha.max(axis=1) > 0.0)[0]
        self._rows = rows
        self.any = bool(len(rows))

    def draw(self, img: FloatImage) -> None:
        """Composite the parts into ``img`` (grey or BGR float)."""
        if not self.any:
            return
        a = self.alpha[self._rows]
        v = self.value[self._rows]
        region = img[self._rows]
        if region.ndim == 3:
            a, v = a[:, :, None], v[:, :, None]
        # In this form a fully covered pixel is the part's value exactly, frame after frame.
        img[self._rows] = v * a + region * (1.0 - a)
