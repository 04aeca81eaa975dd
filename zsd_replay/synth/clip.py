"""A synthetic clip: lazily rendered frames with ground-truth labels, and its vehicle signals."""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field, replace
from typing import NamedTuple

import cv2
import numpy as np
import numpy.typing as npt

from zsd_replay.config import HealthConfig
from zsd_replay.detector.result import MotionState
from zsd_replay.errors import ConfigError
from zsd_replay.synth.can_model import BrakeEvent, CanModelSpec, Dropout, Signal, simulate_can
from zsd_replay.synth.confounders import (
    CLASSIC_CONFOUNDERS,
    COLOURED,
    Confounder,
    ConfounderRenderer,
    Fault,
    parse_confounders,
    parse_faults,
)
from zsd_replay.synth.light import SunGlare, draw_headlights
from zsd_replay.synth.mounts import Mount, mount_spec, parse_mount
from zsd_replay.synth.props import WORLD_CONFOUNDERS, Scenery, build_scenery
from zsd_replay.synth.scenarios import (
    CLASSIC_SCENARIOS,
    SCENARIOS,
    MotionProfile,
    scenario,
    true_state,
)
from zsd_replay.synth.scene import (
    ZERO_OFFSET,
    CameraOffset,
    CameraSpec,
    GroundScene,
    ShakeModel,
    ShakeSpec,
)
from zsd_replay.synth.texture import TextureStyle
from zsd_replay.synth.world import CameraPose, MountScene, TruckParts, draw_quads

__all__ = [
    "HELD_OUT_SEEDS",
    "ClipSpec",
    "FrameLabel",
    "SynthFrame",
    "SynthRecording",
    "benchmark_set",
    "fault_set",
    "generate",
    "generate_clip",
    "held_out",
    "select_seeds",
    "world_set",
]

U8Image = npt.NDArray[np.uint8]

NS = 1_000_000_000
WINDOW = 5  # the detector's trajectory window (paper: kWindowSize = 5)

HELD_OUT_SEEDS = range(1_000_000, 2_000_000)
"""Seeds kept for the held-out set (``synth-set --held-out``): never used while choosing
rules. Development sets use seeds below 1,000,000."""


def held_out(seed: int) -> bool:
    """Whether ``seed`` belongs to the held-out range."""
    return seed in HELD_OUT_SEEDS


def select_seeds(seeds: Iterable[int], *, held_out: bool = False) -> tuple[int, ...]:
    """The seeds of a set: development seeds as given, or each moved into the held-out range.

    A development set may not use a held-out seed: that is what keeps the held-out set
    unseen while rules are chosen.
    """
    out = []
    for seed in seeds:
        if not 0 <= seed < HELD_OUT_SEEDS.start:
            raise ConfigError(
                f"seed {seed!r}: expected 0..{HELD_OUT_SEEDS.start - 1} (seeds from "
                f"{HELD_OUT_SEEDS.start:,} on are the held-out set: use --held-out)"
            )
        out.append(HELD_OUT_SEEDS.start + seed if held_out else seed)
    return tuple(out)


# Per-tint BGR gains of the ground: asphalt is a slightly warm grey.
_TINT = (0.96, 1.0, 1.04)
_TINT_SCALAR = (*_TINT, 0.0)


@dataclass(frozen=True, slots=True)
class ClipSpec:
    """Everything that determines a synthetic clip; equal specs give identical clips."""

    scenario: str
    seed: int = 0
    seconds: float = 10.0
    size: tuple[int, int] = (704, 576)
    fps: float = 25.0
    confounders: tuple[Confounder, ...] = ()
    camera: CameraSpec = field(default_factory=CameraSpec)
    shake: ShakeSpec = field(default_factory=ShakeSpec)
    can: CanModelSpec = field(default_factory=CanModelSpec)
    faults: tuple[Fault, ...] = ()
    mount: Mount = Mount.BLIND_SPOT
    # Exposure (motion blur) and readout (rolling shutter) time; None: the mount's own.
    exposure_ms: float | None = None
    readout_ms: float | None = None

    def __post_init__(self) -> None:
        """Normalize the confounders and faults and reject impossible values."""
        scenario(self.scenario)  # raises on an unknown name
        object.__setattr__(self, "mount", parse_mount(self.mount))
        if self.exposure_ms is not None and not 0.0 <= self.exposure_ms <= 40.0:
            raise ConfigError(f"exposure_ms={self.exposure_ms!r}: expected 0..40 ms")
        if self.readout_ms is not None and not 0.0 <= self.readout_ms <= 60.0:
            raise ConfigError(f"readout_ms={self.readout_ms!r}: expected 0..60 ms")
        object.__setattr__(self, "confounders", parse_confounders(self.confounders))
        object.__setattr__(self, "faults", parse_faults(self.faults))
        if not 0.2 <= self.seconds <= 3600.0:
            raise ConfigError(f"seconds={self.seconds!r}: expected 0.2..3600")
        if not 1.0 <= self.fps <= 240.0:
            raise ConfigError(f"fps={self.fps!r}: expected 1..240")
        w, h = self.size
        if not (32 <= w <= 4096 and 32 <= h <= 4096):
            raise ConfigError(f"size={self.size!r}: expected (width, height) in 32..4096")
        if not isinstance(self.seed, int) or self.seed < 0:
            raise ConfigError(f"seed={self.seed!r}: expected an integer >= 0")
        self.camera.validate()
        self.shake.validate()
        self.can.validate()

    @property
    def n_frames(self) -> int:
        """Number of frames: one every ``1 / fps`` from t = 0 while t < seconds."""
        return math.ceil(self.seconds * self.fps - 1e-9)

    @property
    def exposure_s(self) -> float:
        """The exposure time in seconds (the mount's when not given)."""
        ms = mount_spec(self.mount).exposure_ms if self.exposure_ms is None else self.exposure_ms
        return ms / 1000.0

    @property
    def readout_s(self) -> float:
        """The rolling shutter's top-to-bottom readout time in seconds."""
        ms = mount_spec(self.mount).readout_ms if self.readout_ms is None else self.readout_ms
        return ms / 1000.0

    @property
    def name(self) -> str:
        """A file-name-safe id, e.g. ``idle-s3-night+osd``."""
        tail = "+".join(c.value for c in self.confounders)
        name = f"{self.scenario}-s{self.seed}"
        if self.mount is not Mount.BLIND_SPOT:
            name += f"-{self.mount.value}"
        name += f"-{tail}" if tail else ""
        if self.shake != ShakeSpec():
            name += f"-shake{self.shake.min_px:g}-{self.shake.max_px:g}"
        if self.faults:
            name += "-fault-" + "+".join(f.value for f in self.faults)
        return name


@dataclass(frozen=True, slots=True)
class FrameLabel:
    """Ground truth for one frame.

    ``ground_disp_5f_px``: how far the ground under the ROI centre moves in the image over the
    5-frame window ending at this frame (4 frame intervals; shorter at the clip's start), from
    the truck's travel alone: what the detector's mean displacement would be without shake.
    ``shake_px``: the image offset that cab shake adds at the ROI centre in this frame.
    ``faults``: the clip's faults that act on this frame. ``expected`` and
    ``expected_reason``: what the detector must say of this frame because of them (a
    frozen frame is ``unknown``, ``frozen``), or None and "" where the truth decides.
    The state, speed and engine are the truck's at the frame's true time, which a camera
    clock that jumped no longer stamps it with.
    """

    frame_index: int
    log_time: int
    state: MotionState
    speed_kmh: float
    engine_on: bool
    scenario: str
    confounders: tuple[Confounder, ...]
    ground_disp_5f_px: float
    shake_px: float
    faults: tuple[Fault, ...] = ()
    expected: MotionState | None = None
    expected_reason: str = ""


_JUMP_NS = NS // 2  # the camera clock's step forward under Fault.TIME_JUMP
_COVER_GAIN = 0.04  # what a hand or a cap over the lens lets through
_RING = 4  # the buffers a hung capture cycles through under Fault.FROZEN_RING
_REPEAT_FRAMES = HealthConfig().repeat_frames  # how far back the health check looks


def _fault_can(can: CanModelSpec, faults: tuple[Fault, ...], seconds: float) -> CanModelSpec:
    """The bus spec with the clip's CAN faults applied."""
    if Fault.CAN_SILENCE in faults:
        can = replace(can, dropouts=(*can.dropouts, Dropout(0.4 * seconds, 0.7 * seconds)))
    if Fault.CAN_STUCK in faults:
        can = replace(can, stuck_from_s=0.3 * seconds)
    if Fault.CCVS1_NOT_AVAILABLE in faults:
        can = replace(can, ccvs1_not_available=(0.3 * seconds, 0.7 * seconds))
    if Fault.AEBS_HELD_LAUNCH in faults:
        can = replace(can, hold_across_launch=True, hold_lead_s=min(1.0, 0.2 * seconds))
    if Fault.OBD2_SLOW in faults:
        can = replace(can, ccvs1=False, obd2_period_ms=1000.0)
    return can


def _frame_plan(
    n: int, fps: float, faults: tuple[Fault, ...]
) -> tuple[list[int], list[int], list[int], dict[int, str]]:
    """Per output frame: its true frame, the frame it shows, its stamped time, what is due.

    Returns, per output frame, the index of the true frame whose moment it is, the index
    of the true frame whose picture it shows, the time the camera stamps it with (ns),
    and, by output frame, the reason the detector must give.
    """
    period = NS / fps
    shown = list(range(n))
    kept = list(range(n))
    due: dict[int, str] = {}
    third, two_thirds, half = n // 3, 2 * n // 3, n // 2
    if Fault.DROPPED_FRAMES in faults:
        # One frame lost (the window carries on), then three (it restarts).
        lost = {third, two_thirds, two_thirds + 1, two_thirds + 2}
        kept = [i for i in kept if i not in lost]
        shown = list(kept)
    if Fault.DUPLICATED_FRAMES in faults:
        for at in (third, two_thirds):
            if 0 < at < len(shown):
                shown[at] = shown[at - 1]
    if Fault.FROZEN in faults:
        shown = [shown[0]] * len(shown)
    if Fault.FROZEN_HALF in faults:
        shown = [shown[min(k, half)] for k in range(len(shown))]
    if Fault.FROZEN_RING in faults and half >= _RING:
        shown = [
            shown[k] if k < half else shown[half - _RING + (k - half) % _RING]
            for k in range(len(shown))
        ]
    stamped = [round(i * period) for i in kept]
    if Fault.TIME_JUMP in faults:
        stamped = [t + (_JUMP_NS if i >= half else 0) for i, t in zip(kept, stamped, strict=True)]
    for k in range(1, len(shown)):
        # A picture seen among the frames just before (the health check's repeat_frames).
        if shown[k] in shown[max(0, k - _REPEAT_FRAMES) : k]:
            due[k] = "frozen"
    restart: list[int | None] = []
    if Fault.DROPPED_FRAMES in faults:
        restart.append(kept.index(two_thirds + 3) if two_thirds + 3 in kept else None)
    if Fault.TIME_JUMP in faults:
        restart.append(kept.index(half) if half in kept else None)
    if Fault.LENS_COVERED in faults:
        for k, i in enumerate(kept):
            if third <= i < two_thirds:
                due[k] = "black"
        restart.append(kept.index(two_thirds) if two_thirds in kept else None)
    for first in restart:
        if first is None:
            continue
        due[first] = "frame_gap"
        # The restarting frame and the next WINDOW - 2 are unknown while the window fills.
        for j in range(first + 1, min(first + WINDOW - 1, len(kept))):
            due.setdefault(j, "warmup")
    return kept, shown, stamped, due


class SynthFrame(NamedTuple):
    """One rendered frame: ``(frame_index, log_time, image_bgr, label)``."""

    frame_index: int
    log_time: int
    image: U8Image
    label: FrameLabel


class SynthRecording:
    """A synthetic clip: the spec, true motion, vehicle signals, labels, and lazy frames."""

    def __init__(self, spec: ClipSpec) -> None:
        """Set up the scene, shake, confounders and signals of ``spec``; render nothing yet."""
        self.spec = spec
        self.profile: MotionProfile = SCENARIOS[spec.scenario].profile(
            spec.seconds, np.random.default_rng([spec.seed, 3])
        )
        low = Confounder.LOW_TEXTURE in spec.confounders
        style = TextureStyle.LOW_TEXTURE if low else TextureStyle.ASPHALT
        self.mount = mount_spec(spec.mount)
        self.scene: GroundScene | MountScene
        if spec.mount is Mount.BLIND_SPOT:
            self.scene = GroundScene(spec.size, seed=spec.seed, camera=spec.camera, style=style)
        else:
            self.scene = MountScene(spec.size, self.mount, seed=spec.seed, style=style)
        self.shake = ShakeModel(self.scene, spec.shake, np.random.default_rng([spec.seed, 2]))
        world = [c for c in spec.confounders if c in WORLD_CONFOUNDERS]
        self.world: Scenery | None = None
        if world:
            self.world = build_scenery(
                self.mount,
                world,
                seed=spec.seed,
                seconds=spec.seconds,
                camera_x_at=lambda t: float(self.profile.position_m_at(t)) + self.mount.x_m,
            )
        self.parts = (
            None if spec.mount is Mount.BLIND_SPOT else TruckParts(spec.size, self.mount, spec.seed)
        )
        self.glare = (
            SunGlare(spec.size, self.mount, spec.seed)
            if Confounder.GLARE in spec.confounders
            else None
        )
        self.confounders = ConfounderRenderer(
            spec.confounders, spec.size, seed=spec.seed, seconds=spec.seconds
        )
        self.can = _fault_can(spec.can, spec.faults, spec.seconds)
        trace = simulate_can(self.profile, self.can, seed=spec.seed)
        self.signals: tuple[Signal, ...] = trace.signals
        self.brake_events: tuple[BrakeEvent, ...] = trace.brake_events
        kept, shown, stamped, due = _frame_plan(spec.n_frames, spec.fps, spec.faults)
        # Output frame k is the moment of true frame kept[k], shows the picture of true
        # frame shown[k] and is stamped stamped[k] ns.
        self._true = tuple(kept)
        self._shown = tuple(shown)
        self.frame_times_ns: tuple[int, ...] = tuple(stamped)
        self._due = due
        self.labels: tuple[FrameLabel, ...] = tuple(self._label(k) for k in range(len(stamped)))

    def __len__(self) -> int:
        """Return the number of frames (fewer than the spec's when frames are dropped)."""
        return len(self.frame_times_ns)

    def _t(self, index: int) -> float:
        return index / self.spec.fps

    def _label(self, k: int) -> FrameLabel:
        index = self._true[k]
        t = self._t(index)
        speed = float(self.profile.speed_kmh_at(t))
        engine = bool(self.profile.engine_on_at(t))
        travel = float(
            self.profile.position_m_at(t) - self.profile.position_m_at(self._t(index - WINDOW + 1))
        )
        disp = self.scene.ground_displacement_px(self.scene.roi_center, travel) if travel else 0.0
        dx, dy = self.scene.image_shift_px(self.shake.offset_at(t)) if engine else (0.0, 0.0)
        reason = self._due.get(k, "")
        confounders = self.confounders.active(t)
        if self.world is not None:
            pose = self._pose(float(self.profile.position_m_at(t)), ZERO_OFFSET)
            seen = self.world.active(t, pose, self.spec.size)
            confounders = tuple(c for c in Confounder if c in seen or c in confounders)
        return FrameLabel(
            frame_index=k,
            log_time=self.frame_times_ns[k],
            state=true_state(speed, engine),
            speed_kmh=speed,
            engine_on=engine,
            scenario=self.spec.scenario,
            confounders=confounders,
            ground_disp_5f_px=disp,
            shake_px=math.hypot(dx, dy),
            faults=self._faults_at(index),
            expected=MotionState.UNKNOWN if reason else None,
            expected_reason=reason,
        )

    def _covered(self, index: int) -> bool:
        n = self.spec.n_frames
        return Fault.LENS_COVERED in self.spec.faults and n // 3 <= index < 2 * n // 3

    def _faults_at(self, index: int) -> tuple[Fault, ...]:
        """The clip's faults that act at true frame ``index`` (the bus's over their span)."""
        n, t = self.spec.n_frames, self._t(index)
        seconds = self.spec.seconds
        span = {
            Fault.FROZEN: True,
            Fault.FROZEN_HALF: index >= n // 2,
            Fault.FROZEN_RING: index >= n // 2,
            Fault.LENS_COVERED: self._covered(index),
            Fault.CAN_SILENCE: 0.4 * seconds <= t < 0.7 * seconds,
            Fault.CAN_STUCK: t >= 0.3 * seconds,
            Fault.CCVS1_NOT_AVAILABLE: 0.3 * seconds <= t < 0.7 * seconds,
        }
        return tuple(f for f in self.spec.faults if span.get(f, True))

    def render(self, index: int) -> U8Image:
        """Render frame ``index`` as BGR uint8 (in any order: each frame has its own seed)."""
        if not 0 <= index < self.spec.n_frames:
            raise ConfigError(f"frame index {index!r}: expected 0..{self.spec.n_frames - 1}")
        t = self._t(index)
        rng = np.random.default_rng([self.spec.seed, 6, index])
        engine = bool(self.profile.engine_on_at(t))
        gain = 1.0 if engine else 0.0
        if self.spec.exposure_s == 0.0 and self.spec.readout_s == 0.0:
            lum = self._scene_at(t, gain)
        else:
            lum = self._exposed(t, gain)
        if self.parts is not None:
            self.parts.draw(lum)
        if self._covered(index):
            # Light through a hand or a cap: a dim blur of the scene, before the sensor.
            lum = np.asarray(cv2.GaussianBlur(lum, (0, 0), 25.0), np.float32) * _COVER_GAIN
        conf = self.confounders
        coloured = bool(conf.enabled & COLOURED)
        img = lum
        if coloured:
            img = np.asarray(
                cv2.multiply(cv2.cvtColor(lum, cv2.COLOR_GRAY2BGR), _TINT_SCALAR), np.float32
            )
        conf.occlude(img, t)
        conf.rain(img, t, rng)
        conf.illuminate(img, t, rng)
        self._lights(img, t, gain)
        img = conf.sensor().apply(img, rng)
        conf.osd(img, t, index)
        # The one quantization: round to nearest and saturate (values are >= 0 after the max).
        img = np.asarray(cv2.max(img, 0.0), np.float32)
        if coloured:
            raw = cv2.convertScaleAbs(img)
        else:
            raw = cv2.merge([cv2.convertScaleAbs(img, alpha=float(g)) for g in _TINT])
        out = np.asarray(raw, np.uint8)
        return conf.compress(out)

    def _lights(self, img: npt.NDArray[np.float32], t_s: float, gain: float) -> None:
        """The sun's glare and, at night, the traffic's lamps: after the exposure."""
        night = Confounder.NIGHT in self.spec.confounders and self.world is not None
        if self.glare is None and not night:
            return
        pose = self._pose(float(self.profile.position_m_at(t_s)), self.shake.offset_at(t_s, gain))
        if self.glare is not None:
            self.glare.draw(img, pose)
        if self.world is not None:
            draw_headlights(img, self.world, pose, t_s, night=night)

    def _pose(self, position_m: float, offset: CameraOffset) -> CameraPose:
        """The camera's pose with the truck at ``position_m`` and the shake ``offset``."""
        scene = self.scene
        if isinstance(scene, MountScene):
            return scene.pose(position_m, offset)
        return CameraPose(scene.K, scene.rotation(offset), scene.centre(position_m, offset))

    def _scene_at(
        self, t_s: float, gain: float, rows: tuple[int, int] | None = None
    ) -> npt.NDArray[np.float32]:
        """Ground and world objects at the instant ``t_s``, rows ``rows`` (all by default)."""
        offset = self.shake.offset_at(t_s, gain)
        position = float(self.profile.position_m_at(t_s))
        scene = self.scene
        if isinstance(scene, MountScene):
            lum = scene.render(position, offset, rows)
            sky = scene.sky_value
        else:
            lum = scene.render(position, offset)
            sky = 200.0
        if self.world is not None:
            pose = self._pose(position, offset)
            draw_quads(lum, self.world.quads(t_s, float(pose.C[0])), pose, rows=rows, sky=sky)
        return lum

    def _exposed(self, t_s: float, gain: float) -> npt.NDArray[np.float32]:
        """The frame as a real sensor takes it: rolling shutter, motion blur.

        Rows are read out one band after the other (centred on ``t_s``), each integrated
        over the exposure.
        """
        w, h = self.spec.size
        readout, exposure = self.spec.readout_s, self.spec.exposure_s
        speed = float(self.profile.speed_kmh_at(t_s)) / 3.6
        # A rolling shutter skews what moves across the image during the readout: below a
        # walking pace the truck's own motion skews it by under a pixel, so one band will do.
        bands = 6 if readout > 0.0 and speed > 1.5 else 1
        # Enough sub-frames that the truck moves under ~5 cm between them.
        samples = 1 if exposure == 0.0 else max(1, min(4, math.ceil(speed * exposure / 0.05)))
        out = np.zeros((h, w), np.float32)
        for b in range(bands):
            r0, r1 = b * h // bands, (b + 1) * h // bands
            t_row = t_s + ((b + 0.5) / bands - 0.5) * readout
            for j in range(samples):
                t_sub = t_row + ((j + 0.5) / samples - 0.5) * exposure
                lum = self._scene_at(t_sub, gain, (r0, r1))
                out[r0:r1] += lum[r0:r1] * np.float32(1.0 / samples)
        return out

    def frame(self, index: int) -> SynthFrame:
        """Output frame ``index`` with its time and label (faults: what the camera sent)."""
        if not 0 <= index < len(self):
            raise ConfigError(f"frame index {index!r}: expected 0..{len(self) - 1}")
        image = self.render(self._shown[index])
        return SynthFrame(index, self.frame_times_ns[index], image, self.labels[index])

    def frames(self, start: int = 0, stop: int | None = None) -> Iterator[SynthFrame]:
        """Frames ``start <= i < stop`` in order, rendered one at a time."""
        end = len(self) if stop is None else min(stop, len(self))
        for i in range(max(0, start), end):
            yield self.frame(i)


def generate_clip(spec: ClipSpec) -> SynthRecording:
    """Build the synthetic recording of ``spec``."""
    return SynthRecording(spec)


def generate(
    scenario_name: str,
    *,
    seed: int = 0,
    seconds: float = 10.0,
    size: tuple[int, int] = (704, 576),
    fps: float = 25.0,
    confounders: Iterable[str | Confounder] = (),
    can: CanModelSpec | None = None,
) -> SynthRecording:
    """Build a synthetic recording of a named scenario (see ``SCENARIOS``) with confounders."""
    spec = ClipSpec(
        scenario=scenario_name,
        seed=seed,
        seconds=seconds,
        size=(int(size[0]), int(size[1])),
        fps=fps,
        confounders=parse_confounders(confounders),
        can=CanModelSpec() if can is None else can,
    )
    return SynthRecording(spec)


_UNMOVING = ("static", "idle")
_MOVING = ("creep", "slow", "stop_and_go", "mixed")
_COMBOS = (
    ("mixed", ("night", "rain")),
    ("stop_and_go", ("jpeg", "osd")),
    ("mixed", ("body", "pedestrians", "vehicles")),
    ("idle", ("flicker", "jpeg", "osd")),
    ("creep", ("low_texture", "night")),
)


STRONG_SHAKE = ShakeSpec(min_px=1.9, max_px=2.5, roll_min_px=0.3, roll_max_px=0.5)
"""Idle cab shake at the high end, a rough idle on soft cab mounts: the image at the ROI
centre swings up to 1-1.5 px (the default draws give 0.2-0.6 px)."""


def benchmark_set(
    *,
    seconds: float = 4.0,
    size: tuple[int, int] = (704, 576),
    fps: float = 25.0,
    seeds: tuple[int, ...] = (0, 1),
) -> tuple[ClipSpec, ...]:
    """List the standard benchmark clips (43 with the default two seeds).

    Every scenario clean per seed, every confounder on one standing and one moving scenario,
    a few combinations of confounders, and idling and stop-and-go with the strongest cab
    shake per seed.
    """
    specs: list[ClipSpec] = []

    def add(name: str, seed: int, conf: tuple[str, ...]) -> None:
        specs.append(ClipSpec(name, seed, seconds, size, fps, parse_confounders(conf)))

    for name in CLASSIC_SCENARIOS:
        for seed in seeds:
            add(name, seed, ())
    for k, single in enumerate(CLASSIC_CONFOUNDERS):
        seed = seeds[k % len(seeds)]
        add(_UNMOVING[k % 2], seed, (single.value,))
        add(_MOVING[k % 4], seed, (single.value,))
    for k, (name, combo) in enumerate(_COMBOS):
        add(name, seeds[k % len(seeds)], combo)
    # The default shake swings the image 0.2-0.6 px; the top of the range, standing and
    # pulling away, per seed.
    for seed in seeds:
        for name in ("idle", "stop_and_go"):
            specs.append(ClipSpec(name, seed, seconds, size, fps, (), shake=STRONG_SHAKE))
    return tuple(specs)


# Per mount and seed: every scenario in a street with depth, then traffic, cyclists and
# crowds where they fool a detector: a standing truck with the world moving past it, a
# moving one with movers going its way or the other, and burned-in text on a dashcam.
_WORLD: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("static", ("traffic",)),
    ("static", ("depth", "crowd")),
    ("idle", ("depth", "traffic", "cyclists")),
    ("creep", ("depth", "traffic")),
    ("stop_and_go", ("depth", "traffic", "crowd")),
    ("slow", ("depth", "cyclists", "crowd")),
    ("fast", ("depth", "traffic")),
    ("fast", ("depth", "osd", "jpeg")),
    ("highway", ("depth", "traffic")),
    ("mixed", ("depth", "traffic", "crowd", "cyclists")),
    ("idle", ("depth", "traffic", "night")),  # headlamps sweeping past a standing truck
    ("creep", ("depth", "glare")),
)


def world_set(
    *,
    mounts: Iterable[str | Mount] = tuple(Mount),
    seconds: float = 4.0,
    size: tuple[int, int] = (704, 576),
    fps: float = 25.0,
    seeds: tuple[int, ...] = (0, 1),
) -> tuple[ClipSpec, ...]:
    """List the world set (20 clips per mount and seed).

    Per mount and seed: every scenario among props at their depth, then traffic, cyclists
    and groups of pedestrians where they fool a detector.
    """
    chosen = [parse_mount(m) for m in mounts]
    specs: list[ClipSpec] = []
    for mount in chosen:
        for seed in seeds:
            for name in SCENARIOS:
                conf = parse_confounders(("depth",))
                specs.append(ClipSpec(name, seed, seconds, size, fps, conf, mount=mount))
            for name, combo in _WORLD:
                conf = parse_confounders(combo)
                specs.append(ClipSpec(name, seed, seconds, size, fps, conf, mount=mount))
    return tuple(specs)


# Each fault on the scenarios where it matters: a frozen or covered camera on a standing
# truck (where it reads as standing) and on a creeping one (where it hides the motion);
# the bus's faults on stop-and-go, which has launches from standing, and on a creep.
_FAULT_MATRIX: tuple[tuple[Fault, tuple[str, ...]], ...] = (
    (Fault.FROZEN, ("static", "idle", "creep")),
    (Fault.FROZEN_HALF, ("idle", "creep", "stop_and_go")),
    (Fault.FROZEN_RING, ("idle", "creep")),
    (Fault.DROPPED_FRAMES, ("idle", "creep")),
    (Fault.DUPLICATED_FRAMES, ("idle", "creep")),
    (Fault.TIME_JUMP, ("idle", "creep")),
    (Fault.LENS_COVERED, ("idle", "creep")),
    (Fault.CAN_SILENCE, ("stop_and_go", "creep")),
    (Fault.CAN_STUCK, ("stop_and_go",)),
    (Fault.CCVS1_NOT_AVAILABLE, ("stop_and_go",)),
    (Fault.AEBS_HELD_LAUNCH, ("stop_and_go",)),
    (Fault.OBD2_SLOW, ("stop_and_go", "creep")),
)


def fault_set(
    *,
    seconds: float = 4.0,
    size: tuple[int, int] = (704, 576),
    fps: float = 25.0,
    seeds: tuple[int, ...] = (0,),
) -> tuple[ClipSpec, ...]:
    """List the fault matrix: every fault on the scenarios it matters on, per seed (21 each)."""
    return tuple(
        ClipSpec(name, seed, seconds, size, fps, faults=(fault,))
        for seed in seeds
        for fault, names in _FAULT_MATRIX
        for name in names
    )
