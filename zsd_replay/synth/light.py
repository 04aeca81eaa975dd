"""Light sources seen by the camera: a low sun's glare, and vehicles' headlights at night.

Both are drawn after the scene's exposure (the sun and a headlamp saturate whatever the
gain), before the sensor's noise. The sun is at infinity: its glare moves in the image only
when the camera turns or shakes, never when the truck drives. Headlights move with their
vehicles.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
import numpy.typing as npt

from zsd_replay.synth.mounts import MountSpec
from zsd_replay.synth.props import Scenery
from zsd_replay.synth.world import CameraPose

__all__ = ["SunGlare", "draw_headlights"]

FloatImage = npt.NDArray[np.float32]


class SunGlare:
    """A sun low in the sky near the camera's heading, and the glare it throws in the lens."""

    def __init__(self, size: tuple[int, int], mount: MountSpec, seed: int) -> None:
        """Place the sun from its own seeded stream: within 30 deg of the heading, 4-18 deg up."""
        rng = np.random.default_rng([seed, 50])
        azimuth = math.radians(mount.heading_deg + float(rng.uniform(-30.0, 30.0)))
        elevation = math.radians(float(rng.uniform(4.0, 18.0)))
        self.direction = np.array(
            [
                math.cos(elevation) * math.cos(azimuth),
                math.cos(elevation) * math.sin(azimuth),
                math.sin(elevation),
            ]
        )
        self.size = size
        self.strength = float(rng.uniform(0.5, 1.0))
        w, h = size
        yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
        self._xx, self._yy = xx, yy

    def sun_pixel(self, pose: CameraPose) -> tuple[float, float] | None:
        """Where the sun is in the image (it may lie outside it); None behind the camera."""
        d = pose.R @ self.direction
        if d[2] <= 0.05:
            return None
        p = pose.K @ d
        return (float(p[0] / p[2]), float(p[1] / p[2]))

    def draw(self, img: FloatImage, pose: CameraPose) -> None:
        """Add the sun's disc, its veil over the lens and the flare ghosts opposite it."""
        sun = self.sun_pixel(pose)
        if sun is None:
            return
        w, h = self.size
        sx, sy = sun
        r2 = (self._xx - sx) ** 2 + (self._yy - sy) ** 2
        scale = float(w) / 704.0
        core = 400.0 * np.exp(-r2 / (2.0 * (12.0 * scale) ** 2))
        veil = 120.0 / (1.0 + r2 / (90.0 * scale) ** 2)
        light = self.strength * (core + veil)
        # Ghosts: reflections between lens elements, on the line through the image centre.
        cx, cy = (w - 1) / 2.0, (h - 1) / 2.0
        for k, radius, gain in ((0.6, 18.0, 25.0), (1.2, 30.0, 15.0), (1.7, 10.0, 30.0)):
            gx, gy = cx + k * (cx - sx), cy + k * (cy - sy)
            g2 = (self._xx - gx) ** 2 + (self._yy - gy) ** 2
            light += self.strength * gain * np.clip(1.0 - g2 / (radius * scale) ** 2, 0.0, 1.0)
        light = light.astype(np.float32)
        if img.ndim == 3:
            img += light[:, :, None]
        else:
            img += light


def draw_headlights(
    img: FloatImage, scenery: Scenery, pose: CameraPose, t_s: float, *, night: bool
) -> None:
    """Headlamps (front) and tail lamps (back) of the traffic, glowing at night."""
    if not night:
        return
    h, w = img.shape[:2]
    glow = np.zeros((h, w), np.float32)
    for mover in scenery.movers:
        if mover.kind.value != "traffic":
            continue
        p = mover.position(t_s)
        v = mover.velocity
        forward = 1.0 if v[0] >= 0.0 else -1.0
        quads = mover.frames[0]
        half_length = max(abs(q.u[0]) for q in quads) / 2.0
        half_width = max(abs(q.u[1]) for q in quads) / 2.0 * 0.8
        for end, value in ((forward, 900.0), (-forward, 260.0)):
            for side in (-1.0, 1.0):
                lamp = np.array([[p[0] + end * half_length, p[1] + side * half_width, 0.7]])
                depth = float(pose.depth(lamp)[0])
                if depth < 0.5:
                    continue
                facing = np.dot(np.array([end, 0.0, 0.0]), pose.C - lamp[0]) > 0.0
                if not facing:
                    continue
                x, y = pose.project(lamp)[0]
                if not (-50 <= x < w + 50 and -50 <= y < h + 50):
                    continue
                radius = max(1.0, pose.K[0, 0] * 0.12 / depth)
                cv2.circle(glow, (round(x), round(y)), round(radius), value, -1, cv2.LINE_AA)
    if not glow.any():
        return
    glow = np.asarray(cv2.GaussianBlur(glow, (0, 0), 3.0), np.float32)
    if img.ndim == 3:
        img += glow[:, :, None]
    else:
        img += glow
