"""The AEB gate: pass a brake request, or hold it back while the camera confirms a standing truck.

The gate sits between the AEB system and the brakes. It is pure, causal logic over
time-stamped records: it sees each detector result in time order (:meth:`AebGate.observe`),
each CAN speed sample (:class:`CanSpeedGuard`), and answers each brake message. It never
reads a clock, so a replay gives the same decisions every time.

When in doubt, brake. A request is **suppressed** only if all of these hold, and **passed**
otherwise:

1. there is a detector result at or before the request, and it is no older than
   ``stale_ns`` (else ``NO_RESULT`` / ``STALE``);
2. that newest result is valid and says ``static`` or ``vibration`` (else ``MOVING`` /
   ``UNKNOWN``; the detector's camera-health checks, a frozen, dark or blank image, make
   it unknown);
3. the standing span is confirmed: the detector has said standing, valid, with no gap
   between results longer than ``stale_ns``, from a first standing result to a later one at
   least ``confirm_ns`` after it (else ``NOT_CONFIRMED``);
4. no valid CAN speed above ``max_can_speed_kmh`` was seen in the last ``can_veto_ns``,
   nor within the time a truck needs to stop from it at :data:`BRAKING_MPS2` (else
   ``CAN_MOVING``): from the limit a truck needs more than a second to stop, from 60 km/h
   6.7 s, so a speed that was high a moment ago is evidence that the truck still moves;
5. a fresh (no older than ``speed_stale_ns``), valid CAN speed is known and is at most
   ``max_can_speed_kmh`` (else ``CAN_UNKNOWN``: a stale, invalid or "not available" speed
   is not evidence of a standstill, and neither is one source's speed while another's
   fresh sample is invalid), unless the vehicle has no CAN speed at all
   (``has_can_speed = false``), where the camera decides alone. Speeds are magnitudes
   (reversing is moving).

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

Every brake message is decided on its own (each AEBS1 message carrying a demand, each XBR
message demanding a deceleration, see :mod:`zsd_replay.gate.run`): a demand held back is
released at the first message after any condition above fails. Decisions depend only on
what was observed, not on earlier requests: :meth:`AebGate.decide` does not change state.
"""

from __future__ import annotations

import enum
import math
from collections import deque
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any, Literal

from zsd_replay.config import check_float, check_int
from zsd_replay.detector.result import DetectorResult, MotionState
from zsd_replay.errors import ConfigError
from zsd_replay.recording.records import SpeedJoin, SpeedSample
from zsd_replay.vehicle.j1939 import AebsState, WheelSpeed, XbrRequest

if TYPE_CHECKING:
    from zsd_replay.vehicle.obd2 import ObdSpeed  # imports python-can: not on replay's path

__all__ = [
    "BRAKING_MPS2",
    "AebGate",
    "BrakeRequestEvent",
    "CanSpeedGuard",
    "GateAction",
    "GateConfig",
    "GateDecision",
    "GateReason",
    "RequestKind",
    "brake_request_from_xbr",
    "brake_requests_from_aebs",
    "is_standing",
    "speed_sample",
    "stop_time_ns",
]

_MS = 1_000_000

RequestKind = Literal["aebs", "xbr"]
"""Where a brake request came from: an AEBS1 brake demand or an XBR message."""


def is_standing(result: DetectorResult) -> bool:
    """Whether ``result`` is a valid ``static`` or ``vibration`` answer."""
    return result.valid and result.state.standing


# --- configuration ------------------------------------------------------------------------------


BRAKING_MPS2 = 2.5
"""A truck's firm service braking: how fast a speed above the limit can fall to zero."""


_TOP_SPEED_KMH = 300.0  # above any truck's: what an infinite or absurd reading is held as


def stop_time_ns(speed_kmh: float, decel_mps2: float = BRAKING_MPS2) -> int:
    """How long a truck at ``speed_kmh`` needs to stop at ``decel_mps2``."""
    return math.ceil(speed_kmh / 3.6 / decel_mps2 * 1e9)


@dataclass(frozen=True, slots=True)
class GateConfig:
    """When the gate may suppress; see the module docstring for the rule.

    Every value has a physical range, checked here: a gate that could be configured to
    hold back brakes on stale evidence or at speed is refused in one line naming the key.
    """

    # 10 frames at 25 fps: a few frames of the detector's trajectory window.
    confirm_ns: int = 400 * _MS
    stale_ns: int = 200 * _MS  # 5 frames at 25 fps
    release_frames: int = 1
    max_can_speed_kmh: float = 10.0
    # A speed above the limit seen this recently vetoes: from 10 km/h a truck needs 1.1 s
    # to stop at 2.5 m/s^2, so 2 s covers it with margin.
    can_veto_ns: int = 2_000 * _MS
    # An older CAN speed is not known. CCVS1 comes every 100 ms; OBD-II is polled at
    # 2 Hz by default (record --obd-poll-hz), so a live speed is never older than 0.5 s.
    speed_stale_ns: int = 1_000 * _MS
    # False only for a vehicle with no CAN speed at all: then the camera decides alone.
    has_can_speed: bool = True

    def __post_init__(self) -> None:
        # At least 200 ms (five frames at 25 fps, one trajectory window) so that a single
        # frame can never confirm a stop; over 5 s is no safer, only slower.
        check_int("gate.confirm_ns", self.confirm_ns, 200 * _MS, 5_000 * _MS)
        # A result older than 0.5 s says nothing of now: a truck launching at 1.5 m/s^2
        # has moved 19 cm by then; under 40 ms (one frame at 25 fps) every frame is stale.
        check_int("gate.stale_ns", self.stale_ns, 40 * _MS, 500 * _MS)
        check_int("gate.release_frames", self.release_frames, 1, 5)
        # The gate exists for standstill; above walking pace CAN speed is right.
        check_float("gate.max_can_speed_kmh", self.max_can_speed_kmh, 0.0, 15.0)
        # Never under 2 s, nor under the time to stop from the limit at 2.5 m/s^2.
        veto_min = max(2_000 * _MS, stop_time_ns(self.max_can_speed_kmh))
        check_int("gate.can_veto_ns", self.can_veto_ns, veto_min, 60_000 * _MS)
        check_int("gate.speed_stale_ns", self.speed_stale_ns, 1, 2_000 * _MS)
        if not isinstance(self.has_can_speed, bool):
            raise ConfigError(f"gate.has_can_speed = {self.has_can_speed!r}: want true or false")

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
    CAN_UNKNOWN = "can_unknown"
    CONFIRMED_STANDING = "confirmed_standing"


def speed_sample(log_time: int, record: WheelSpeed | ObdSpeed) -> SpeedSample:
    """A :class:`SpeedSample` from a decoded CCVS1 wheel speed or an OBD-II PID 0x0D answer."""
    if not isinstance(record, WheelSpeed):  # an OBD-II PID 0x0D answer
        return SpeedSample(log_time, float(record.speed_kmh), "obd2")
    return SpeedSample(log_time, record.speed_kmh, "ccvs1")


@dataclass(frozen=True, slots=True)
class BrakeRequestEvent:
    """A brake request at ``log_time``: an AEBS1 brake demand or an XBR deceleration demand."""

    log_time: int
    kind: RequestKind
    detail: str = ""


def brake_requests_from_aebs(
    states: Iterable[tuple[int, AebsState]], *, edges_only: bool = False
) -> Iterator[BrakeRequestEvent]:
    """Brake requests from time-ordered ``(log_time, AebsState)`` pairs.

    A request at every AEBS1 frame that carries a brake demand: each is decided on its own,
    so that a demand held back at a standstill is released when the truck pulls away. With
    ``edges_only``, only where ``brake_demand`` rises (the AEB starts braking): for listing
    the moments a demand began, never for gating.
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

    def decide(
        self,
        request_time_ns: int,
        can_speed_kmh: float | None,
        *,
        recent_max_kmh: float | None = None,
    ) -> GateDecision:
        """Pass or suppress a brake request at ``request_time_ns`` (see the module docstring).

        ``can_speed_kmh`` is the fresh, valid CAN speed known at the request, None (or NaN)
        when none is: unknown, which passes unless the vehicle has no CAN speed at all.
        ``recent_max_kmh`` is the highest valid speed seen in the last ``can_veto_ns``
        (:class:`CanSpeedGuard` gives both).
        """
        if can_speed_kmh is not None and math.isnan(can_speed_kmh):
            can_speed_kmh = None
        if recent_max_kmh is not None and math.isnan(recent_max_kmh):
            recent_max_kmh = None
        limit = self.config.max_can_speed_kmh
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
        elif (can_speed_kmh is not None and can_speed_kmh > limit) or (
            recent_max_kmh is not None and recent_max_kmh > limit
        ):
            reason = GateReason.CAN_MOVING
        elif can_speed_kmh is None and self.config.has_can_speed:
            reason = GateReason.CAN_UNKNOWN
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


class CanSpeedGuard:
    """What the gate knows of the CAN speed at a time: the fresh one and the recent highest.

    Feed every speed sample, valid or not, in time order. Each source (CCVS1, OBD-II, each
    DBC message that carries a speed) is joined on its own by the one speed join
    (:class:`~zsd_replay.recording.records.SpeedJoin`: its newest sample, if valid and no
    older than ``speed_stale_ns``), and doubt wins between them:

    - :meth:`known` is None when no source has a fresh sample, or when any source's newest
      fresh sample is invalid ("not available", an error, NaN): a sensor that reports an
      error is doubt, whatever another says (a CCVS1 that reads "not available" is not
      made good by the next OBD-II answer). Else the highest of the sources' speeds.
    - Speeds are magnitudes: a signed signal reads reversing as negative, and a truck
      reversing at 12 km/h moves as fast as one driving forward.
    - :meth:`recent_max` is the highest valid speed whose veto still holds: every speed
      vetoes for ``can_veto_ns``, and one above the limit for as long as a truck needs to
      stop from it at :data:`BRAKING_MPS2` if that is longer (from 60 km/h, 6.7 s): a bus
      that reads 0 a moment after 60 km/h is a fault, not a truck that stopped. An infinite
      reading counts as above any limit.
    """

    def __init__(self, config: GateConfig | None = None) -> None:
        self.config = config if config is not None else GateConfig()
        self._joins: dict[tuple[str, int], SpeedJoin] = {}
        self._recent: deque[tuple[int, float]] = deque()
        self._held: tuple[int, float] | None = None  # (veto until, speed) of the longest hold

    def update(self, sample: SpeedSample) -> None:
        """Take the next speed sample."""
        # A DBC's speeds each come in their own frame: each is a source of its own.
        key = (sample.source, sample.arbitration_id if sample.source == "dbc" else 0)
        join = self._joins.get(key)
        if join is None:
            join = self._joins[key] = SpeedJoin(self.config.speed_stale_ns)
        join.update(sample)
        speed = sample.speed_kmh
        if speed is None or math.isnan(speed):
            return
        speed = abs(speed)
        self._recent.append((sample.log_time, speed))
        if speed > self.config.max_can_speed_kmh:
            until = sample.log_time + stop_time_ns(min(speed, _TOP_SPEED_KMH))
            if self._held is None or until > self._held[0]:
                self._held = (until, speed)

    def known(self, log_time: int) -> float | None:
        """The fresh, valid speed at ``log_time``, None when none is known or any is in doubt."""
        speeds = []
        for join in self._joins.values():
            if join.fresh(log_time) is None:
                continue  # this source is quiet: it says nothing now
            sample = join.at(log_time)
            if sample is None or sample.speed_kmh is None:
                return None  # fresh but invalid: doubt
            speeds.append(abs(sample.speed_kmh))
        return max(speeds) if speeds else None

    def recent_max(self, log_time: int) -> float | None:
        """The highest valid speed whose veto holds at ``log_time``.

        Any seen in ``(log_time - can_veto_ns, log_time]``, and one above the limit seen
        within the time to stop from it.
        """
        horizon = log_time - self.config.can_veto_ns
        while self._recent and self._recent[0][0] <= horizon:
            self._recent.popleft()
        speeds = [v for t, v in self._recent if t <= log_time]
        held = self._held
        if held is not None and held[0] > log_time:
            speeds.append(held[1])
        return max(speeds) if speeds else None
