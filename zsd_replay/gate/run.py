"""The gate run over a recording's brake messages, causal, as it would run on the truck.

:class:`GateRun` takes the typed records of a recording in log-time order (detector
results, vehicle speeds, AEBS1 states, XBR messages) and decides each brake message with
the results seen so far and the CAN speed known then
(:class:`~zsd_replay.gate.rule.CanSpeedGuard`, built on the one speed join). Replay runs
it beside the detector, review runs it over stored results, and :func:`run_gate` runs it
over three given streams.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import replace
from typing import TypeVar

from zsd_replay.detector.result import DetectorResult
from zsd_replay.gate.rule import (
    AebGate,
    BrakeRequestEvent,
    CanSpeedGuard,
    GateConfig,
    GateDecision,
)
from zsd_replay.recording.records import AebSample, SpeedSample, XbrSample

__all__ = ["GateRun", "run_gate"]


class GateRun:
    """The AEB gate as a filter over the brake-command stream, in log-time order.

    Every AEBS1 message that carries a brake demand and every XBR message that demands a
    deceleration is a request, decided on its own with the results seen so far and the
    CAN speed known then (:class:`~zsd_replay.gate.rule.CanSpeedGuard`): causal, as on the
    truck, and a demand held back is released at the first message after the camera says
    moving or unknown, the result goes stale or the CAN speed rises. ``decisions`` holds
    every message's decision; ``changes`` only those that differ from the one before for
    the same kind of request (or start a new demand), which is what a results file records
    so that a 20 Hz demand does not flood it.
    """

    def __init__(self, config: GateConfig | None = None) -> None:
        self.gate = AebGate(config)
        self.guard = CanSpeedGuard(self.gate.config)
        self.speeds: list[SpeedSample] = []
        self.requests: list[BrakeRequestEvent] = []
        self.decisions: list[GateDecision] = []
        self.changes: list[GateDecision] = []
        self._previous: dict[str, GateDecision | None] = {"aebs": None, "xbr": None}

    @property
    def held_back(self) -> int:
        """How many brake messages were held back."""
        return sum(d.suppressed for d in self.decisions)

    def observe(self, result: DetectorResult) -> None:
        """A detector result, in time order."""
        self.gate.observe(result)

    def speed(self, sample: SpeedSample) -> None:
        """A vehicle speed sample (valid or not), in time order."""
        self.speeds.append(sample)
        self.guard.update(sample)

    def aeb(self, sample: AebSample) -> GateDecision | None:
        """An AEBS1 state; its decision when it carries a brake demand."""
        if not sample.brake_demand:
            self._previous["aebs"] = None  # the demand ended: the next one starts anew
            return None
        detail = f"system_state={sample.system_state}"
        return self.request(BrakeRequestEvent(sample.log_time, "aebs", detail))

    def xbr(self, sample: XbrSample) -> GateDecision | None:
        """An XBR message; its decision when it demands a deceleration."""
        if not sample.accel_mps2 < 0.0:  # NaN is no demand either
            self._previous["xbr"] = None
            return None
        detail = f"accel={sample.accel_mps2:.3f} m/s^2"
        return self.request(BrakeRequestEvent(sample.log_time, "xbr", detail))

    def record(self, record: object) -> GateDecision | None:
        """Any record: results, speeds and brake messages go where they belong, others pass."""
        if isinstance(record, SpeedSample):
            self.speed(record)
        elif isinstance(record, AebSample):
            return self.aeb(record)
        elif isinstance(record, XbrSample):
            return self.xbr(record)
        elif isinstance(record, DetectorResult):
            self.observe(record)
        return None

    def request(self, request: BrakeRequestEvent) -> GateDecision:
        """Decide one brake message with what has been seen up to its time."""
        t = request.log_time
        decision = replace(
            self.gate.decide(t, self.guard.known(t), recent_max_kmh=self.guard.recent_max(t)),
            request_kind=request.kind,
        )
        self.requests.append(request)
        self.decisions.append(decision)
        previous = self._previous.get(request.kind)
        if previous is None or (previous.action, previous.reason) != (
            decision.action,
            decision.reason,
        ):
            self.changes.append(decision)
        self._previous[request.kind] = decision
        return decision


_T = TypeVar("_T", DetectorResult, SpeedSample, BrakeRequestEvent)


def _ordered(items: Iterable[_T], what: str) -> Iterator[_T]:
    last: int | None = None
    for item in items:
        if last is not None and item.log_time < last:
            raise ValueError(f"{what} out of order: log_time {item.log_time!r} after {last!r}")
        last = item.log_time
        yield item


def run_gate(
    results: Iterable[DetectorResult],
    requests: Iterable[BrakeRequestEvent],
    speeds: Iterable[SpeedSample] = (),
    *,
    config: GateConfig | None = None,
) -> list[GateDecision]:
    """The gate's decision for each request, in request order, from three time-ordered streams.

    Causal, as in a live truck: a request at ``t`` sees the results and the CAN speed with
    ``log_time <= t`` and nothing later. Each stream must be in non-decreasing ``log_time``.
    """
    run = GateRun(config)
    result_iter = _ordered(results, "detector results")
    speed_iter = _ordered(speeds, "speed samples")
    next_result = next(result_iter, None)
    next_speed = next(speed_iter, None)
    for request in _ordered(requests, "brake requests"):
        while next_result is not None and next_result.log_time <= request.log_time:
            run.observe(next_result)
            next_result = next(result_iter, None)
        while next_speed is not None and next_speed.log_time <= request.log_time:
            run.speed(next_speed)
            next_speed = next(speed_iter, None)
        run.request(request)
    return run.decisions
