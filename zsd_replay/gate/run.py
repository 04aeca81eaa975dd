"""The gate run over a recording's brake messages, causal, as it would run on the truck.

:class:`GateRun` takes the typed records of a recording in log-time order (detector
results, vehicle speeds, AEBS1 states, XBR messages) and decides each brake request with the
results seen so far and the speed known then (the one speed join,
:class:`~zsd_replay.recording.records.SpeedJoin`). Replay runs it beside the detector,
review runs it over stored results, and :func:`run_gate` runs it over three given streams.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import replace
from typing import TypeVar

from zsd_replay.detector.result import DetectorResult
from zsd_replay.gate.rule import AebGate, BrakeRequestEvent, GateConfig, GateDecision
from zsd_replay.recording.records import AebSample, SpeedJoin, SpeedSample, XbrSample

__all__ = ["DEFAULT_SPEED_STALE_NS", "GateRun", "run_gate"]

DEFAULT_SPEED_STALE_NS = 1_000_000_000
"""A CAN speed older than this at a request is not known (the replay's join uses the same)."""


class GateRun:
    """The AEB gate over time-ordered records: results, speeds, AEBS1 and XBR messages.

    An AEBS1 brake demand is a request where it rises; an XBR message demanding a
    deceleration is a request every time it is sent. Each is decided with the results seen
    so far and the newest CAN speed known then: causal, as on the truck.
    """

    def __init__(
        self, config: GateConfig | None = None, *, speed_stale_ns: int = DEFAULT_SPEED_STALE_NS
    ) -> None:
        self.gate = AebGate(config)
        self.speed_join = SpeedJoin(speed_stale_ns)
        self.speeds: list[SpeedSample] = []
        self.requests: list[BrakeRequestEvent] = []
        self.decisions: list[GateDecision] = []
        self._demanding = False

    def observe(self, result: DetectorResult) -> None:
        """A detector result, in time order."""
        self.gate.observe(result)

    def speed(self, sample: SpeedSample) -> None:
        """A vehicle speed sample, in time order."""
        self.speeds.append(sample)
        self.speed_join.update(sample)

    def aeb(self, sample: AebSample) -> GateDecision | None:
        """An AEBS1 state; the decision when its brake demand rises."""
        rising = sample.brake_demand and not self._demanding
        self._demanding = sample.brake_demand
        if not rising:
            return None
        detail = f"system_state={sample.system_state}"
        return self.request(BrakeRequestEvent(sample.log_time, "aebs", detail))

    def xbr(self, sample: XbrSample) -> GateDecision | None:
        """An XBR message; the decision when it demands a deceleration."""
        if sample.accel_mps2 >= 0.0:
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
        """Decide one brake request with what has been seen up to its time."""
        known = self.speed_join.at(request.log_time)
        can = None if known is None else known.speed_kmh
        decision = replace(self.gate.decide(request.log_time, can), request_kind=request.kind)
        self.requests.append(request)
        self.decisions.append(decision)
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
    speed_stale_ns: int = DEFAULT_SPEED_STALE_NS,
) -> list[GateDecision]:
    """The gate's decision for each request, in request order, from three time-ordered streams.

    Causal, as in a live truck: a request at ``t`` sees the results and the CAN speed with
    ``log_time <= t`` and nothing later. Each stream must be in non-decreasing ``log_time``.
    """
    run = GateRun(config, speed_stale_ns=speed_stale_ns)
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
