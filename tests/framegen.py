"""Generated frames with known motion, for the detector's tests."""

from __future__ import annotations

from collections.abc import Callable, Iterator

import cv2
import numpy as np
import numpy.typing as npt

U8 = npt.NDArray[np.uint8]


def texture(height: int, width: int, *, seed: int = 0) -> npt.NDArray[np.float32]:
    """A multi-scale random texture in 0..255 (float)."""
    rng = np.random.default_rng(seed)
    tex = np.zeros((height, width), np.float32)
    for s in (2, 4, 8, 16, 32):
        n = rng.normal(0.0, 1.0, (height // s + 2, width // s + 2)).astype(np.float32)
        up = cv2.resize(n, (width + 2 * s, height + 2 * s), interpolation=cv2.INTER_CUBIC)
        tex += up[:height, :width] * s**0.5
    return (tex - tex.min()) / (tex.max() - tex.min()) * 255.0


def shifted(
    tex: npt.NDArray[np.float32], dx: float, dy: float, size: tuple[int, int], margin: int = 64
) -> npt.NDArray[np.float32]:
    """The window of ``tex`` at (margin, margin) moved by (dx, dy) px, sub-pixel exact."""
    w, h = size
    m = np.array([[1.0, 0.0, dx - margin], [0.0, 1.0, dy - margin]], np.float32)
    return cv2.warpAffine(tex, m, (w, h), flags=cv2.INTER_CUBIC, borderMode=cv2.BORDER_REFLECT)


def quantize(img: npt.NDArray[np.float32], rng: np.random.Generator, noise: float) -> U8:
    """Add sensor noise and quantize to 8 bits."""
    return np.clip(img + rng.normal(0.0, noise, img.shape), 0, 255).astype(np.uint8)


def shifted_pair(
    tex: npt.NDArray[np.float32],
    dx: float,
    dy: float,
    size: tuple[int, int],
    *,
    margin: int = 80,
    noise: float = 0.5,
    seed: int = 7,
) -> tuple[U8, U8]:
    """Two 8-bit frames of ``tex``, the second shifted by (dx, dy) px, each with sensor noise."""
    rng = np.random.default_rng(seed)
    a = quantize(shifted(tex, 0.0, 0.0, size, margin), rng, noise)
    b = quantize(shifted(tex, dx, dy, size, margin), rng, noise)
    return a, b


def clip(
    motion: Callable[[int], tuple[float, float]],
    *,
    frames: int = 14,
    size: tuple[int, int] = (352, 288),
    noise: float = 1.0,
    seed: int = 0,
    overlay: Callable[[int, npt.NDArray[np.float32]], None] | None = None,
) -> Iterator[U8]:
    """Frames of a texture following ``motion(i) -> (dx, dy)``; ``overlay`` may paint on them."""
    w, h = size
    margin = 64 + int(max(abs(v) for i in range(frames) for v in motion(i)))
    tex = texture(h + 2 * margin, w + 2 * margin, seed=seed)
    rng = np.random.default_rng(seed + 1)
    for i in range(frames):
        dx, dy = motion(i)
        img = shifted(tex, dx, dy, size, margin)
        if overlay is not None:
            overlay(i, img)
        yield quantize(img, rng, noise)
