"""A still camera over a busy road, from real footage: real texture crossing a held frame.

The simulator's traffic is flat-shaded quads; a real road's is not. Here the background is
one real frame held still (with the sensor noise a live camera never lacks, and optionally
an idling shake), and the movers are patches of real texture (cars, road, trees: real
gradients and corners) cut from other frames of real clips, each with a soft alpha edge,
crossing the image left to right or right to left at a steady sub-pixel speed. The camera
stands throughout: every frame is ``static`` (no shake) or ``vibration`` (a shake), so
whatever the detector calls ``moving`` is the traffic misread as the truck.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from zsd_replay.errors import ConfigError

__all__ = [
    "Mover",
    "TrafficFrame",
    "TrafficPlan",
    "TrafficSpec",
    "compose_traffic",
    "plan_traffic",
    "render_traffic",
]

U8Array = npt.NDArray[np.uint8]
F32Array = npt.NDArray[np.float32]
F64Array = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

# Frames drawn before the clip starts so that it opens with traffic already in view, as
# a camera switched on over a busy road does (a crossing at 2 px a frame takes longer).
_PREROLL = 150
_SPAWN_CHANCE = 0.3  # a mover tries to enter on about one frame in three
# A patch as flat as the sky or bare asphalt is no test of the detector: drawn again
# unless this share of its pixels has a gradient (3x3 Sobel magnitude over 20, 2.5 grey
# levels a px); about half the boxes cut from the shared clips have.
_TEXTURED_SHARE = 0.3
_TRIES = 40


@dataclass(frozen=True, slots=True)
class TrafficSpec:
    """What :func:`plan_traffic` draws; every random choice comes from ``seed``."""

    frames: int = 250
    fps: float = 25.0
    shake_px: float = 0.0
    """Peak of the idling shake along each axis, px (0: none, the truck's engine off)."""
    shake_hz: tuple[float, float] = (8.0, 15.0)
    cover: float = 0.33
    """The most of the image the movers cover at once (their boxes' areas summed)."""
    noise_std: float = 1.5
    """Per-frame sensor noise, grey levels per pixel and channel."""
    width: tuple[float, float] = (0.10, 0.35)
    """A mover's width as a share of the image's."""
    aspect: tuple[float, float] = (1.2, 2.5)
    """A mover's width over its height: a vehicle seen from the side."""
    speed_px: tuple[float, float] = (2.0, 40.0)
    """A mover's speed, px a frame (5-60 km/h some 10-30 m away)."""
    max_movers: int | None = None
    """The most movers in view at once; None: one per tenth of ``cover``, at least 2."""
    seed: int = 0

    def check(self) -> None:
        """Raise :class:`ConfigError` naming the first value out of its range."""
        if self.frames < 1:
            raise ConfigError(f"traffic frames={self.frames!r}: need at least 1")
        if not self.fps > 0:
            raise ConfigError(f"traffic fps={self.fps!r}: need more than 0")
        if not 0.0 <= self.shake_px <= 5.0:
            raise ConfigError(f"traffic shake_px={self.shake_px!r}: need 0 to 5 px")
        if not 0.0 <= self.cover <= 0.9:
            raise ConfigError(f"traffic cover={self.cover!r}: need 0 to 0.9 of the image")
        if not 0.0 <= self.noise_std <= 20.0:
            raise ConfigError(f"traffic noise_std={self.noise_std!r}: need 0 to 20 levels")
        for name, (lo, hi), top in (
            ("width", self.width, 1.0),
            ("aspect", self.aspect, 10.0),
            ("speed_px", self.speed_px, 500.0),
            # over half the frame rate a shake aliases, as a real camera sees it too
            ("shake_hz", self.shake_hz, 100.0),
        ):
            if not 0.0 < lo <= hi <= top:
                raise ConfigError(
                    f"traffic {name}=({lo!r}, {hi!r}): need 0 < low <= high <= {top:g}"
                )
        if self.max_movers is not None and self.max_movers < 0:
            raise ConfigError(f"traffic max_movers={self.max_movers!r}: need 0 or more")


@dataclass(frozen=True, slots=True)
class Mover:
    """One patch of real texture crossing the image at a steady speed."""

    patch: F32Array
    """BGR, float, premultiplied by ``alpha``."""
    alpha: F32Array
    top: float
    start_left: float
    """The patch's left edge on frame ``start`` (just outside the image)."""
    speed: float
    """px a frame, + left to right."""
    start: int

    def left(self, frame: int) -> float:
        """The patch's left edge on ``frame`` (sub-pixel)."""
        return self.start_left + self.speed * (frame - self.start)

    def in_view(self, frame: int, width: int) -> bool:
        """Whether any of the patch lies in an image ``width`` px wide on ``frame``."""
        left = self.left(frame)
        return left < width and left + self.patch.shape[1] > 0


@dataclass(frozen=True, slots=True)
class TrafficPlan:
    """The background, the movers and the shake of a clip: all :func:`render_traffic` needs."""

    background: U8Array
    movers: tuple[Mover, ...]
    shake: F64Array
    """Per frame, the image's (dx, dy) offset, px."""
    spec: TrafficSpec

    @property
    def state(self) -> str:
        """The ground truth of every frame: the camera stands."""
        return "vibration" if self.spec.shake_px > 0 else "static"


@dataclass(frozen=True, slots=True)
class TrafficFrame:
    """One rendered frame and what lies in it."""

    image: U8Array
    state: str
    covered: float
    """The share of the image under movers (their alpha over one half)."""
    movers: int
    """How many movers are in view."""
    touched: BoolArray
    """The pixels any mover touches (alpha above 0), before the shake."""


def _soft_alpha(h: int, w: int) -> F32Array:
    """1 inside, ramping to 0 over the outer 6 % of the patch (at least 2 px)."""
    feather = max(2.0, 0.06 * min(h, w))
    y = np.minimum(np.arange(h) + 0.5, h - np.arange(h) - 0.5)
    x = np.minimum(np.arange(w) + 0.5, w - np.arange(w) - 0.5)
    edge = np.minimum(y[:, None], x[None, :])
    return np.asarray(np.clip(edge / feather, 0.0, 1.0), np.float32)


def _cut_patch(
    donors: Sequence[U8Array], h: int, w: int, out_width: int, rng: np.random.Generator
) -> F32Array:
    """A ``h`` x ``w`` BGR patch of real texture from a random place of a random donor."""
    best: tuple[float, F32Array] | None = None
    for _ in range(_TRIES):
        donor = donors[int(rng.integers(len(donors)))]
        dh, dw = donor.shape[:2]
        # Cut at about the output's scale (the donors may be larger or smaller), zoomed a
        # little either way so that a mover is not a copy of the background's own pixels.
        scale = dw / out_width * float(rng.uniform(0.7, 1.4))
        ch, cw = min(dh, max(4, round(h * scale))), min(dw, max(4, round(w * scale)))
        top = int(rng.integers(int(0.15 * (dh - ch)), dh - ch + 1))
        left = int(rng.integers(0, dw - cw + 1))
        cut = donor[top : top + ch, left : left + cw]
        patch = cv2.resize(cut, (w, h), interpolation=cv2.INTER_AREA).astype(np.float32)
        grey = cv2.cvtColor(patch, cv2.COLOR_BGR2GRAY)
        mag = np.hypot(cv2.Sobel(grey, cv2.CV_32F, 1, 0), cv2.Sobel(grey, cv2.CV_32F, 0, 1))
        share = float(np.mean(mag > 20.0))
        if share >= _TEXTURED_SHARE:
            return np.asarray(patch, np.float32)
        if best is None or share > best[0]:
            best = (share, np.asarray(patch, np.float32))
    assert best is not None
    return best[1]


def _coverage(mover: Mover, frames: int, width: int, height: int) -> F64Array:
    """Per frame from ``-_PREROLL``, the share of the image the mover's box covers."""
    ph, pw = mover.alpha.shape
    idx = np.arange(-_PREROLL, frames)
    left = mover.start_left + mover.speed * (idx - mover.start)
    seen_w = np.clip(np.minimum(left + pw, width) - np.maximum(left, 0.0), 0.0, None)
    seen_h = max(0.0, min(mover.top + ph, height) - max(mover.top, 0.0))
    return np.asarray(seen_w * seen_h / (width * height), np.float64)


def plan_traffic(
    source: Sequence[U8Array], donors: Sequence[U8Array], spec: TrafficSpec
) -> TrafficPlan:
    """Draw a clip: a background frame of ``source``, movers cut from the other frames.

    ``donors``: frames of other real clips to cut movers from too (any size). A mover
    enters at one edge and leaves at the other; a new one enters only while every frame
    it will be seen on stays within ``spec.cover`` and the most movers at once. The same
    frames and spec give the same plan.
    """
    spec.check()
    if not source:
        raise ConfigError("traffic: the source clip has no frames")
    rng = np.random.default_rng([spec.seed, 0])
    pick = int(rng.integers(len(source)))
    background = np.ascontiguousarray(source[pick], np.uint8)
    height, width = background.shape[:2]
    pool = [f for i, f in enumerate(source) if i != pick] + list(donors)
    if not pool:
        pool = [background]
    most = spec.max_movers
    if most is None:
        most = max(2, math.ceil(spec.cover / 0.1 - 1e-9))
    span = _PREROLL + spec.frames
    covered = np.zeros(span, np.float64)
    count = np.zeros(span, np.int64)
    movers: list[Mover] = []
    for t in range(-_PREROLL, spec.frames):
        if spec.cover <= 0 or most == 0 or rng.random() >= _SPAWN_CHANCE:
            continue
        # Widths lean to the large end (density rising linearly): a near car covers much,
        # a far one little, and "a third of the image" is made of near cars.
        lo, hi = spec.width
        w = max(8, round(width * (lo + (hi - lo) * math.sqrt(float(rng.random())))))
        h = min(height, max(6, round(w / rng.uniform(*spec.aspect))))
        speed = float(rng.uniform(*spec.speed_px)) * (1.0 if rng.random() < 0.5 else -1.0)
        top = float(rng.uniform(0.15 * (height - h), height - h))
        start_left = -float(w) if speed > 0 else float(width)
        alpha = _soft_alpha(h, w)
        patch = _cut_patch(pool, h, w, width, rng)
        mover = Mover(patch * alpha[..., None], alpha, top, start_left, speed, t)
        cov = _coverage(mover, spec.frames, width, height)
        seen = cov > 0
        if np.any(covered[seen] + cov[seen] > spec.cover) or np.any(count[seen] + 1 > most):
            continue
        covered += cov
        count += seen
        movers.append(mover)
    # Far (small) movers first, so a near one passes in front of them.
    movers.sort(key=lambda m: m.alpha.size)
    shake = np.zeros((spec.frames, 2), np.float64)
    if spec.shake_px > 0:
        t_s = np.arange(spec.frames) / spec.fps
        for axis in range(2):
            hz = float(rng.uniform(*spec.shake_hz))
            amp = spec.shake_px * float(rng.uniform(0.5, 1.0))
            phase = float(rng.uniform(0.0, 2 * math.pi))
            shake[:, axis] = amp * np.sin(2 * math.pi * hz * t_s + phase)
    return TrafficPlan(background, tuple(movers), shake, spec)


def _place(canvas: F32Array, cover: F32Array, mover: Mover, left: float) -> None:
    """Composite ``mover`` with its left edge at ``left`` (sub-pixel) into ``canvas``."""
    height, width = canvas.shape[:2]
    ph, pw = mover.alpha.shape
    x0, x1 = max(0, math.floor(left)), min(width, math.ceil(left + pw) + 1)
    y0, y1 = max(0, math.floor(mover.top)), min(height, math.ceil(mover.top + ph) + 1)
    if x1 <= x0 or y1 <= y0:
        return
    shift = np.array([[1.0, 0.0, left - x0], [0.0, 1.0, mover.top - y0]], np.float64)
    size = (x1 - x0, y1 - y0)
    flags = cv2.INTER_LINEAR
    a = cv2.warpAffine(mover.alpha, shift, size, flags=flags, borderMode=cv2.BORDER_CONSTANT)
    p = cv2.warpAffine(mover.patch, shift, size, flags=flags, borderMode=cv2.BORDER_CONSTANT)
    region = canvas[y0:y1, x0:x1]
    region *= 1.0 - a[..., None]
    region += p
    cover[y0:y1, x0:x1] = 1.0 - (1.0 - cover[y0:y1, x0:x1]) * (1.0 - a)


def render_traffic(plan: TrafficPlan) -> Iterator[TrafficFrame]:
    """The clip's frames: the movers over the background, then the shake, then the noise."""
    spec = plan.spec
    height, width = plan.background.shape[:2]
    base = plan.background.astype(np.float32)
    noise = np.random.default_rng([spec.seed, 1])
    for i in range(spec.frames):
        canvas = base.copy()
        cover = np.zeros((height, width), np.float32)
        seen = 0
        for mover in plan.movers:
            if mover.in_view(i, width):
                seen += 1
                _place(canvas, cover, mover, mover.left(i))
        dx, dy = plan.shake[i]
        if dx or dy:
            # The whole image shakes, movers too: the camera moves, not the world.
            shift = np.array([[1.0, 0.0, dx], [0.0, 1.0, dy]], np.float64)
            canvas = np.asarray(
                cv2.warpAffine(
                    canvas, shift, (width, height), flags=cv2.INTER_LINEAR,
                    borderMode=cv2.BORDER_REFLECT101,
                ),
                np.float32,
            )  # fmt: skip
        if spec.noise_std > 0:
            canvas += noise.standard_normal(canvas.shape, np.float32) * np.float32(spec.noise_std)
        yield TrafficFrame(
            image=np.clip(canvas + 0.5, 0, 255).astype(np.uint8),
            state=plan.state,
            covered=float(np.mean(cover > 0.5)),
            movers=seen,
            touched=cover > 0,
        )


def compose_traffic(
    source: Sequence[U8Array], donors: Sequence[U8Array], spec: TrafficSpec
) -> Iterator[TrafficFrame]:
    """:func:`render_traffic` of :func:`plan_traffic`: the clip's frames from real footage."""
    return render_traffic(plan_traffic(source, donors, spec))
