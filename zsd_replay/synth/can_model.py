"""Truck-like vehicle signals from a true speed profile, as pure time series (no CAN library).

CCVS1 wheel speed (J1939, 20 ms, 1/256 km/h, reads 0 below a few km/h), polled OBD-II speed
(1 km/h steps), AEBS1 system state (50 ms) with injected brake demands, XBR deceleration
requests during them, and dropouts where a source sends nothing.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import numpy.typing as npt

from zsd_replay.errors import ConfigError
from zsd_replay.recording.records import XbrSample
from zsd_replay.vehicle.j1939 import XBR_OFFSET, XBR_SCALE, AebsSystemState

__all__ = [
    "AebsMessage",
    "BrakeDemand",
    "BrakeEvent",
    "CanModelSpec",
    "CanTrace",
    "Dropout",
    "Signal",
    "SpeedMessage",
    "SpeedProfile",
    "SpeedSource",
    "XbrSample",
    "simulate_can",
]

NS = 1_000_000_000

# AEBS1 SPN 5671 values and the XBR SPN 2920 scaling, as vehicle/j1939.py defines them.
AEBS_READY = int(AebsSystemState.READY)
AEBS_COLLISION_WARNING = int(AebsSystemState.COLLISION_WARNING_ACTIVE)
AEBS_WARNING_WITH_BRAKING = int(AebsSystemState.COLLISION_WARNING_WITH_BRAKING)
AEBS_EMERGENCY_BRAKING = int(AebsSystemState.EMERGENCY_BRAKING_ACTIVE)
XBR_RESOLUTION = 1.0 / XBR_SCALE


class SpeedSource(str, enum.Enum):
    """Where a speed value came from."""

    CCVS1 = "ccvs1"
    OBD2 = "obd2"


@dataclass(frozen=True, slots=True)
class SpeedMessage:
    """One simulated speed message on the bus, before decoding.

    ``records.SpeedSample`` is what a reader decodes from it; ``speed_kmh`` is meaningless
    (0.0) when not ``valid``.
    """

    log_time: int
    source: SpeedSource
    speed_kmh: float
    valid: bool = True


@dataclass(frozen=True, slots=True)
class AebsMessage:
    """One simulated AEBS1 message on the bus: system state (SPN 5671), warning (SPN 5672)."""

    log_time: int
    system_state: int
    warning_level: int


Signal = SpeedMessage | AebsMessage | XbrSample


@dataclass(frozen=True, slots=True)
class BrakeEvent:
    """Ground truth of one injected brake demand and whether it was a false braking."""

    start_ns: int
    end_ns: int
    system_state: int
    false_braking: bool
    max_true_speed_kmh: float
    # The first time the truck truly moves while the demand is on (a demand held across a
    # launch), ns; None when it stands throughout or moves from the start.
    launch_ns: int | None = None


@dataclass(frozen=True, slots=True)
class Dropout:
    """A gap in ``[start_s, end_s)`` where the given sources send no messages at all."""

    start_s: float
    end_s: float
    sources: tuple[SpeedSource, ...] = (SpeedSource.CCVS1, SpeedSource.OBD2)


@dataclass(frozen=True, slots=True)
class BrakeDemand:
    """An AEB brake demand to inject: from ``start_s`` for ``duration_s``, state 6 or 7."""

    start_s: float
    duration_s: float
    system_state: int = AEBS_EMERGENCY_BRAKING


@dataclass(frozen=True, slots=True)
class CanModelSpec:
    """Rates, resolutions and faults of the simulated vehicle bus."""

    ccvs1: bool = True
    ccvs1_period_ms: float = 20.0
    ccvs1_zero_below_kmh: float = 3.0  # wheel-speed sensors see no pulses below this
    ccvs1_noise_kmh: float = 0.03
    obd2: bool = True
    obd2_period_ms: float = 100.0
    obd2_latency_ms: tuple[float, float] = (2.0, 12.0)  # request-to-response, uniform
    aebs_period_ms: float = 50.0
    xbr: bool = True
    xbr_period_ms: float = 20.0
    warning_lead_s: float = 0.3  # AEBS state 5 before a demand
    dropouts: tuple[Dropout, ...] = ()
    # None: one false demand in a standing/creeping span and one genuine demand in a moving span,
    # where the profile has them; () for none.
    brake_demands: tuple[BrakeDemand, ...] | None = None
    false_below_kmh: float = 3.0  # a demand while the truck is slower than this is false
    # Faults. From stuck_from_s on, every speed source repeats the value it had then.
    stuck_from_s: float | None = None
    # In [start_s, end_s), CCVS1 sends its speed as "not available" (0xFFFF).
    ccvs1_not_available: tuple[float, float] | None = None
    # Instead of the drawn demands: one from hold_lead_s before the first launch from
    # standing to hold_lead_s after it (an AEBS1 demand held while the truck pulls away).
    hold_across_launch: bool = False
    hold_lead_s: float = 1.0

    def validate(self) -> None:
        """Reject rates and thresholds that no bus would have."""
        for key in ("ccvs1_period_ms", "obd2_period_ms", "aebs_period_ms", "xbr_period_ms"):
            value = getattr(self, key)
            if not 1.0 <= value <= 10_000.0:
                raise ConfigError(f"can.{key}={value!r}: expected 1..10000 ms")
        for key in ("ccvs1_zero_below_kmh", "false_below_kmh"):
            value = getattr(self, key)
            if not 0.0 <= value <= 20.0:
                raise ConfigError(f"can.{key}={value!r}: expected 0..20 km/h")
        lo, hi = self.obd2_latency_ms
        if not 0.0 <= lo <= hi < self.obd2_period_ms:
            raise ConfigError(
                f"can.obd2_latency_ms={self.obd2_latency_ms!r}: need 0 <= min <= max < period"
            )
        for d in self.dropouts:
            if not 0.0 <= d.start_s < d.end_s:
                raise ConfigError(f"can.dropouts: {d!r}: need 0 <= start_s < end_s")
        if self.stuck_from_s is not None and self.stuck_from_s < 0.0:
            raise ConfigError(f"can.stuck_from_s={self.stuck_from_s!r}: expected >= 0")
        na = self.ccvs1_not_available
        if na is not None and not 0.0 <= na[0] < na[1]:
            raise ConfigError(f"can.ccvs1_not_available={na!r}: need 0 <= start_s < end_s")
        if not 0.1 <= self.hold_lead_s <= 10.0:
            raise ConfigError(f"can.hold_lead_s={self.hold_lead_s!r}: expected 0.1..10 s")
        for b in self.brake_demands or ():
            if b.system_state not in (AEBS_WARNING_WITH_BRAKING, AEBS_EMERGENCY_BRAKING):
                raise ConfigError(f"can.brake_demands: {b!r}: system_state must be 6 or 7")
            if b.start_s < 0.0 or b.duration_s <= 0.0:
                raise ConfigError(f"can.brake_demands: {b!r}: need start_s >= 0, duration_s > 0")


class SpeedProfile(Protocol):
    """The true speed over a clip."""

    @property
    def seconds(self) -> float:
        """Length of the profile."""
        ...

    def speed_kmh_at(self, t_s: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Return the true speed (km/h) at times ``t_s`` in seconds."""
        ...


@dataclass(frozen=True, slots=True)
class CanTrace:
    """All simulated messages in time order, and the brake ground truth."""

    signals: tuple[Signal, ...]
    brake_events: tuple[BrakeEvent, ...]


def _ticks(seconds: float, period_ms: float, phase_s: float) -> npt.NDArray[np.float64]:
    period = period_ms / 1000.0
    return np.arange(phase_s, seconds, period)


def _in_dropout(t_s: float, source: SpeedSource, dropouts: Sequence[Dropout]) -> bool:
    return any(d.start_s <= t_s < d.end_s and source in d.sources for d in dropouts)


def _spans(mask: npt.NDArray[np.bool_], dt: float) -> list[tuple[float, float]]:
    """Start and end times of the runs of ``True`` in a mask sampled every ``dt``."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    starts = np.flatnonzero(edges == 1)
    ends = np.flatnonzero(edges == -1)
    return [(s * dt, e * dt) for s, e in zip(starts, ends, strict=True)]


def _auto_demands(
    profile: SpeedProfile, spec: CanModelSpec, rng: np.random.Generator
) -> tuple[BrakeDemand, ...]:
    """One false demand while slow and one genuine demand while moving, where possible."""
    dt = 0.01
    t = np.arange(0.0, profile.seconds, dt)
    v = profile.speed_kmh_at(t)
    demands: list[BrakeDemand] = []
    margin = spec.warning_lead_s + 0.05
    for mask in (v < spec.false_below_kmh, v >= spec.false_below_kmh):
        spans = [(a, b) for a, b in _spans(mask, dt) if b - a >= margin + 0.5]
        if not spans:
            continue
        a, b = spans[int(rng.integers(len(spans)))]
        duration = float(min(rng.uniform(0.4, 1.0), b - a - margin))
        start = float(rng.uniform(a + margin, b - duration))
        level = int(rng.choice([AEBS_WARNING_WITH_BRAKING, AEBS_EMERGENCY_BRAKING]))
        demands.append(BrakeDemand(round(start, 3), round(duration, 3), level))
    return tuple(sorted(demands, key=lambda d: d.start_s))


def _launch_demand(profile: SpeedProfile, spec: CanModelSpec) -> tuple[BrakeDemand, ...]:
    """A demand from standing held across the launch after the longest stand.

    It starts ``hold_lead_s`` before the launch, or halfway through the stand when that
    is shorter (so the stand before it can be confirmed), and ends ``hold_lead_s`` after.
    """
    dt = 0.001
    t = np.arange(0.0, profile.seconds, dt)
    moving = profile.speed_kmh_at(t) > 0.0
    starts = np.flatnonzero(~moving[:-1] & moving[1:]) + 1
    stops = np.flatnonzero(moving[:-1] & ~moving[1:]) + 1
    best: tuple[float, float] | None = None  # (stand, launch), s
    for k in starts:
        before = stops[stops < k]
        stand = float(t[k] - (t[before[-1]] if len(before) else 0.0))
        if best is None or stand > best[0]:
            best = (stand, float(t[k]))
    if best is None:
        return ()
    stand, launch = best
    lead = min(spec.hold_lead_s, 0.5 * stand)
    return (BrakeDemand(round(launch - lead, 3), round(lead + spec.hold_lead_s, 3)),)


def _first_launch(profile: SpeedProfile, start_s: float, end_s: float) -> int | None:
    """The first time in ``[start_s, end_s)`` the truck moves after standing, ns; or None."""
    t = np.arange(start_s, end_s, 0.001)
    if len(t) < 2:
        return None
    moving = profile.speed_kmh_at(t) > 0.0
    if moving[0]:
        return None
    k = np.flatnonzero(moving)
    return _to_ns(float(t[k[0]])) if len(k) else None


def _xbr_demand(state: int) -> float:
    return -2.5 if state == AEBS_WARNING_WITH_BRAKING else -5.0


def _quantize_xbr(accel: float) -> float:
    raw = round((accel - XBR_OFFSET) / XBR_RESOLUTION)
    return raw * XBR_RESOLUTION + XBR_OFFSET


def _to_ns(t_s: float) -> int:
    return round(t_s * NS)


def simulate_can(profile: SpeedProfile, spec: CanModelSpec, *, seed: int = 0) -> CanTrace:
    """Every message of the simulated bus over ``profile``, deterministic per ``seed``."""
    spec.validate()
    rng = np.random.default_rng([seed, 5])
    seconds = profile.seconds
    signals: list[tuple[int, int, Signal]] = []  # (log_time, kind order, record)

    if spec.ccvs1:
        times = _ticks(
            seconds, spec.ccvs1_period_ms, float(rng.uniform(0.0, spec.ccvs1_period_ms)) / 1000
        )
        true_v = profile.speed_kmh_at(times)
        noise = rng.normal(0.0, spec.ccvs1_noise_kmh, len(times))
        held: float | None = None
        for t, v, n in zip(times, true_v, noise, strict=True):
            if _in_dropout(float(t), SpeedSource.CCVS1, spec.dropouts):
                continue
            if v < spec.ccvs1_zero_below_kmh:
                reading = 0.0
            else:
                reading = max(0.0, round((v + n) * 256.0) / 256.0)
            if spec.stuck_from_s is not None and t >= spec.stuck_from_s:
                held = reading if held is None else held
                reading = held
            na = spec.ccvs1_not_available
            if na is not None and na[0] <= t < na[1]:
                signals.append(
                    (_to_ns(t), 0, SpeedMessage(_to_ns(t), SpeedSource.CCVS1, 0.0, valid=False))
                )
                continue
            signals.append((_to_ns(t), 0, SpeedMessage(_to_ns(t), SpeedSource.CCVS1, reading)))

    if spec.obd2:
        polls = _ticks(seconds, spec.obd2_period_ms, 0.0)
        latency = rng.uniform(*spec.obd2_latency_ms, len(polls)) / 1000.0
        true_v = profile.speed_kmh_at(polls)
        held_obd: float | None = None
        for t, lat, v in zip(polls, latency, true_v, strict=True):
            answer = float(t + lat)
            if answer >= seconds or _in_dropout(answer, SpeedSource.OBD2, spec.dropouts):
                continue
            reading = float(min(255, math.floor(v)))
            if spec.stuck_from_s is not None and answer >= spec.stuck_from_s:
                held_obd = reading if held_obd is None else held_obd
                reading = held_obd
            signals.append(
                (_to_ns(answer), 1, SpeedMessage(_to_ns(answer), SpeedSource.OBD2, reading))
            )

    if spec.hold_across_launch:
        demands = _launch_demand(profile, spec)
    elif spec.brake_demands is None:
        demands = _auto_demands(profile, spec, rng)
    else:
        demands = spec.brake_demands
    events: list[BrakeEvent] = []
    for d in demands:
        end = min(d.start_s + d.duration_s, seconds)
        if d.start_s >= seconds:
            continue
        span = np.linspace(d.start_s, end, 64)
        vmax = float(np.max(profile.speed_kmh_at(span)))
        events.append(
            BrakeEvent(
                _to_ns(d.start_s),
                _to_ns(end),
                d.system_state,
                vmax < spec.false_below_kmh,
                vmax,
                _first_launch(profile, d.start_s, end),
            )
        )

    aebs_phase = float(rng.uniform(0.0, spec.aebs_period_ms)) / 1000.0
    for t in _ticks(seconds, spec.aebs_period_ms, aebs_phase):
        state, level = AEBS_READY, 0
        for d in demands:
            if d.start_s <= t < d.start_s + d.duration_s:
                state = d.system_state
                level = 3 if d.system_state == AEBS_EMERGENCY_BRAKING else 2
            elif d.start_s - spec.warning_lead_s <= t < d.start_s and state == AEBS_READY:
                state, level = AEBS_COLLISION_WARNING, 1
        signals.append((_to_ns(t), 2, AebsMessage(_to_ns(t), state, level)))

    if spec.xbr:
        for d in demands:
            target = _xbr_demand(d.system_state)
            for t in np.arange(
                d.start_s, min(d.start_s + d.duration_s, seconds), spec.xbr_period_ms / 1000
            ):
                # Jerk-limited onset: full demand after 0.2 s.
                ramp = min(1.0, (t - d.start_s) / 0.2 + 0.1)
                accel = _quantize_xbr(target * ramp)
                signals.append((_to_ns(t), 3, XbrSample(_to_ns(t), accel)))

    signals.sort(key=lambda item: (item[0], item[1]))
    return CanTrace(tuple(s for _, _, s in signals), tuple(events))
