"""A seeded procedural road surface in world units: asphalt noise, markings, cracks, kerb."""

from __future__ import annotations

import enum
import functools
import math
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

__all__ = ["RoadTexture", "TextureStyle", "road_texture"]

FloatImage = npt.NDArray[np.float32]

# The texture repeats along the road (X) with this period, so a truck can drive any distance
# over a finite image: OpenCV's BORDER_WRAP continues it seamlessly.
PERIOD_M = 12.0
# Ground sampling of pyramid level 0; bottom rows of a 704 px wide camera see ~3.6 mm per pixel.
RESOLUTION_M = 0.005
PYRAMID_LEVELS = 4


class TextureStyle(str, enum.Enum):
    """What the road looks like."""

    ASPHALT = "asphalt"
    LOW_TEXTURE = "low_texture"


@dataclass(frozen=True, slots=True, eq=False)
class RoadTexture:
    """Luminance (0-255 float) of the ground over ``y0_m <= Y < y0_m + rows * res``, all X.

    ``levels[k]`` is pyramid level ``k`` (``cv2.pyrDown`` of level ``k - 1``, wrapped in X);
    its pixel ``(u, v)`` is the ground point ``X = u * res * 2**k``, ``Y = y0_m + v * res * 2**k``.
    """

    levels: tuple[FloatImage, ...]
    resolution_m: float
    period_m: float
    y0_m: float
    style: TextureStyle


def _band_noise(
    rng: np.random.Generator, shape: tuple[int, int], bands: tuple[tuple[float, float], ...]
) -> FloatImage:
    """Periodic noise: white noise blurred at each ``(sigma_px, weight)``, each normalized to 1."""
    rows, cols = shape
    spectrum = np.fft.rfft2(rng.standard_normal(shape))
    fy = np.fft.fftfreq(rows)[:, None]
    fx = np.fft.rfftfreq(cols)[None, :]
    f2 = fy * fy + fx * fx
    total = np.zeros_like(f2)
    for sigma, weight in bands:
        gain = np.exp(-2.0 * math.pi**2 * sigma * sigma * f2)
        # Standard deviation of unit white noise after this filter (Parseval, rfft halves).
        power = 2.0 * float(np.sum(gain * gain)) - float(np.sum(gain[:, 0] ** 2))
        total += weight * gain / math.sqrt(power / (rows * cols))
    out = np.fft.irfft2(spectrum * total, s=shape)
    return out.astype(np.float32)


def _fine_noise(rng: np.random.Generator, shape: tuple[int, int], sigma: float) -> FloatImage:
    """Return unit-variance white noise blurred by ``sigma`` px, periodic in X (for small sigma)."""
    pad = math.ceil(4.0 * sigma) + 1
    white = rng.standard_normal(shape, dtype=np.float32)
    padded = np.concatenate([white[:, -pad:], white, white[:, :pad]], axis=1)
    blurred = cv2.GaussianBlur(padded, (0, 0), sigma, borderType=cv2.BORDER_REFLECT101)
    out = np.ascontiguousarray(blurred[:, pad:-pad])
    return (out / float(out.std())).astype(np.float32)


def _draw_wrapped_polyline(
    img: FloatImage, pts: npt.NDArray[np.int32], value: float, thickness: int, period_px: int
) -> None:
    """Draw a polyline on an X-periodic image: also one period to the left and right."""
    for shift in (-period_px, 0, period_px):
        shifted = pts + np.array([shift, 0], dtype=np.int32)
        cv2.polylines(img, [shifted], False, value, thickness, cv2.LINE_AA)


def _asphalt(rng: np.random.Generator, rows: int, cols: int, y0_m: float) -> FloatImage:
    """Worn asphalt with aggregate, cracks, patches, a dashed lane line and a kerb."""
    res = RESOLUTION_M
    # Scales in pixels: stains ~1.5 m, mottling ~20 cm, grain ~3 cm.
    shape = (rows, cols)
    tex = 96.0 + _band_noise(rng, shape, ((300.0, 7.0), (40.0, 6.0)))
    tex += 5.0 * _fine_noise(rng, shape, 6.0)
    # Aggregate: stones of 5-15 mm, bright and dark, from thresholded fine noise.
    fine = _fine_noise(rng, shape, 1.2)
    tex += np.where(fine > 1.6, 26.0, 0.0).astype(np.float32)
    tex -= np.where(fine < -1.9, 22.0, 0.0).astype(np.float32)
    tex += 4.0 * _fine_noise(rng, shape, 0.6)

    # Repair patches: rectangles of a different tone with sharp edges.
    for _ in range(int(rng.integers(2, 5))):
        w = int(rng.uniform(0.4, 1.5) / res)
        h = int(rng.uniform(0.3, 1.2) / res)
        x = int(rng.integers(0, cols))
        y = int(rng.integers(0, max(1, rows - h)))
        tone = float(rng.choice([-14.0, 12.0]))
        patch = np.zeros((rows, cols), np.float32)
        for shift in (-cols, 0):
            cv2.rectangle(patch, (x + shift, y), (x + shift + w, y + h), 1.0, -1)
        tex += tone * patch

    # Cracks: random walks, dark and thin.
    for _ in range(int(rng.integers(6, 12))):
        n = int(rng.integers(20, 60))
        steps = rng.normal(0.0, 1.0, (n, 2)) * 12.0 + rng.normal(0.0, 1.0, 2) * 8.0
        start = np.array([rng.uniform(0, cols), rng.uniform(0, rows)])
        pts = np.cumsum(np.vstack([start, steps]), axis=0).astype(np.int32)
        _draw_wrapped_polyline(tex, pts, float(rng.uniform(35.0, 60.0)), 2, cols)

    # Dashed lane line: 3 m dash per 12 m period, 15 cm wide, worn.
    lane_y = int((rng.uniform(2.0, 3.0) - y0_m) / res)
    half_w = int(0.075 / res)
    dash_x = int(rng.integers(0, cols))
    paint = np.zeros((rows, cols), np.float32)
    for shift in (-cols, 0):
        cv2.rectangle(
            paint,
            (dash_x + shift, lane_y - half_w),
            (dash_x + shift + int(3.0 / res), lane_y + half_w),
            1.0,
            -1,
        )
    wear = np.clip(0.75 + 0.25 * _fine_noise(rng, shape, 3.0), 0.0, 1.0)
    tex = tex * (1.0 - paint * wear) + 205.0 * paint * wear

    # Kerb: a light concrete band with joints every metre, then a pavement of paving stones.
    kerb_y = int((rng.uniform(4.2, 5.2) - y0_m) / res)
    if kerb_y < rows:
        kerb_w = int(0.25 / res)
        concrete = 150.0 + 4.0 * _fine_noise(rng, shape, 2.0) + 4.0 * _fine_noise(rng, shape, 12.0)
        tex[kerb_y : kerb_y + kerb_w] = concrete[kerb_y : kerb_y + kerb_w]
        tex[kerb_y + kerb_w :] = 0.8 * concrete[kerb_y + kerb_w :] + 10.0
        joint = int(1.0 / res)
        for x in range(0, cols, joint):
            tex[kerb_y : kerb_y + kerb_w, x : x + 2] -= 45.0
        tile = int(0.2 / res)
        tex[kerb_y + kerb_w :: tile, :] -= 30.0
        for x in range(0, cols, tile):
            tex[kerb_y + kerb_w :, x : x + 1] -= 30.0
        tex[kerb_y : kerb_y + 3] -= 40.0
    out: FloatImage = np.clip(tex, 0.0, 255.0).astype(np.float32)
    return out


def _low_texture(rng: np.random.Generator, rows: int, cols: int) -> FloatImage:
    """Fresh smooth concrete: a near-uniform grey with faint large-scale shading."""
    tex = 128.0 + _band_noise(rng, (rows, cols), ((400.0, 2.0), (30.0, 0.8)))
    tex += 0.5 * _fine_noise(rng, (rows, cols), 2.0)
    out: FloatImage = np.clip(tex, 0.0, 255.0).astype(np.float32)
    return out


def _pyr_down_wrapped(img: FloatImage) -> FloatImage:
    """``cv2.pyrDown`` that treats X as periodic (the pyramid must wrap like level 0)."""
    pad = 4
    padded = np.concatenate([img[:, -pad:], img, img[:, :pad]], axis=1)
    down = cv2.pyrDown(padded, borderType=cv2.BORDER_REFLECT101)
    return np.ascontiguousarray(down[:, pad // 2 : pad // 2 + img.shape[1] // 2])


@functools.lru_cache(maxsize=4)
def road_texture(seed: int, style: TextureStyle, y0_m: float, y1_m: float) -> RoadTexture:
    """Build the road texture of ``seed`` covering ``y0_m <= Y < y1_m`` (cached for reuse)."""
    res = RESOLUTION_M
    rows = math.ceil((y1_m - y0_m) / res / 8.0) * 8
    cols = round(PERIOD_M / res)
    rng = np.random.default_rng([seed, 1])
    base = _low_texture(rng, rows, cols) if style is TextureStyle.LOW_TEXTURE else None
    if base is None:
        base = _asphalt(rng, rows, cols, y0_m)
    levels = [base]
    for _ in range(1, PYRAMID_LEVELS):
        levels.append(_pyr_down_wrapped(levels[-1]))
    for level in levels:
        level.setflags(write=False)
    return RoadTexture(tuple(levels), res, PERIOD_M, y0_m, style)
