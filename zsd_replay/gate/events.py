"""False-braking events: where CAN and the camera disagree, or a brake met a standing truck.

:func:`find_events` is pure, offline logic over time-ordered records. Each detector result is
joined with the newest CAN speed at or before its ``log_time`` (causal, as in the replay), each
brake request with the newest result and speed at or before it. Then, per kind:

- frame kinds (the two disagreements, ``LONG_UNKNOWN``): a *run* is consecutive results that
  all show the condition, with no gap between them longer than ``stale_ns``;
- request kinds (``BRAKE_AT_STANDSTILL``, ``GATE_SUPPRESSION``): each request is a run of one;
- runs of one kind whose gap (next start minus previous end) is at most ``merge_gap_ns`` are
  merged into one span, so a flickering disagreement is one event, not many;
- a disagreement span shorter than ``min_duration_ns`` (from its first to its last matching
  result) is dropped, so one frame never makes an event; an unknown span must last
  ``long_unknown_ns``. Request kinds are never debounced: one brake at standstill is an event.

Warm-up: the ``unknown`` results with reason ``warmup`` at the very start of the stream are
expected (the detector cannot answer before its trajectories fill) and are not reported as
``LONG_UNKNOWN`` unless ``include_warmup``; a warm-up later on (after a reset) is reported.
"""

from __future__ import annotations

import enum
import itertools
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

from zsd_replay.config import check_float, check_int
from zsd_replay.detector.result import DetectorResult, MotionState, UnknownReason
from zsd_replay.errors import ConfigError
from zsd_replay.gate.rule import (
    BrakeRequestEvent,
    GateDecision,
    is_standing,
)
from zsd_replay.recording.records import SpeedSample, SpeedSeries
from zsd_replay.timespec import format_seconds

__all__ = ["Event", "EventConfig", "EventKind", "Evidence", "find_events"]

_MS = 1_000_000


class EventKind(str, enum.Enum):
    """What an event is about."""

    CAN_ZERO_CAMERA_MOVING = "can_zero_camera_moving"
    CAN_MOVING_CAMERA_STANDING = "can_moving_camera_standing"
    BRAKE_AT_STANDSTILL = "brake_at_standstill"
    GATE_SUPPRESSION = "gate_suppression"
    LONG_UNKNOWN = "long_unknown"


_TEXT = {
    EventKind.CAN_ZERO_CAMERA_MOVING: "CAN says about 0 km/h, the camera sees motion",
    EventKind.CAN_MOVING_CAMERA_STANDING: "CAN shows speed, the camera says standing",
    EventKind.BRAKE_AT_STANDSTILL: "brake request while standing (false braking candidate)",
    EventKind.GATE_SUPPRESSION: "the gate held back brake requests",
    EventKind.LONG_UNKNOWN: "the camera could not tell",
}
_ORDER = {kind: i for i, kind in enumerate(EventKind)}
_FRAME_KINDS = (
    EventKind.CAN_ZERO_CAMERA_MOVING,
    EventKind.CAN_MOVING_CAMERA_STANDING,
    EventKind.LONG_UNKNOWN,
)


@dataclass(frozen=True, slots=True)
class EventConfig:
    """Thresholds of :func:`find_events`; see the module docstring for how they are used."""

    near_zero_kmh: float = 0.5  # CAN at or below this is "standing"
    moving_kmh: float = 2.0  # CAN at or above this is "moving"
    min_duration_ns: int = 200 * _MS  # a disagreement must last this long (5 frames at 25 fps)
    long_unknown_ns: int = 1_000 * _MS
    merge_gap_ns: int = 200 * _MS
    stale_ns: int = 200 * _MS  # an older result is no evidence; a longer gap breaks a run
    speed_stale_ns: int = 1_000 * _MS  # an older CAN speed counts as unknown
    include_warmup: bool = False

    def __post_init__(self) -> None:
        check_float("events.near_zero_kmh", self.near_zero_kmh, 0.0, 250.0)
        check_float("events.moving_kmh", self.moving_kmh, 0.0, 250.0)
        if self.moving_kmh <= self.near_zero_kmh:
            raise ConfigError(
                f"events.moving_kmh = {self.moving_kmh!r}: must be above "
                f"events.near_zero_kmh = {self.near_zero_kmh!r}"
            )
        check_int("events.min_duration_ns", self.min_duration_ns, 0, 60_000 * _MS)
        check_int("events.long_unknown_ns", self.long_unknown_ns, 0, 3_600_000 * _MS)
        check_int("events.merge_gap_ns", self.merge_gap_ns, 0, 60_000 * _MS)
        check_int("events.stale_ns", self.stale_ns, 1, 10_000 * _MS)
        check_int("events.speed_stale_ns", self.speed_stale_ns, 1, 60_000 * _MS)
        if not isinstance(self.include_warmup, bool):
            raise ConfigError(f"events.include_warmup = {self.include_warmup!r}: must be a bool")

    @classmethod
    def from_mapping(cls, table: Mapping[str, Any]) -> EventConfig:
        """Parse an ``[events]`` TOML table; every bad or unknown key is a ConfigError."""
        names = {f.name for f in fields(cls)}
        for key in table:
            if key not in names:
                allowed = ", ".join(sorted(names))
                raise ConfigError(f"events.{key}: unknown key (allowed: {allowed})")
        return cls(**table)


@dataclass(frozen=True, slots=True)
class Evidence:
    """What a person needs to judge an event, gathered over its span."""

    frames: int = 0  # detector results in the span that show the condition (or were joined)
    requests: int = 0  # brake requests (or, for GATE_SUPPRESSION, suppressed ones) in the span
    mean_can_speed_kmh: float | None = None  # over the joined, known CAN speeds
    max_can_speed_kmh: float | None = None
    states: tuple[MotionState, ...] = ()  # distinct detector states, in the order first seen
    max_mean_displacement_px: float | None = None
    unknown_reasons: tuple[UnknownReason, ...] = ()  # distinct, in the order first seen
    request_kinds: tuple[str, ...] = ()  # distinct, in the order first seen

    def to_json(self) -> dict[str, Any]:
        """The JSON object of this evidence."""
        return {
            "frames": self.frames,
            "requests": self.requests,
            "mean_can_speed_kmh": self.mean_can_speed_kmh,
            "max_can_speed_kmh": self.max_can_speed_kmh,
            "states": [s.value for s in self.states],
            "max_mean_displacement_px": self.max_mean_displacement_px,
            "unknown_reasons": [r.value for r in self.unknown_reasons],
            "request_kinds": list(self.request_kinds),
        }


@dataclass(frozen=True, slots=True)
class Event:
    """A span worth looking at, ``start_ns <= end_ns`` in log time."""

    start_ns: int
    end_ns: int
    kind: EventKind
    evidence: Evidence

    @property
    def duration_ns(self) -> int:
        """``end_ns - start_ns``."""
        return self.end_ns - self.start_ns

    def summary(self, origin_ns: int = 0) -> str:
        """One line for a person; times in seconds since ``origin_ns`` (e.g. the first frame)."""
        ev = self.evidence
        start = format_seconds(self.start_ns - origin_ns)
        end = format_seconds(self.end_ns - origin_ns)
        parts = [f"{start}-{end} s ({self.duration_ns / 1e9:.3f} s) {self.kind.value}"]
        parts.append(f": {_TEXT[self.kind]}")
        facts = [f"{ev.frames} frames"] if ev.frames else []
        if ev.requests:
            facts.append(f"{ev.requests} requests ({'/'.join(ev.request_kinds)})")
        if ev.mean_can_speed_kmh is not None and ev.max_can_speed_kmh is not None:
            facts.append(
                f"CAN mean {ev.mean_can_speed_kmh:.1f} km/h (max {ev.max_can_speed_kmh:.1f})"
            )
        else:
            facts.append("CAN speed unknown")
        if ev.states:
            facts.append("camera " + "/".join(s.value for s in ev.states))
        if ev.max_mean_displacement_px is not None:
            facts.append(f"max mean displacement {ev.max_mean_displacement_px:.2f} px")
        if ev.unknown_reasons:
            facts.append("reasons " + "/".join(r.value for r in ev.unknown_reasons))
        return "".join(parts) + "; " + ", ".join(facts)

    def to_json(self) -> dict[str, Any]:
        """The JSON object of this event."""
        return {
            "start_ns": self.start_ns,
            "end_ns": self.end_ns,
            "kind": self.kind.value,
            "evidence": self.evidence.to_json(),
        }


# --- the finder ---------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class _Point:
    """One joined observation that shows an event's condition."""

    log_time: int
    state: MotionState | None
    result: DetectorResult | None
    speed_kmh: float | None
    request_kind: str | None = None


def _distinct(values: Iterable[Any]) -> tuple[Any, ...]:
    return tuple(dict.fromkeys(values))


def _evidence(points: Sequence[_Point]) -> Evidence:
    results = _distinct(p.result for p in points if p.result is not None)
    speeds = [p.speed_kmh for p in points if p.speed_kmh is not None]
    displacements = [r.mean_displacement_px for r in results]
    return Evidence(
        frames=len(results),
        requests=sum(1 for p in points if p.request_kind is not None),
        mean_can_speed_kmh=sum(speeds) / len(speeds) if speeds else None,
        max_can_speed_kmh=max(speeds) if speeds else None,
        states=_distinct(p.state for p in points if p.state is not None),
        max_mean_displacement_px=max(displacements) if displacements else None,
        unknown_reasons=_distinct(r.reason for r in results if r.reason is not UnknownReason.NONE),
        request_kinds=_distinct(p.request_kind for p in points if p.request_kind is not None),
    )


def _speed_at(speeds: Sequence[SpeedSample], stale_ns: int) -> Callable[[int], float | None]:
    """The known CAN speed (km/h) at each time, for queries in non-decreasing time."""
    series = SpeedSeries(speeds, stale_ns)

    def at(t: int) -> float | None:
        known = series.at(t)
        return None if known is None else known.speed_kmh

    return at


def _check_order(items: Sequence[Any], what: str) -> None:
    for prev, cur in itertools.pairwise(items):
        if cur.log_time < prev.log_time:
            raise ValueError(
                f"{what} out of order: log_time {cur.log_time!r} after {prev.log_time!r}"
            )


def _frame_kind(
    result: DetectorResult, speed: float | None, config: EventConfig
) -> EventKind | None:
    if not result.valid or result.state is MotionState.UNKNOWN:
        return EventKind.LONG_UNKNOWN
    if speed is None:
        return None
    if result.state is MotionState.MOVING and speed <= config.near_zero_kmh:
        return EventKind.CAN_ZERO_CAMERA_MOVING
    if is_standing(result) and speed >= config.moving_kmh:
        return EventKind.CAN_MOVING_CAMERA_STANDING
    return None


def _frame_runs(
    results: Sequence[DetectorResult], speeds: Sequence[SpeedSample], config: EventConfig
) -> dict[EventKind, list[list[_Point]]]:
    runs: dict[EventKind, list[list[_Point]]] = {kind: [] for kind in _FRAME_KINDS}
    speed_at = _speed_at(speeds, config.speed_stale_ns)
    warming_up = not config.include_warmup
    previous: tuple[EventKind | None, int] | None = None
    for result in results:
        speed = speed_at(result.log_time)
        kind = _frame_kind(result, speed, config)
        if warming_up and kind is EventKind.LONG_UNKNOWN and result.reason is UnknownReason.WARMUP:
            previous = None
            continue
        warming_up = False
        if kind is not None:
            point = _Point(result.log_time, result.state, result, speed)
            if (
                previous is not None
                and previous[0] is kind
                and result.log_time - previous[1] <= config.stale_ns
            ):
                runs[kind][-1].append(point)
            else:
                runs[kind].append([point])
        previous = (kind, result.log_time)
    return runs


def _brake_points(
    requests: Sequence[BrakeRequestEvent],
    results: Sequence[DetectorResult],
    speeds: Sequence[SpeedSample],
    config: EventConfig,
) -> list[list[_Point]]:
    runs: list[list[_Point]] = []
    speed_at = _speed_at(speeds, config.speed_stale_ns)
    i = 0
    for request in requests:
        while i < len(results) and results[i].log_time <= request.log_time:
            i += 1
        newest = results[i - 1] if i > 0 else None
        if newest is not None and request.log_time - newest.log_time > config.stale_ns:
            newest = None
        speed = speed_at(request.log_time)
        camera_standing = newest is not None and is_standing(newest)
        can_zero = speed is not None and speed <= config.near_zero_kmh
        if camera_standing or can_zero:
            state = newest.state if newest is not None else None
            runs.append([_Point(request.log_time, state, newest, speed, request.kind)])
    return runs


def _merge(runs: list[list[_Point]], gap_ns: int) -> list[list[_Point]]:
    merged: list[list[_Point]] = []
    for run in runs:
        if merged and run[0].log_time - merged[-1][-1].log_time <= gap_ns:
            merged[-1].extend(run)
        else:
            merged.append(list(run))
    return merged


def find_events(
    results: Iterable[DetectorResult],
    speeds: Iterable[SpeedSample],
    brake_requests: Iterable[BrakeRequestEvent],
    gate_decisions: Iterable[GateDecision] = (),
    config: EventConfig | None = None,
) -> list[Event]:
    """All events in the streams, sorted by start time (then kind, then end).

    Each stream must be in non-decreasing ``log_time``; see the module docstring for the rules.
    """
    config = config if config is not None else EventConfig()
    result_list = list(results)
    speed_list = list(speeds)
    request_list = list(brake_requests)
    decision_list = list(gate_decisions)
    _check_order(result_list, "detector results")
    _check_order(speed_list, "speed samples")
    _check_order(request_list, "brake requests")
    _check_order(decision_list, "gate decisions")

    runs = _frame_runs(result_list, speed_list, config)
    runs[EventKind.BRAKE_AT_STANDSTILL] = _brake_points(
        request_list, result_list, speed_list, config
    )
    runs[EventKind.GATE_SUPPRESSION] = [
        [_Point(d.log_time, d.detector_state, None, d.can_speed_kmh, d.request_kind or "request")]
        for d in decision_list
        if d.suppressed
    ]
    min_duration = {
        EventKind.CAN_ZERO_CAMERA_MOVING: config.min_duration_ns,
        EventKind.CAN_MOVING_CAMERA_STANDING: config.min_duration_ns,
        EventKind.LONG_UNKNOWN: config.long_unknown_ns,
        EventKind.BRAKE_AT_STANDSTILL: 0,
        EventKind.GATE_SUPPRESSION: 0,
    }
    events: list[Event] = []
    for kind, kind_runs in runs.items():
        for span in _merge(kind_runs, config.merge_gap_ns):
            start, end = span[0].log_time, span[-1].log_time
            if end - start >= min_duration[kind]:
                events.append(Event(start, end, kind, _evidence(span)))
    events.sort(key=lambda e: (e.start_ns, _ORDER[e.kind], e.end_ns))
    return events
