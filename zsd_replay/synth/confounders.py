"""Things that fool a motion detector, each switchable by name and seeded: drawn into frames."""

from __future__ import annotations

import datetime as dt
import enum
import math
import statistics
from collections.abc import Iterable
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from zsd_replay.errors import ConfigError

__all__ = [
    "CAMERA_FAULTS",
    "CAN_FAULTS",
    "CLASSIC_CONFOUNDERS",
    "Confounder",
    "ConfounderRenderer",
    "Fault",
    "SensorModel",
    "parse_confounders",
    "parse_faults",
]

FloatImage = npt.NDArray[np.float32]
U8Image = npt.NDArray[np.uint8]

# The OSD clock starts here: a fixed date keeps frames independent of the wall clock.
OSD_EPOCH = dt.datetime(2026, 3, 2, 7, 45, 0)
JPEG_QUALITY = 20


class Confounder(str, enum.Enum):
    """A confounder's name."""

    PEDESTRIANS = "pedestrians"
    VEHICLES = "vehicles"
    BODY = "body"
    OSD = "osd"
    JPEG = "jpeg"
    FLICKER = "flicker"
    LIGHT_CHANGE = "light_change"
    NIGHT = "night"
    RAIN = "rain"
    LOW_TEXTURE = "low_texture"
    # Objects in the world at their own depth (zsd_replay.synth.props); after the others so
    # that every earlier confounder keeps its seeded stream.
    DEPTH = "depth"  # kerbs, bollards, poles, parked vehicles, vegetation, building fronts
    TRAFFIC = "traffic"  # cars, vans, trucks and buses passing at 5-60 km/h, either way
    CYCLISTS = "cyclists"  # cyclists passing at 10-25 km/h
    CROWD = "crowd"  # groups of pedestrians walking along or across the road
    GLARE = "glare"  # a low sun near the heading: its disc, veil and lens flare


CLASSIC_CONFOUNDERS = (
    Confounder.PEDESTRIANS,
    Confounder.VEHICLES,
    Confounder.BODY,
    Confounder.OSD,
    Confounder.JPEG,
    Confounder.FLICKER,
    Confounder.LIGHT_CHANGE,
    Confounder.NIGHT,
    Confounder.RAIN,
    Confounder.LOW_TEXTURE,
)
"""The confounders drawn into the image (the benchmark set walks these, as it always has)."""


def parse_confounders(names: Iterable[str | Confounder]) -> tuple[Confounder, ...]:
    """Return unique confounders in declaration order; ``ConfigError`` on an unknown name."""
    chosen: set[Confounder] = set()
    for name in names:
        try:
            chosen.add(Confounder(name))
        except ValueError as err:
            known = ", ".join(repr(c.value) for c in Confounder)
            raise ConfigError(f"confounder {name!r} is unknown: expected one of {known}") from err
    return tuple(c for c in Confounder if c in chosen)


class Fault(str, enum.Enum):
    """A fault of the camera or the bus: what the system must survive, not what fools it.

    Kept apart from :class:`Confounder` so that the benchmark set, which walks every
    confounder, stays as it was; ``synth-set --faults`` walks these.
    """

    FROZEN = "frozen"  # the capture hangs on the first frame: every frame repeats it
    FROZEN_HALF = "frozen_half"  # ... halfway through: the last frame repeats from there
    # ... halfway through, cycling through its ring of 4 buffers (V4L2's usual count): no
    # frame equals the one before, and each window starts and ends on the same picture
    FROZEN_RING = "frozen_ring"
    DROPPED_FRAMES = "dropped_frames"  # one frame lost at a third, three at two thirds
    DUPLICATED_FRAMES = "duplicated_frames"  # a buffer handed out twice, at a third and 2/3
    TIME_JUMP = "time_jump"  # the camera clock steps 0.5 s forward halfway
    LENS_COVERED = "lens_covered"  # covered (a hand, a cap, mud) from a third to 2/3
    CAN_SILENCE = "can_silence"  # no speed message at all from 0.4 to 0.7 of the clip
    CAN_STUCK = "can_stuck"  # every speed source repeats its value at 0.3 of the clip
    CCVS1_NOT_AVAILABLE = "ccvs1_not_available"  # CCVS1 sends 0xFFFF from 0.3 to 0.7
    AEBS_HELD_LAUNCH = "aebs_held_launch"  # a demand from standing held across the launch
    OBD2_SLOW = "obd2_slow"  # no CCVS1; OBD-II speed polled once a second


CAMERA_FAULTS = frozenset(
    {
        Fault.FROZEN,
        Fault.FROZEN_HALF,
        Fault.FROZEN_RING,
        Fault.DROPPED_FRAMES,
        Fault.DUPLICATED_FRAMES,
        Fault.TIME_JUMP,
        Fault.LENS_COVERED,
    }
)
"""Faults of the picture or its timing: the detector's health check must see them."""
CAN_FAULTS = frozenset(set(Fault) - CAMERA_FAULTS)
"""Faults of the vehicle bus: the gate's speed rule must see them."""


def parse_faults(names: Iterable[str | Fault]) -> tuple[Fault, ...]:
    """Return unique faults in declaration order; ``ConfigError`` on an unknown name."""
    chosen: set[Fault] = set()
    for name in names:
        try:
            chosen.add(Fault(name))
        except ValueError as err:
            known = ", ".join(repr(f.value) for f in Fault)
            raise ConfigError(f"fault {name!r} is unknown: expected one of {known}") from err
    return tuple(f for f in Fault if f in chosen)


def _gaussian_lut() -> npt.NDArray[np.float32]:
    """256 equiprobable quantiles of N(0, 1), rescaled to unit variance: a byte becomes noise."""
    nd = statistics.NormalDist()
    q = np.array([nd.inv_cdf((k + 0.5) / 256.0) for k in range(256)], np.float64)
    out: npt.NDArray[np.float32] = (q / q.std()).astype(np.float32)
    return out


_LUT = _gaussian_lut()


@dataclass(frozen=True, slots=True)
class SensorModel:
    """Sensor noise: variance ``read**2 + shot * signal`` (DN), then analog ``gain``."""

    read_noise: float = 0.8
    shot_noise: float = 0.012
    gain: float = 1.0

    def apply(self, img: FloatImage, rng: np.random.Generator) -> FloatImage:
        """Add signal-dependent luminance noise to a grey or BGR float image, then the gain."""
        h, w = img.shape[:2]
        codes = np.frombuffer(rng.bytes(h * w), np.uint8).reshape(h, w)
        noise = cv2.LUT(codes, _LUT)
        luma = img if img.ndim == 2 else cv2.extractChannel(img, 1)
        variance = cv2.max(luma, 0.0)
        cv2.scaleAdd(
            variance, self.shot_noise, np.full_like(variance, self.read_noise**2), variance
        )
        noise = cv2.multiply(noise, cv2.sqrt(variance))
        if img.ndim == 3:
            noise = cv2.cvtColor(noise, cv2.COLOR_GRAY2BGR)
        out = cv2.add(img, noise)
        if self.gain != 1.0:
            out = cv2.multiply(out, self.gain)
        return np.asarray(out, np.float32)


@dataclass(frozen=True, slots=True)
class _Walker:
    x0: float
    speed: float  # px/s, signed
    foot_y: float
    height: int
    gait_hz: float
    phase: float
    shirt: tuple[float, float, float]
    trousers: tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class _Pass:
    t0: float
    period: float
    speed: float  # px/s, signed
    y: int


# Confounders that put colour into the frame; without them the frame is rendered grey and tinted
# only when it is quantized, a third of the work.
COLOURED = frozenset({Confounder.PEDESTRIANS, Confounder.VEHICLES, Confounder.BODY})


class ConfounderRenderer:
    """Seeded state of every enabled confounder for one clip, and the code that draws them."""

    def __init__(
        self,
        enabled: Iterable[Confounder],
        size: tuple[int, int],
        *,
        seed: int,
        seconds: float,
    ) -> None:
        """Draw every confounder's parameters from its own seeded stream."""
        self.enabled = frozenset(enabled)
        self.size = size
        self.seed = seed
        self.seconds = seconds
        w, h = size
        stream = {c: np.random.default_rng([seed, 10 + i]) for i, c in enumerate(Confounder)}

        rng = stream[Confounder.PEDESTRIANS]
        self.walkers: list[_Walker] = []
        for _ in range(int(rng.integers(1, 3))):
            foot = float(rng.uniform(0.45, 0.95)) * h
            height = int((0.25 + 0.35 * foot / h) * h)
            self.walkers.append(
                _Walker(
                    x0=float(rng.uniform(0.2, 0.8) * w),
                    speed=float(rng.choice([-1.0, 1.0]) * rng.uniform(0.08, 0.2) * w),
                    foot_y=foot,
                    height=height,
                    gait_hz=float(rng.uniform(1.6, 2.2)),
                    phase=float(rng.uniform(0.0, 2 * math.pi)),
                    shirt=tuple(float(c) for c in rng.uniform(30, 220, 3)),  # type: ignore[arg-type]
                    trousers=tuple(float(c) for c in rng.uniform(20, 120, 3)),  # type: ignore[arg-type]
                )
            )
        self._walker_noise = [
            rng.normal(1.0, 0.12, (wk.height + 4, wk.height // 2 + 4)).astype(np.float32)
            for wk in self.walkers
        ]

        rng = stream[Confounder.VEHICLES]
        self.car_w, self.car_h = int(0.6 * w), int(0.3 * h)
        car_speed = float(rng.choice([-1.0, 1.0]) * rng.uniform(0.9, 1.6) * w)
        crossing_s = (w + self.car_w) / abs(car_speed)
        self.car_pass = _Pass(
            # The first car is already entering at t = 0, so even a short clip shows one.
            t0=-float(rng.uniform(0.2, 0.4)) * crossing_s,
            period=float(rng.uniform(3.0, 5.0)),
            speed=car_speed,
            y=int(rng.uniform(0.05, 0.2) * h),
        )
        self.car_sprite, self.car_alpha = self._car_sprite(rng)

        rng = stream[Confounder.BODY]
        self.body_sprite, self.body_alpha = self._body_sprite(rng)

        rng = stream[Confounder.FLICKER]
        self.flicker = (
            float(rng.uniform(0.04, 0.1)),
            float(rng.uniform(1.0, 6.0)),
            float(rng.uniform(0.0, 2 * math.pi)),
        )
        rng = stream[Confounder.LIGHT_CHANGE]
        self.light_jump_s = float(rng.uniform(0.35, 0.65) * seconds)
        self.light_jump_gain = float(rng.choice([0.5, 1.8]))
        self.light_recovery_s = float(rng.uniform(0.8, 1.5))

        yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
        r2 = ((xx - w / 2) / (w / 2)) ** 2 + ((yy - h / 2) / (h / 2)) ** 2
        self.vignette = (1.0 - 0.35 * r2).astype(np.float32)[:, :, None]

        rng = stream[Confounder.RAIN]
        n_drops = int(rng.integers(6, 12))
        self.drops = [
            (
                float(rng.uniform(0, w)),
                float(rng.uniform(0, h)),
                float(rng.uniform(0.02, 0.06) * w),
                float(rng.uniform(0.0, 0.05) * h),  # slide px/s
            )
            for _ in range(n_drops)
        ]

    # -- sprites ------------------------------------------------------------------------------

    def _car_sprite(self, rng: np.random.Generator) -> tuple[FloatImage, FloatImage]:
        cw, ch = self.car_w, self.car_h
        color = rng.uniform(30, 220, 3)
        img = np.empty((ch, cw, 3), np.float32)
        img[:] = color
        img *= rng.normal(1.0, 0.04, (ch, cw, 1)).astype(np.float32)
        alpha = np.zeros((ch, cw), np.float32)
        r = max(2, ch // 6)
        cv2.rectangle(alpha, (r, 0), (cw - r, ch - r), 1.0, -1)
        cv2.rectangle(alpha, (0, ch // 3), (cw - 1, ch - r), 1.0, -1)
        # Windows: a dark band with a reflection gradient, split by pillars.
        wy0, wy1 = int(0.05 * ch), int(0.38 * ch)
        grad = np.linspace(40, 90, cw - 2 * r, dtype=np.float32)[None, :, None]
        img[wy0:wy1, r : cw - r] = grad
        for x in np.linspace(r, cw - r, 4).astype(int):
            cv2.line(img, (int(x), wy0), (int(x), wy1), color.tolist(), max(2, cw // 60))
        cv2.line(img, (cw // 2, ch // 3), (cw // 2, ch - r), (20.0, 20.0, 20.0), 2)
        for x in (int(0.2 * cw), int(0.8 * cw)):
            cv2.circle(alpha, (x, ch - r), r + 2, 1.0, -1)
            cv2.circle(img, (x, ch - r), r + 2, (15.0, 15.0, 15.0), -1)
            cv2.circle(img, (x, ch - r), r // 2, (150.0, 150.0, 150.0), -1)
        cv2.rectangle(
            img,
            (int(0.02 * cw), int(0.5 * ch)),
            (int(0.07 * cw), int(0.6 * ch)),
            (40.0, 60.0, 230.0),
            -1,
        )
        alpha = np.asarray(cv2.GaussianBlur(alpha, (3, 3), 0), np.float32)
        return img, alpha[:, :, None]

    def _body_sprite(self, rng: np.random.Generator) -> tuple[FloatImage, FloatImage]:
        w, h = self.size
        alpha = np.zeros((h, w), np.float32)
        poly = np.array(
            [[0, int(0.62 * h)], [int(0.10 * w), int(0.7 * h)], [int(0.13 * w), h - 1], [0, h - 1]],
            np.int32,
        )
        cv2.fillPoly(alpha, [poly], 1.0)
        cv2.line(alpha, (0, int(0.5 * h)), (int(0.1 * w), int(0.58 * h)), 1.0, max(3, w // 60))
        self.body_origin = (0, int(0.45 * h))
        tone = float(rng.uniform(50, 110))
        img = np.empty((h, w, 3), np.float32)
        img[:] = np.linspace(tone * 1.4, tone * 0.7, h, dtype=np.float32)[:, None, None]
        for y in range(int(0.66 * h), h, max(4, h // 25)):
            cv2.circle(img, (int(0.04 * w), y), max(1, w // 200), (200.0, 200.0, 200.0), -1)
        cv2.line(img, (int(0.07 * w), int(0.7 * h)), (int(0.09 * w), h - 1), (25.0, 25.0, 25.0), 2)
        cv2.rectangle(
            img,
            (int(0.01 * w), int(0.9 * h)),
            (int(0.05 * w), int(0.93 * h)),
            (0.0, 110.0, 240.0),
            -1,
        )
        x0, y0 = self.body_origin
        x1 = int(0.16 * w)
        alpha = np.asarray(cv2.GaussianBlur(alpha, (3, 3), 0), np.float32)
        return np.ascontiguousarray(img[y0:, x0:x1]), np.ascontiguousarray(alpha[y0:, x0:x1, None])

    # -- activity (cheap, without rendering) --------------------------------------------------

    def _walker_x(self, wk: _Walker, t_s: float) -> float:
        w = self.size[0]
        span = w + wk.height
        return (wk.x0 + wk.speed * t_s + wk.height / 2) % span - wk.height / 2

    def _car_x(self, t_s: float) -> float | None:
        p = self.car_pass
        w = self.size[0]
        since = t_s - p.t0
        if since < 0:
            return None
        since = since % p.period
        x = -self.car_w + abs(p.speed) * since
        if x >= w:
            return None
        return x if p.speed > 0 else w - self.car_w - x

    def _light_gain(self, t_s: float) -> float:
        if t_s < self.light_jump_s:
            return 1.0
        decay = math.exp(-(t_s - self.light_jump_s) / self.light_recovery_s)
        # Auto-exposure brings the brightness most of the way back.
        return 1.0 + (self.light_jump_gain - 1.0) * (0.3 + 0.7 * decay)

    def active(self, t_s: float) -> tuple[Confounder, ...]:
        """Return the enabled confounders that affect the frame at ``t_s``."""
        out: list[Confounder] = []
        for c in Confounder:
            if c not in self.enabled:
                continue
            if c is Confounder.VEHICLES and self._car_x(t_s) is None:
                continue
            if c is Confounder.LIGHT_CHANGE and t_s < self.light_jump_s:
                continue
            out.append(c)
        return tuple(out)

    # -- drawing ------------------------------------------------------------------------------

    @staticmethod
    def _blend(img: FloatImage, sprite: FloatImage, alpha: FloatImage, x: int, y: int) -> None:
        h, w = img.shape[:2]
        sh, sw = sprite.shape[:2]
        x0, y0 = max(0, x), max(0, y)
        x1, y1 = min(w, x + sw), min(h, y + sh)
        if x1 <= x0 or y1 <= y0:
            return
        s = sprite[y0 - y : y1 - y, x0 - x : x1 - x]
        a = alpha[y0 - y : y1 - y, x0 - x : x1 - x]
        region = img[y0:y1, x0:x1]
        region += a * (s - region)

    def _draw_walker(self, img: FloatImage, k: int, t_s: float) -> None:
        wk = self.walkers[k]
        hh = wk.height
        ww = hh // 2
        canvas = np.zeros((hh + 4, ww + 4, 3), np.float32)
        alpha = np.zeros((hh + 4, ww + 4), np.float32)
        cx = ww // 2 + 2
        swing = math.sin(2 * math.pi * wk.gait_hz * t_s + wk.phase)
        hip = (cx, int(0.55 * hh))
        leg = int(0.45 * hh)
        thick = max(2, hh // 12)
        for sgn in (1.0, -1.0):
            a = 0.4 * swing * sgn
            foot = (int(cx + leg * math.sin(a)), int(hip[1] + leg * math.cos(a)))
            cv2.line(canvas, hip, foot, wk.trousers, thick)
            cv2.line(alpha, hip, foot, 1.0, thick)
            arm_a = -0.35 * swing * sgn
            shoulder = (cx, int(0.22 * hh))
            hand = (
                int(cx + 0.3 * hh * math.sin(arm_a)),
                int(shoulder[1] + 0.3 * hh * math.cos(arm_a)),
            )
            cv2.line(canvas, shoulder, hand, wk.shirt, max(2, thick - 1))
            cv2.line(alpha, shoulder, hand, 1.0, max(2, thick - 1))
        axes = (max(2, int(0.16 * hh)), int(0.2 * hh))
        cv2.ellipse(canvas, (cx, int(0.38 * hh)), axes, 0, 0, 360, wk.shirt, -1)
        cv2.ellipse(alpha, (cx, int(0.38 * hh)), axes, 0, 0, 360, 1.0, -1)
        head = (cx, int(0.1 * hh))
        cv2.circle(canvas, head, max(2, int(0.08 * hh)), (90.0, 120.0, 170.0), -1)
        cv2.circle(alpha, head, max(2, int(0.08 * hh)), 1.0, -1)
        canvas *= self._walker_noise[k][:, :, None]
        x = round(self._walker_x(wk, t_s)) - cx
        y = round(wk.foot_y) - hh
        self._blend(img, canvas, alpha[:, :, None], x, y)

    def occlude(self, img: FloatImage, t_s: float) -> None:
        """Draw the objects in the world: vehicles, pedestrians and the truck's own body."""
        if Confounder.VEHICLES in self.enabled:
            x = self._car_x(t_s)
            if x is not None:
                self._blend(img, self.car_sprite, self.car_alpha, round(x), self.car_pass.y)
        if Confounder.PEDESTRIANS in self.enabled:
            for k in range(len(self.walkers)):
                self._draw_walker(img, k, t_s)
        if Confounder.BODY in self.enabled:
            self._blend(img, self.body_sprite, self.body_alpha, *self.body_origin)

    def illuminate(self, img: FloatImage, t_s: float, rng: np.random.Generator) -> None:
        """Scene light and exposure: night darkness, flicker, a sudden exposure jump."""
        gain = 1.0
        if Confounder.FLICKER in self.enabled:
            amp, freq, phase = self.flicker
            gain *= 1.0 + amp * math.sin(2 * math.pi * freq * t_s + phase)
            gain *= 1.0 + float(rng.normal(0.0, 0.01))
        if Confounder.LIGHT_CHANGE in self.enabled:
            gain *= self._light_gain(t_s)
        if Confounder.NIGHT in self.enabled:
            vignette = self.vignette if img.ndim == 3 else self.vignette[:, :, 0]
            img *= vignette * (0.14 * gain)
        elif gain != 1.0:
            img *= gain

    def rain(self, img: FloatImage, t_s: float, rng: np.random.Generator) -> None:
        """Lens drops (blurred, inverted blobs) and falling streaks, on a greyer wet scene."""
        if Confounder.RAIN not in self.enabled:
            return
        h, w = img.shape[:2]
        img *= 0.85
        img += 0.15 * float(img.mean())
        for x, y, r, slide in self.drops:
            cy = (y + slide * t_s) % (h + 2 * r) - r
            x0, y0 = int(x - r), int(cy - r)
            size = int(2 * r)
            xa, ya, xb, yb = max(0, x0), max(0, y0), min(w, x0 + size), min(h, y0 + size)
            if xb - xa < 4 or yb - ya < 4:
                continue
            crop = img[ya:yb, xa:xb]
            lens = cv2.GaussianBlur(cv2.flip(crop, -1), (0, 0), max(1.0, r / 4)) * 1.08
            yy, xx = np.mgrid[ya:yb, xa:xb].astype(np.float32)
            d2 = ((xx - x) ** 2 + (yy - cy) ** 2) / (r * r)
            mask = np.clip(1.5 * (1.0 - d2), 0.0, 1.0)
            if img.ndim == 3:
                mask = mask[:, :, None]
            crop += mask * (lens - crop)
        sh, sw = h // 2, w // 2
        streaks = np.zeros((sh, sw), np.float32)
        n = int(0.002 * sh * sw)
        xs = rng.uniform(0, sw, n)
        ys = rng.uniform(0, sh, n)
        lengths = rng.uniform(0.03, 0.08, n) * sh
        tilt = float(rng.uniform(-0.25, 0.25))
        for x, y, length in zip(xs, ys, lengths, strict=True):
            p0 = (int(x), int(y))
            p1 = (int(x + tilt * length), int(y + length))
            cv2.line(streaks, p0, p1, 1.0, 1, cv2.LINE_AA)
        streaks = cv2.resize(
            cv2.GaussianBlur(streaks, (3, 3), 0), (w, h), interpolation=cv2.INTER_LINEAR
        )
        img += 40.0 * (streaks[:, :, None] if img.ndim == 3 else streaks)

    def sensor(self) -> SensorModel:
        """Return the sensor's noise model: at night the gain is high and so is the noise."""
        if Confounder.NIGHT in self.enabled:
            return SensorModel(read_noise=1.5, shot_noise=0.02, gain=4.5)
        return SensorModel()

    def osd(self, img: FloatImage, t_s: float, frame_index: int) -> None:
        """Burn a running clock and a frame counter into the image, as a DVR does."""
        if Confounder.OSD not in self.enabled:
            return
        h, w = img.shape[:2]
        scale = 0.55 * h / 576
        thick = max(1, round(2 * h / 576))
        stamp = OSD_EPOCH + dt.timedelta(seconds=t_s)
        clock = stamp.strftime("%Y-%m-%d %H:%M:%S.") + f"{stamp.microsecond // 1000:03d}"
        counter = f"CAM2 {frame_index:06d}"
        font = cv2.FONT_HERSHEY_SIMPLEX
        for text, (ox, oy) in (
            (clock, (int(0.02 * w), int(0.045 * h))),
            (counter, (int(0.62 * w), int(0.86 * h))),
        ):
            (tw, th), base = cv2.getTextSize(text, font, scale, thick + 2)
            pad = thick + 2
            x0, y0 = max(0, ox - pad), max(0, oy - th - pad)
            x1, y1 = min(w, ox + tw + pad), min(h, oy + base + pad)
            # putText draws on 8-bit images only: draw coverage masks, then blend in float.
            outline = np.zeros((y1 - y0, x1 - x0), np.uint8)
            fill = np.zeros_like(outline)
            org = (ox - x0, oy - y0)
            cv2.putText(outline, text, org, font, scale, 255, thick + 2, cv2.LINE_AA)
            cv2.putText(fill, text, org, font, scale, 255, thick, cv2.LINE_AA)
            keep = 1.0 - outline.astype(np.float32) / 255.0
            paint = fill.astype(np.float32)
            if img.ndim == 3:
                keep, paint = keep[:, :, None], paint[:, :, None]
            region = img[y0:y1, x0:x1]
            region *= keep
            region += paint
            np.minimum(region, 255.0, out=region)

    def compress(self, img: U8Image) -> U8Image:
        """Low-bitrate JPEG round trip (quality 20), when enabled."""
        if Confounder.JPEG not in self.enabled:
            return img
        ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
        if not ok:  # pragma: no cover - OpenCV always encodes a uint8 BGR image
            return img
        return np.asarray(cv2.imdecode(buf, cv2.IMREAD_COLOR), np.uint8)
