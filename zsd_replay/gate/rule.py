"""The AEB gate: pass a brake request, or hold it back while the camera confirms a standing truck.

The gate sits between the AEB system and the brakes. It is pure, causal logic over
time-stamped records: it sees each detector result in time order (:meth:`AebGate.observe`)
and answers each brake request with the newest CAN speed (:meth:`AebGate.decide`). It never
reads a clock, so a replay gives the same decisions every time.

The rule (the spec's "suppress only while the detector has said static or vibration for a
confirmed span; moving or unknown always pass", and the detector's fail-safe rule):

A request is **suppressed** only if all of these hold, and **passed** otherwise:

1. there is a detector result at or before the request, and it is no older than
   ``stale_ns`` (else ``NO_RESULT`` / ``STALE``);
2. that newest result is valid and says ``static`` or ``vibration`` (else ``MOVING`` /
   ``UNKNOWN``);
3. the standing span is confirmed: the detector has said standing, valid, with no gap
   between results longer than ``stale_ns``, from a first standing result to a later one at
   least ``confirm_ns`` after it (else ``NOT_CONFIRMED``);
4. the CAN speed, where one is known, is at most ``max_can_speed_kmh`` (else
   ``CAN_MOVING``).

Hysteresis only ever delays *entering* suppression, never passing:

- Entering needs the whole confirm span: one standing frame after motion never suppresses.
- A ``moving`` result, a gap longer than ``stale_ns`` or, before confirmation, any result that
  is not valid standing, ends the standing span at once: confirmation starts again from zero.
- Once confirmed, ``release_frames`` is how many consecutive *unknown* (or invalid) results
  end the confirmation. Each of those results passes every request made while it is the
  newest (rule 2), so the knob cannot delay a pass; it only lets suppression resume without
  a fresh confirm span when the camera was blind for fewer than ``release_frames`` frames in
  the middle of a confirmed stop. The default, 1, is strict: the first unknown result ends
  the confirmation. ``moving`` is never tolerated.

Decisions depend only on the results observed, not on earlier requests: :meth:`decide` does
not change the gate's state.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, fields
from typing import Any, Literal

from zsd_replay.config import check_float, check_int
from zsd_replay.detector.result import DetectorResult, MotionState
from zsd_replay.errors import ConfigError
from zsd_replay.recording.records import SpeedSample
from zsd_replay.vehicle.j1939 import AebsState, WheelSpeed, XbrRequest
from zsd_replay.vehicle.obd2 import ObdSpeed

__all__ = [
    "AebGate",
    "BrakeRequestEvent",
    "GateAction",
    "GateConfig",
    "GateDecision",
    "GateReason",
    "RequestKind",
    "brake_request_from_xbr",
    "brake_requests_from_aebs",
    "is_standing",
    "speed_sample",
]

_MS = 1_000_000

RequestKind = Literal["aebs", "xbr"]
"""Where a brake request came from: an AEBS1 brake demand or an XBR message."""


def is_standing(result: DetectorResult) -> bool:
    """Whether ``result`` is a valid ``static`` or ``vibration`` answer."""
    return result.valid and result.state.standing


# --- configuration ------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class GateConfig:
    """When the gate may suppress; see the module docstring for the rule."""

    # 10 frames at 25 fps: a few frames of the detector's trajectory window.
    confirm_ns: int = 400 * _MS
    stale_ns: int = 200 * _MS  # 5 frames at 25 fps
    release_frames: int = 1
    max_can_speed_kmh: float = 10.0

    def __post_init__(self) -> None:
        # confirm_ns > 0 so that a single frame can never confirm a stop.
        check_int("gate.confirm_ns", self.confirm_ns, 1, 60_000 * _MS)
        check_int("gate.stale_ns", self.stale_ns, 1, 10_000 * _MS)
        check_int("gate.release_frames", self.release_frames, 1, 50)
        check_float("gate.max_can_speed_kmh", self.max_can_speed_kmh, 0.0, 250.0)

    @classmethod
    def from_mapping(cls, table: Mapping[str, Any]) -> GateConfig:
        """Parse a ``[gate]`` TOML table; every bad or unknown key is a ConfigError."""
        names = {f.name for f in fields(cls)}
        for key in table:
            if key not in names:
                raise ConfigError(f"gate.{key}: unknown key (allowed: {', '.join(sorted(names))})")
        return cls(**table)


# --- records ------------------------------------------------------------------------------------


class GateAction(str, enum.Enum):
    """What the gate does with a brake request."""

    PASS = "pass"
    SUPPRESS = "suppress"


class GateReason(str, enum.Enum):
    """Why the gate decided as it did; only ``CONFIRMED_STANDING`` goes with SUPPRESS."""

    NO_RESULT = "no_result"
    STALE = "stale"
    MOVING = "moving"
    UNKNOWN = "unknown"
    NOT_CONFIRMED = "not_confirmed"
    CAN_MOVING = "can_moving"
    CONFIRMED_STANDING = "confirmed_standing"


def speed_sample(log_time: int, record: WheelSpeed | ObdSpeed) -> SpeedSample:
    """A :class:`SpeedSample` from a decoded CCVS1 wheel speed or an OBD-II PID 0x0D answer."""
    if isinstance(record, ObdSpeed):
        return SpeedSample(log_time, float(record.speed_kmh), "obd2")
    return SpeedSample(log_time, record.speed_kmh, "ccvs1")


@dataclass(frozen=True, slots=True)
class BrakeRequestEvent:
    """A brake request at ``log_time``: an AEBS1 brake demand or an XBR deceleration demand."""

    log_time: int
    kind: RequestKind
    detail: str = ""


def brake_requests_from_aebs(
    states: Iterable[tuple[int, AebsState]], *, edges_only: bool = True
) -> Iterator[BrakeRequestEvent]:
    """Brake requests from time-ordered ``(log_time, AebsState)`` pairs.

    With ``edges_only`` a request is made where ``brake_demand`` rises (the AEB starts
    braking); without it, at every AEBS1 frame that carries a brake demand.
    """
    demanding = False
    for log_time, state in states:
        demand = state.brake_demand
        if demand and not (edges_only and demanding):
            detail = f"system_state={state.system_state} warning_level={state.warning_level}"
            yield BrakeRequestEvent(log_time, "aebs", detail)
        demanding = demand


def brake_request_from_xbr(log_time: int, request: XbrRequest) -> BrakeRequestEvent | None:
    """A brake request from an XBR message; None unless it demands a deceleration (< 0)."""
    if request.accel_mps2 is None or request.accel_mps2 >= 0.0:
        return None
    detail = f"accel={request.accel_mps2:.3f} m/s^2 priority={request.priority}"
    return BrakeRequestEvent(log_time, "xbr", detail)


@dataclass(frozen=True, slots=True)
class GateDecision:
    """The gate's answer to one brake request."""

    log_time: int  # the request's time
    action: GateAction
    reason: GateReason
    detector_state: MotionState | None  # of the newest result at or before the request
    standing_since_ns: int | None  # first result of the current standing span, if any
    can_speed_kmh: float | None
    result_log_time: int | None = None  # the newest result's time, None if there was none
    request_kind: RequestKind | None = None  # set by run_gate; decide() does not know it

    @property
    def suppressed(self) -> bool:
        """Whether the request was held back."""
        return self.action is GateAction.SUPPRESS

    def to_json(self) -> dict[str, Any]:
        """The JSON object of this decision."""
        return {
            "log_time": self.log_time,
            "action": self.action.value,
            "reason": self.reason.value,
            "detector_state": None if self.detector_state is None else self.detector_state.value,
            "standing_since_ns": self.standing_since_ns,
            "can_speed_kmh": self.can_speed_kmh,
            "result_log_time": self.result_log_time,
            "request_kind": self.request_kind,
        }


# --- the gate -----------------------------------------------------------------------------------


class AebGate:
    """The stateful, causal gate: feed results with :meth:`observe`, ask with :meth:`decide`."""

    def __init__(self, config: GateConfig | None = None) -> None:
        self.config = config if config is not None else GateConfig()
        self._last: DetectorResult | None = None
        self._standing_since: int | None = None
        self._confirmed = False
        self._misses = 0  # consecutive unknown results while confirmed

    @property
    def standing_since_ns(self) -> int | None:
        """The first result of the current standing span, None when there is none."""
        return self._standing_since

    @property
    def confirmed(self) -> bool:
        """Whether the current standing span has lasted ``confirm_ns``."""
        return self._confirmed

    def _reset(self) -> None:
        self._standing_since = None
        self._confirmed = False
        self._misses = 0

    def observe(self, result: DetectorResult) -> None:
        """Take the next detector result; results must come in non-decreasing ``log_time``."""
        last = self._last
        if last is not None:
            if result.log_time < last.log_time:
                raise ValueError(
                    f"detector results out of order: log_time {result.log_time!r} "
                    f"after {last.log_time!r}"
                )
            if result.log_time - last.log_time > self.config.stale_ns:
                self._reset()  # no evidence in between: the truck may have moved
        if is_standing(result):
            if self._standing_since is None:
                self._standing_since = result.log_time
            self._misses = 0
            if result.log_time - self._standing_since >= self.config.confirm_ns:
                self._confirmed = True
        elif result.state is MotionState.MOVING:
            self._reset()
        elif self._confirmed and self._misses + 1 < self.config.release_frames:
            self._misses += 1
        else:
            self._reset()
        self._last = result

    def decide(self, request_time_ns: int, can_speed_kmh: float | None) -> GateDecision:
        """Pass or suppress a brake request at ``request_time_ns`` (see the module docstring).

        ``can_speed_kmh`` is the newest CAN speed, None (or NaN) when none is known; an
        unknown CAN speed does not veto, the camera decides.
        """
        if can_speed_kmh is not None and math.isnan(can_speed_kmh):
            can_speed_kmh = None
        last = self._last
        if last is None:
            return GateDecision(
                request_time_ns, GateAction.PASS, GateReason.NO_RESULT, None, None, can_speed_kmh
            )
        if last.log_time > request_time_ns:
            raise ValueError(
                f"not causal: request at {request_time_ns!r} after a result at {last.log_time!r}"
            )
        if request_time_ns - last.log_time > self.config.stale_ns:
            reason = GateReason.STALE
        elif last.state is MotionState.MOVING:
            reason = GateReason.MOVING
        elif not is_standing(last):
            reason = GateReason.UNKNOWN
        elif not self._confirmed:
            reason = GateReason.NOT_CONFIRMED
        elif can_speed_kmh is not None and can_speed_kmh > self.config.max_can_speed_kmh:
            reason = GateReason.CAN_MOVING
        else:
            reason = GateReason.CONFIRMED_STANDING
        action = GateAction.SUPPRESS if reason is GateReason.CONFIRMED_STANDING else GateAction.PASS
        return GateDecision(
            log_time=request_time_ns,
            action=action,
            reason=reason,
            detector_state=last.state,
            standing_since_ns=self._standing_since,
            can_speed_kmh=can_speed_kmh,
            result_log_time=last.log_time,
        )
