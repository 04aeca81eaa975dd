"""Named driving scenarios: each a frozen spec that draws a seeded speed and engine profile."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Protocol

import numpy as np
import numpy.typing as npt

from zsd_replay.detector.result import MotionState
from zsd_replay.errors import ConfigError

__all__ = [
    "BRAKE_MS2",
    "CLASSIC_SCENARIOS",
    "CREEP",
    "FAST",
    "HIGHWAY",
    "LAUNCH_MS2",
    "SCENARIOS",
    "SLOW",
    "CruiseScenario",
    "DrivingScenario",
    "IdleScenario",
    "MixedScenario",
    "MotionProfile",
    "Scenario",
    "StaticScenario",
    "StopAndGoScenario",
    "scenario",
    "true_state",
]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

# The profile is sampled on a 1 kHz grid: fine enough for 50 Hz CAN and any frame rate.
GRID_HZ = 1000
KMH = 1.0 / 3.6  # m/s per km/h
LAUNCH_MS2 = 1.5
"""A truck's brisk launch, m/s^2 (a loaded one manages 0.5-1): no ramp speeds up faster."""
BRAKE_MS2 = 2.5
"""Firm service braking, m/s^2 (AEB's emergency braking, 4-6, is not simulated)."""


def launch_reach_kmh(duration_s: float) -> float:
    """The speed a launch at :data:`LAUNCH_MS2` peak reaches from standing in ``duration_s``.

    A raised-cosine ramp by dv over T peaks at pi / 2 x dv / T.
    """
    return 2.0 / math.pi * LAUNCH_MS2 * duration_s / KMH


def true_state(speed_kmh: float, engine_on: bool) -> MotionState:
    """Ground truth: moving at any speed above 0, else vibration with the engine on, else static."""
    if speed_kmh > 0.0:
        return MotionState.MOVING
    return MotionState.VIBRATION if engine_on else MotionState.STATIC


@dataclass(frozen=True, slots=True, eq=False)
class MotionProfile:
    """True speed (km/h), engine state and distance travelled, on a 1 kHz grid from t = 0."""

    seconds: float
    speed_kmh: FloatArray
    engine_on: BoolArray
    position_m: FloatArray

    @classmethod
    def from_samples(
        cls, seconds: float, speed_kmh: FloatArray, engine_on: BoolArray
    ) -> MotionProfile:
        """Integrate speed (trapezoid rule) into position; arrays are grid samples from t = 0."""
        v = np.maximum(np.asarray(speed_kmh, np.float64), 0.0)
        step = 0.5 * (v[1:] + v[:-1]) * KMH / GRID_HZ
        pos = np.concatenate([[0.0], np.cumsum(step)])
        for arr in (v, engine_on, pos):
            arr.setflags(write=False)
        return cls(seconds, v, np.asarray(engine_on, np.bool_), pos)

    def _grid(self, t_s: npt.ArrayLike) -> FloatArray:
        return np.clip(np.asarray(t_s, np.float64) * GRID_HZ, 0.0, len(self.speed_kmh) - 1.0)

    def speed_kmh_at(self, t_s: npt.ArrayLike) -> FloatArray:
        """Return the true speed at times ``t_s`` (seconds), linearly interpolated."""
        g = self._grid(t_s)
        return np.interp(g, np.arange(len(self.speed_kmh)), self.speed_kmh)

    def position_m_at(self, t_s: npt.ArrayLike) -> FloatArray:
        """Distance travelled since t = 0 at times ``t_s``; clamped to the profile's span."""
        g = self._grid(t_s)
        return np.interp(g, np.arange(len(self.position_m)), self.position_m)

    def engine_on_at(self, t_s: npt.ArrayLike) -> BoolArray:
        """Engine state at times ``t_s``."""
        g = np.floor(self._grid(t_s) + 1e-9).astype(np.int64)
        return self.engine_on[g]


class _Timeline:
    """Appends profile pieces on the grid; each piece starts where the previous one ended."""

    def __init__(self, seconds: float) -> None:
        self.n = round(seconds * GRID_HZ) + 1
        self.seconds = seconds
        self.speed: list[FloatArray] = []
        self.engine: list[BoolArray] = []
        self.count = 0

    @property
    def full(self) -> bool:
        return self.count >= self.n

    @property
    def last(self) -> float:
        return float(self.speed[-1][-1]) if self.speed else 0.0

    def _append(self, v: FloatArray, engine: bool) -> None:
        self.speed.append(v)
        self.engine.append(np.full(len(v), engine))
        self.count += len(v)

    def _start(self, speed_kmh: float) -> None:
        """Provide the sample at t = 0 when a ramp or drift opens the timeline."""
        if not self.speed:
            self._append(np.full(1, speed_kmh), True)

    def _steps(self, duration_s: float) -> int:
        return max(1, round(duration_s * GRID_HZ))

    def hold(self, duration_s: float, speed_kmh: float, engine: bool) -> None:
        # The very first piece also provides the sample at t = 0.
        extra = 0 if self.speed else 1
        self._append(np.full(self._steps(duration_s) + extra, float(speed_kmh)), engine)

    def ramp(self, duration_s: float, to_kmh: float) -> float:
        """Smooth (raised-cosine) change of speed, engine on, over ``duration_s`` or longer.

        The ramp takes as long as a truck needs: its peak acceleration stays within
        :data:`LAUNCH_MS2` speeding up and :data:`BRAKE_MS2` slowing down. Returns the
        time it took, s.
        """
        self._start(0.0)
        start = self.last
        dv = (to_kmh - start) * KMH
        limit = LAUNCH_MS2 if dv > 0.0 else BRAKE_MS2
        shortest = math.ceil(math.pi / 2.0 * abs(dv) / limit * GRID_HZ - 1e-9)
        n = max(self._steps(duration_s), shortest)
        x = np.arange(1, n + 1) / n
        self._append(start + (to_kmh - start) * 0.5 * (1.0 - np.cos(math.pi * x)), True)
        return n / GRID_HZ

    def wander(self, duration_s: float, lo: float, hi: float, rng: np.random.Generator) -> None:
        """Speed drifting smoothly inside ``[lo, hi]`` around its current value, engine on."""
        n = self._steps(duration_s)
        t = np.arange(1, n + 1) / GRID_HZ
        freqs = rng.uniform(0.05, 0.4, 3)
        amps = rng.uniform(0.3, 1.0, 3)
        phases = rng.uniform(0.0, 2 * math.pi, 3)
        wave = np.sin(2 * math.pi * freqs[:, None] * t + phases[:, None])
        wave = (amps @ (wave - np.sin(phases)[:, None])) / (2.0 * amps.sum())
        if self.speed:  # carry on from the speed reached, though it be outside the band
            lo, hi = min(lo, self.last), max(hi, self.last)
        mid = min(max(self.last, lo), hi)
        self._start(mid)
        half = 0.95 * min(mid - lo, hi - mid, 0.5 * (hi - lo))
        # Around mid, within the largest symmetric band that the range allows.
        self._append(mid + half * np.clip(wave, -1.0, 1.0), True)

    def build(self) -> MotionProfile:
        v = np.concatenate(self.speed)
        e = np.concatenate(self.engine)
        if len(v) < self.n:
            v = np.concatenate([v, np.full(self.n - len(v), v[-1])])
            e = np.concatenate([e, np.full(self.n - len(e), e[-1])])
        return MotionProfile.from_samples(self.seconds, v[: self.n], e[: self.n])


class Scenario(Protocol):
    """A named scenario: draws its motion profile for a clip length from a seeded generator."""

    @property
    def name(self) -> str:
        """The scenario's id, as ``synth`` takes it."""
        ...

    def profile(self, seconds: float, rng: np.random.Generator) -> MotionProfile:
        """Draw the truck's true motion over ``seconds``."""
        ...


def _check_range(name: str, lo: float, hi: float, floor: float = 0.0) -> None:
    if not floor < lo < hi <= 200.0:
        raise ConfigError(
            f"{name}: speed range {lo!r}..{hi!r} km/h: need {floor} < min < max <= 200"
        )


@dataclass(frozen=True, slots=True)
class StaticScenario:
    """Standing with the engine off: no shake at all, only sensor noise."""

    name: ClassVar[str] = "static"

    def profile(self, seconds: float, rng: np.random.Generator) -> MotionProfile:
        """Zero speed, engine off throughout."""
        tl = _Timeline(seconds)
        tl.hold(seconds, 0.0, False)
        return tl.build()


@dataclass(frozen=True, slots=True)
class IdleScenario:
    """Standing with the engine idling: the cab shakes."""

    name: ClassVar[str] = "idle"

    def profile(self, seconds: float, rng: np.random.Generator) -> MotionProfile:
        """Zero speed, engine on throughout."""
        tl = _Timeline(seconds)
        tl.hold(seconds, 0.0, True)
        return tl.build()


@dataclass(frozen=True, slots=True)
class DrivingScenario:
    """Moving all the time, the speed drifting inside ``min_kmh``..``max_kmh``."""

    name: str
    min_kmh: float
    max_kmh: float

    def profile(self, seconds: float, rng: np.random.Generator) -> MotionProfile:
        """Speed drifting inside the range for the whole clip."""
        lo, hi = self.min_kmh, self.max_kmh
        _check_range(self.name, lo, hi)
        tl = _Timeline(seconds)
        start = float(rng.uniform(lo + 0.1 * (hi - lo), hi - 0.1 * (hi - lo)))
        tl.hold(0.0, start, True)
        tl.wander(seconds, lo, hi, rng)
        return tl.build()


CREEP = DrivingScenario("creep", 0.1, 3.0)
"""Creeping at 0.1-3 km/h, where wheel-speed sensors read 0."""
SLOW = DrivingScenario("slow", 3.0, 15.0)
"""Slow driving at 3-15 km/h (yard, queue, manoeuvring)."""
FAST = DrivingScenario("fast", 15.0, 40.0)
"""Driving at 15-40 km/h (town traffic)."""


@dataclass(frozen=True, slots=True)
class CruiseScenario:
    """Cruising at a speed drawn from ``min_kmh``..``max_kmh``, drifting a few km/h about it.

    A wide band drifted over as a whole would take a truck faster than it can accelerate.
    """

    name: str
    min_kmh: float
    max_kmh: float
    drift_kmh: float = 4.0

    def profile(self, seconds: float, rng: np.random.Generator) -> MotionProfile:
        """Speed drifting within ``drift_kmh`` of a cruise speed for the whole clip."""
        _check_range(self.name, self.min_kmh, self.max_kmh)
        cruise = float(rng.uniform(self.min_kmh + self.drift_kmh, self.max_kmh - self.drift_kmh))
        tl = _Timeline(seconds)
        tl.hold(0.0, cruise, True)
        tl.wander(seconds, cruise - self.drift_kmh, cruise + self.drift_kmh, rng)
        return tl.build()


HIGHWAY = CruiseScenario("highway", 40.0, 90.0)
"""Driving at 40-90 km/h (open road): tens of pixels a frame near the truck."""


def _time_scale(seconds: float) -> float:
    """Segment durations are written for 10 s clips; shorter clips squeeze them."""
    return min(1.0, max(0.1, seconds / 10.0))


@dataclass(frozen=True, slots=True)
class StopAndGoScenario:
    """Queue traffic: static (engine off), then alternately moving and idling."""

    name: ClassVar[str] = "stop_and_go"
    min_kmh: float = 3.0
    max_kmh: float = 12.0

    def profile(self, seconds: float, rng: np.random.Generator) -> MotionProfile:
        """Stand 1-2 s engine off, then move (ramp up, cruise, ramp down) and idle in turn.

        The cruise speed is drawn from the range, or is what a truck's launch reaches in the
        ramp's time when that is less: in a queue, and in a short clip, it creeps.
        """
        _check_range(self.name, self.min_kmh, self.max_kmh)
        k = _time_scale(seconds)
        tl = _Timeline(seconds)
        tl.hold(k * rng.uniform(1.0, 2.0), 0.0, False)
        while not tl.full:
            move = k * rng.uniform(2.5, 4.0)
            cruise = float(rng.uniform(self.min_kmh, self.max_kmh))
            tl.ramp(0.3 * move, min(cruise, launch_reach_kmh(0.3 * move)))
            tl.wander(0.4 * move, self.min_kmh, self.max_kmh, rng)
            tl.ramp(0.3 * move, 0.0)
            tl.hold(k * rng.uniform(1.0, 2.0), 0.0, True)
        return tl.build()


@dataclass(frozen=True, slots=True)
class MixedScenario:
    """A random sequence of static, idle, creep, slow and stop phases."""

    name: ClassVar[str] = "mixed"
    kinds: tuple[str, ...] = ("static", "idle", "creep", "slow")

    def profile(self, seconds: float, rng: np.random.Generator) -> MotionProfile:
        """Phases of 1.5-3.5 s (for a 10 s clip), each kind different from the one before."""
        bands = {"creep": (0.1, 3.0), "slow": (3.0, 15.0)}
        for kind in self.kinds:
            if kind not in ("static", "idle", *bands):
                raise ConfigError(
                    f"mixed.kinds: {kind!r} is not one of 'static', 'idle', 'creep', 'slow'"
                )
        k = _time_scale(seconds)
        tl = _Timeline(seconds)
        order = list(self.kinds)
        first = rng.permutation(len(order))
        phases = [order[i] for i in first]
        while not tl.full:
            if not phases:
                nxt = [i for i in rng.permutation(len(order))]
                phases = [order[i] for i in nxt]
            kind = phases.pop(0)
            duration = k * rng.uniform(1.5, 3.5)
            if kind in ("static", "idle"):
                if tl.last > 0.0:
                    tl.ramp(k * 1.0, 0.0)
                tl.hold(duration, 0.0, kind == "idle")
            else:
                lo, hi = bands[kind]
                target = float(rng.uniform(lo + 0.1 * (hi - lo), hi - 0.1 * (hi - lo)))
                # No faster than a truck reaches within the phase; the ramp may take it all.
                took = tl.ramp(0.3 * duration, min(target, tl.last + launch_reach_kmh(duration)))
                if duration - took > 0.5 / GRID_HZ:
                    tl.wander(duration - took, lo, hi, rng)
        return tl.build()


SCENARIOS: dict[str, Scenario] = {
    s.name: s
    for s in (
        StaticScenario(),
        IdleScenario(),
        CREEP,
        SLOW,
        FAST,
        StopAndGoScenario(),
        MixedScenario(),
        HIGHWAY,
    )
}

CLASSIC_SCENARIOS = ("static", "idle", "creep", "slow", "fast", "stop_and_go", "mixed")
"""The scenarios of the benchmark set (it walks these, as it always has)."""


def scenario(name: str) -> Scenario:
    """Return the default scenario of ``name``; ``ConfigError`` naming the known ones otherwise."""
    try:
        return SCENARIOS[name]
    except KeyError as err:
        known = ", ".join(repr(n) for n in SCENARIOS)
        raise ConfigError(f"scenario {name!r} is unknown: expected one of {known}") from err
