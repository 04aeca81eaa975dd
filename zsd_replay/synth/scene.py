"""A pinhole blind-spot camera over a textured ground plane, rendered by perspective warps.

World frame: X along the road (the truck's heading), Y across it away from the truck's side,
Z up; the ground is Z = 0. The camera sits at ``(x, 0, height)`` looking along +Y, pitched
down, optionally yawed; image right is +X, so under forward motion the ground moves left.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import cv2
import numpy as np
import numpy.typing as npt

from zsd_replay.errors import ConfigError
from zsd_replay.synth.texture import RoadTexture, TextureStyle, road_texture

__all__ = [
    "CameraOffset",
    "CameraSpec",
    "GroundScene",
    "ShakeModel",
    "ShakeScene",
    "ShakeSpec",
    "warp_ground",
]

FloatImage = npt.NDArray[np.float32]
Mat = npt.NDArray[np.float64]

# The detector's default ROI (detector.md): left 15 %, top 5 %, right 86 %, bottom 90 %.
ROI_FRACTIONS = (0.15, 0.05, 0.86, 0.90)


@dataclass(frozen=True, slots=True)
class CameraSpec:
    """Mounting and lens of the blind-spot camera."""

    height_m: float = 2.0
    pitch_deg: float = 42.0  # down from the horizon
    yaw_deg: float = 0.0  # toward the rear (+) or the front (-) of the truck
    hfov_deg: float = 60.0

    def validate(self) -> None:
        """Reject a mounting that cannot see the ground."""
        if not 0.5 <= self.height_m <= 5.0:
            raise ConfigError(f"camera.height_m={self.height_m!r}: expected 0.5..5.0 m")
        if not 20.0 <= self.pitch_deg <= 80.0:
            raise ConfigError(f"camera.pitch_deg={self.pitch_deg!r}: expected 20..80 deg")
        if not -45.0 <= self.yaw_deg <= 45.0:
            raise ConfigError(f"camera.yaw_deg={self.yaw_deg!r}: expected -45..45 deg")
        if not 20.0 <= self.hfov_deg <= 100.0:
            raise ConfigError(f"camera.hfov_deg={self.hfov_deg!r}: expected 20..100 deg")


@dataclass(frozen=True, slots=True)
class CameraOffset:
    """A small deviation of the camera from its mounting: cab shake, in the camera frame."""

    roll_rad: float = 0.0  # about the optical axis
    pitch_rad: float = 0.0  # about the image x axis (moves the image vertically)
    yaw_rad: float = 0.0  # about the image y axis (moves the image horizontally)
    dx_m: float = 0.0  # world X
    dy_m: float = 0.0  # world Y
    dz_m: float = 0.0  # world Z


ZERO_OFFSET = CameraOffset()


def _rotation_x(a: float) -> Mat:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rotation_y(a: float) -> Mat:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rotation_z(a: float) -> Mat:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class GroundScene:
    """Renders the ground as the camera sees it from a truck position and a shake offset."""

    def __init__(
        self,
        size: tuple[int, int],
        *,
        seed: int = 0,
        camera: CameraSpec = CameraSpec(),
        style: TextureStyle = TextureStyle.ASPHALT,
    ) -> None:
        """Build the camera model and the (cached) road texture for ``size = (width, height)``."""
        camera.validate()
        width, height = size
        if width < 32 or height < 32:
            raise ConfigError(f"size={size!r}: expected at least 32 x 32 pixels")
        self.size = (int(width), int(height))
        self.camera = camera
        f = (width / 2.0) / math.tan(math.radians(camera.hfov_deg) / 2.0)
        self.focal_px = f
        self.K = np.array([[f, 0.0, (width - 1) / 2.0], [0.0, f, (height - 1) / 2.0], [0, 0, 1.0]])
        # Rows of the base rotation are the camera axes in world coordinates.
        p = math.radians(camera.pitch_deg)
        base = np.array(
            [
                [1.0, 0.0, 0.0],
                [0.0, -math.sin(p), -math.cos(p)],
                [0.0, math.cos(p), -math.sin(p)],
            ]
        )
        self._r_base = base @ _rotation_z(-math.radians(camera.yaw_deg))
        x0, y0, x1, y1 = ROI_FRACTIONS
        self.roi_center = ((x0 + x1) / 2.0 * width, (y0 + y1) / 2.0 * height)
        y_near, y_far = self._ground_y_extent()
        self.texture: RoadTexture = road_texture(int(seed), style, y_near, y_far)
        self._bands = self._pyramid_bands()

    # -- geometry -----------------------------------------------------------------------------

    def rotation(self, offset: CameraOffset = ZERO_OFFSET) -> Mat:
        """World-to-camera rotation with the shake applied in the camera frame."""
        delta = (
            _rotation_z(offset.roll_rad)
            @ _rotation_x(offset.pitch_rad)
            @ _rotation_y(offset.yaw_rad)
        )
        out: Mat = delta @ self._r_base
        return out

    def ground_to_image(self, position_m: float, offset: CameraOffset = ZERO_OFFSET) -> Mat:
        """Homography from ground ``(X, Y, 1)`` in metres to image pixels."""
        r = self.rotation(offset)
        c = np.array([position_m + offset.dx_m, offset.dy_m, self.camera.height_m + offset.dz_m])
        h: Mat = self.K @ np.column_stack([r[:, 0], r[:, 1], -r @ c])
        return h

    def project(
        self, ground_xy: npt.ArrayLike, position_m: float, offset: CameraOffset = ZERO_OFFSET
    ) -> Mat:
        """Image pixels of ground points ``(N, 2)`` in metres."""
        pts = np.atleast_2d(np.asarray(ground_xy, dtype=np.float64))
        h = self.ground_to_image(position_m, offset)
        hom = np.column_stack([pts, np.ones(len(pts))]) @ h.T
        return np.asarray(hom[:, :2] / hom[:, 2:3])

    def unproject(
        self, pixels: npt.ArrayLike, position_m: float, offset: CameraOffset = ZERO_OFFSET
    ) -> Mat:
        """Ground points in metres under image pixels ``(N, 2)``."""
        pts = np.atleast_2d(np.asarray(pixels, dtype=np.float64))
        h_inv = np.linalg.inv(self.ground_to_image(position_m, offset))
        hom = np.column_stack([pts, np.ones(len(pts))]) @ h_inv.T
        return np.asarray(hom[:, :2] / hom[:, 2:3])

    def ground_displacement_px(self, pixel: tuple[float, float], distance_m: float) -> float:
        """Return how far the ground seen at ``pixel`` moves when the truck moves ``distance_m``."""
        g = self.unproject([pixel], 0.0)
        moved = self.project(g, distance_m)
        return float(np.hypot(*(moved[0] - np.asarray(pixel))))

    def image_shift_px(
        self, offset: CameraOffset, pixel: tuple[float, float] | None = None
    ) -> tuple[float, float]:
        """Image motion ``(dx, dy)`` at ``pixel`` (default the ROI centre) caused by ``offset``."""
        px = self.roi_center if pixel is None else pixel
        g = self.unproject([px], 0.0)
        moved = self.project(g, 0.0, offset)[0]
        return (float(moved[0] - px[0]), float(moved[1] - px[1]))

    def centre_distance_m(self) -> float:
        """Distance from the camera to the ground under the ROI centre (lateral and height)."""
        g = self.unproject([self.roi_center], 0.0)[0]
        return float(np.hypot(g[1], self.camera.height_m))

    def centre(self, position_m: float, offset: CameraOffset = ZERO_OFFSET) -> Mat:
        """The camera centre in the world with the truck at ``position_m``."""
        return np.array([position_m + offset.dx_m, offset.dy_m, self.camera.height_m + offset.dz_m])

    def _ground_y_extent(self) -> tuple[float, float]:
        """Near and far Y that the image can show, with a margin for shake."""
        w, h = self.size
        corners = np.array([[0, 0], [w - 1, 0], [0, h - 1], [w - 1, h - 1]], np.float64)
        ys: list[float] = []
        for pitch in (-0.02, 0.02):  # +-1.1 deg of pitch margin, far beyond any shake
            off = CameraOffset(pitch_rad=pitch)
            r = self.rotation(off)
            rays = np.column_stack([corners, np.ones(4)]) @ np.linalg.inv(self.K).T @ r
            if np.any(rays[:, 2] >= -1e-3):
                raise ConfigError(
                    f"camera.pitch_deg={self.camera.pitch_deg!r}: the top of the image sees "
                    "the sky; pitch the camera further down or narrow hfov_deg"
                )
            t = self.camera.height_m / -rays[:, 2]
            ys.extend((rays[:, 1] * t).tolist())
        return (min(ys) - 0.3, max(ys) + 0.5)

    def _pyramid_bands(self) -> tuple[tuple[int, int, int], ...]:
        """Row bands ``(y0, y1, level)``: each band reads the pyramid level that fits its scale."""
        w, h = self.size
        cx = (w - 1) / 2.0
        rows = np.arange(h, dtype=np.float64)
        a = self.unproject(np.column_stack([np.full(h, cx), rows]), 0.0)
        b = self.unproject(np.column_stack([np.full(h, cx + 1.0), rows]), 0.0)
        c = self.unproject(np.column_stack([np.full(h, cx), rows + 1.0]), 0.0)
        du, dv = (b - a), (c - a)
        det = np.abs(du[:, 0] * dv[:, 1] - du[:, 1] * dv[:, 0])
        texels = np.sqrt(det) / self.texture.resolution_m
        levels = np.clip(
            np.floor(np.log2(np.maximum(texels, 1.0))), 0, len(self.texture.levels) - 1
        )
        bands: list[tuple[int, int, int]] = []
        start = 0
        for y in range(1, h + 1):
            if y == h or levels[y] != levels[start]:
                bands.append((start, y, int(levels[start])))
                start = y
        return tuple(bands)

    # -- rendering ----------------------------------------------------------------------------

    def render(self, position_m: float, offset: CameraOffset = ZERO_OFFSET) -> FloatImage:
        """Ground luminance (float32, 0-255) seen from truck position ``position_m`` (metres)."""
        w, h = self.size
        tex = self.texture
        x_wrapped = math.fmod(position_m, tex.period_m)
        h_img = self.ground_to_image(x_wrapped, offset)
        out = np.empty((h, w), np.float32)
        warp_ground(tex, h_img, self._bands, out)
        return out


def warp_ground(
    texture: RoadTexture,
    ground_to_image: Mat,
    bands: Sequence[tuple[int, int, int]],
    out: FloatImage,
    *,
    ground_scale: float = 1.0,
    rows: tuple[int, int] | None = None,
) -> None:
    """Draw the textured ground into ``out``, each row band from the mip level it needs.

    ``bands`` are ``(y0, y1, level)``; ``ground_scale`` stretches the texture on the ground
    (metres of ground per texture metre); ``rows`` limits the drawing to rows ``[r0, r1)``.
    """
    h, w = out.shape
    r0, r1 = (0, h) if rows is None else rows
    for y0, y1, level in bands:
        y0, y1 = max(y0, r0), min(y1, r1)
        if y1 <= y0:
            continue
        scale = texture.resolution_m * (1 << level) * ground_scale
        tex_to_ground = np.array(
            [[scale, 0.0, 0.0], [0.0, scale, texture.y0_m * ground_scale], [0.0, 0.0, 1.0]]
        )
        to_band = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, -y0], [0.0, 0.0, 1.0]])
        band_from_tex = to_band @ ground_to_image @ tex_to_ground
        cv2.warpPerspective(
            texture.levels[level],
            np.linalg.inv(band_from_tex),
            (w, y1 - y0),
            dst=out[y0:y1],
            flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
            borderMode=cv2.BORDER_WRAP,
        )


@dataclass(frozen=True, slots=True)
class ShakeSpec:
    """Cab shake with the engine running, as image motion, and its frequencies.

    ``min_px``/``max_px`` bound the summed amplitudes of the translation-like motion at the ROI
    centre (pitch, yaw, camera translation); ``roll_min_px``/``roll_max_px`` bound roll, measured
    at 0.3 image widths from the centre, which makes the motion differ across the ROI.
    """

    min_px: float = 0.4
    max_px: float = 1.0
    roll_min_px: float = 0.1
    roll_max_px: float = 0.4
    min_hz: float = 8.0
    max_hz: float = 25.0
    components: int = 3
    translation_share: float = 0.2  # of the centre amplitude, from camera translation

    def validate(self) -> None:
        """Reject amplitudes or frequencies outside the range this model is meant for."""
        if not 0.0 <= self.min_px <= self.max_px <= 3.0:
            raise ConfigError(
                f"shake min_px={self.min_px!r}, max_px={self.max_px!r}: need 0 <= min <= max <= 3"
            )
        if not 0.0 <= self.roll_min_px <= self.roll_max_px <= 3.0:
            raise ConfigError(
                f"shake roll_min_px={self.roll_min_px!r}, roll_max_px={self.roll_max_px!r}: "
                "need 0 <= min <= max <= 3"
            )
        if not 0.5 <= self.min_hz <= self.max_hz <= 60.0:
            raise ConfigError(
                f"shake min_hz={self.min_hz!r}, max_hz={self.max_hz!r}: "
                "need 0.5 <= min <= max <= 60"
            )
        if not 1 <= self.components <= 8:
            raise ConfigError(f"shake components={self.components!r}: expected 1..8")
        if not 0.0 <= self.translation_share <= 1.0:
            raise ConfigError(f"shake translation_share={self.translation_share!r}: expected 0..1")


class ShakeScene(Protocol):
    """What the shake model needs of a scene: its size, focal length and viewing distance."""

    @property
    def size(self) -> tuple[int, int]:
        """``(width, height)`` in pixels."""
        ...

    @property
    def focal_px(self) -> float:
        """Focal length in pixels."""
        ...

    def centre_distance_m(self) -> float:
        """Distance to what the ROI centre sees."""
        ...


# Depth of the slow amplitude modulation; the bounds above include its peak.
_MOD_DEPTH = 0.2


class ShakeModel:
    """Seeded sum of sinusoids on the six pose axes, slowly amplitude-modulated."""

    def __init__(self, scene: ShakeScene, spec: ShakeSpec, rng: np.random.Generator) -> None:
        """Draw frequencies, phases and amplitudes for ``scene``'s camera from ``rng``."""
        spec.validate()
        self.amplitude_px = float(rng.uniform(spec.min_px, spec.max_px))
        self.roll_px = float(rng.uniform(spec.roll_min_px, spec.roll_max_px))
        f = scene.focal_px
        distance = scene.centre_distance_m()
        radius = 0.3 * scene.size[0]
        n = spec.components
        self.freqs = rng.uniform(spec.min_hz, spec.max_hz, n)
        self.mod_freqs = rng.uniform(0.2, 1.0, n)
        self.mod_phases = rng.uniform(0.0, 2 * math.pi, n)
        share = rng.dirichlet(np.ones(n)) / (1.0 + _MOD_DEPTH)
        rot = self.amplitude_px * (1.0 - spec.translation_share)
        trans = self.amplitude_px * spec.translation_share
        # Split each component's rotation over pitch and yaw along a random direction, so the
        # summed image motion at the centre stays within amplitude_px.
        angle = rng.uniform(0.0, 2 * math.pi, n)
        trans_dir = rng.normal(size=(n, 3))
        trans_dir /= np.linalg.norm(trans_dir, axis=1, keepdims=True)
        amps = np.zeros((n, 6))
        amps[:, 0] = share * self.roll_px / radius
        amps[:, 1] = share * rot * np.cos(angle) / f
        amps[:, 2] = share * rot * np.sin(angle) / f
        # A camera translation of d metres moves the image about f * d / distance pixels.
        amps[:, 3:] = (share * trans * distance / f)[:, None] * trans_dir
        self.amps = amps
        # One phase per component: each mode moves the camera along one direction in pose space.
        self.phases = rng.uniform(0.0, 2 * math.pi, n)
        self.roll_phases = rng.uniform(0.0, 2 * math.pi, n)

    def offset_at(self, t_s: float, gain: float = 1.0) -> CameraOffset:
        """Return the camera offset at time ``t_s`` seconds, scaled by ``gain`` (0 = engine off)."""
        if gain == 0.0:
            return ZERO_OFFSET
        two_pi_t = 2 * math.pi * t_s
        mod = 1.0 + _MOD_DEPTH * np.sin(two_pi_t * self.mod_freqs + self.mod_phases)
        wave = np.sin(two_pi_t * self.freqs + self.phases) * mod
        roll_wave = np.sin(two_pi_t * self.freqs + self.roll_phases) * mod
        v = gain * (wave @ self.amps)
        roll = gain * float(roll_wave @ self.amps[:, 0])
        return CameraOffset(
            roll_rad=roll,
            pitch_rad=float(v[1]),
            yaw_rad=float(v[2]),
            dx_m=float(v[3]),
            dy_m=float(v[4]),
            dz_m=float(v[5]),
        )
