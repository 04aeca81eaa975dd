"""A recording's messages as typed records, decoded once, by topic and schema.

Every consumer of a recording (replay, review, the gate, evaluation, the viewer) reads the
vehicle speed, the AEB state, the brake requests, the stored results and the labels through
:func:`decode`, so a schema is checked and a field is read in one place. A record is a
frozen dataclass with the message's ``log_time``; a message of a topic whose schema is not
the one ``topics.SCHEMA_BY_TOPIC`` names is not decoded (it is some other tool's message
under a name we use).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

from zsd_replay.detector.result import DetectorResult
from zsd_replay.recording import messages as pb
from zsd_replay.recording import topics as t
from zsd_replay.recording.convert import detector_result_from_proto, motion_state_from_proto

if TYPE_CHECKING:
    from zsd_replay.recording.reader import RecordedMessage, RecordingReader

__all__ = [
    "SPEED_SOURCE_NAMES",
    "SPEED_STALE_NS",
    "UNTEXTURED",
    "VEHICLE_TOPICS",
    "AebSample",
    "LabelRecord",
    "Record",
    "ResultRecord",
    "SpeedJoin",
    "SpeedSample",
    "SpeedSeries",
    "Truth",
    "XbrSample",
    "decode",
    "present",
    "read_labels",
    "speed_source_name",
]

SPEED_SOURCE_NAMES: Mapping[int, str] = MappingProxyType(
    {
        pb.SpeedSource.SPEED_SOURCE_CCVS1: "ccvs1",
        pb.SpeedSource.SPEED_SOURCE_OBD2: "obd2",
        pb.SpeedSource.SPEED_SOURCE_DBC: "dbc",
        pb.SpeedSource.SPEED_SOURCE_SYNTH: "synth",
        pb.SpeedSource.SPEED_SOURCE_IMPORT: "import",
    }
)
"""The name of each ``zsd.SpeedSource`` value, as results and reports show it."""

UNTEXTURED = frozenset({"low_texture", "night"})
"""Confounders under which the road shows no usable texture (a flat road; noise-drowned
night): such scenes do not count toward the ``unknown`` target on textured scenes."""


def speed_source_name(source: int) -> str:
    """The name of a ``zsd.SpeedSource`` value; ``unknown`` for one this version lacks."""
    return SPEED_SOURCE_NAMES.get(source, "unknown")


@dataclass(frozen=True, slots=True)
class SpeedSample:
    """A vehicle speed from CAN at ``log_time``; ``speed_kmh`` is None when not available."""

    log_time: int
    speed_kmh: float | None
    source: str = "ccvs1"
    # The CAN frame it came in (0: not known): two DBC speeds are two sources.
    arbitration_id: int = 0


@dataclass(frozen=True, slots=True)
class AebSample:
    """One AEBS1 state message: the system state (SPN 5671) and whether it demands braking."""

    log_time: int
    system_state: int
    brake_demand: bool


@dataclass(frozen=True, slots=True)
class XbrSample:
    """One XBR message: the external acceleration demand in m/s^2 (negative brakes)."""

    log_time: int
    accel_mps2: float


@dataclass(frozen=True, slots=True)
class Truth:
    """The label of one frame: its true state, speed and the confounders in it."""

    state: str
    speed_kmh: float
    confounders: tuple[str, ...]
    faults: tuple[str, ...] = ()  # simulated camera or bus faults acting on the frame


@dataclass(frozen=True, slots=True)
class LabelRecord:
    """A ground-truth label at its frame's ``log_time``."""

    log_time: int
    truth: Truth


@dataclass(frozen=True, slots=True)
class ResultRecord:
    """A stored detector result (a replay's, or one recorded live) at its frame's time."""

    log_time: int
    result: DetectorResult
    live: bool


Record = SpeedSample | AebSample | XbrSample | LabelRecord | ResultRecord
"""What :func:`decode` gives."""


def _speed(log_time: int, m: Any) -> SpeedSample:
    speed = float(m.speed_kmh) if m.valid else None
    return SpeedSample(log_time, speed, speed_source_name(int(m.source)), int(m.arbitration_id))


def _aeb(log_time: int, m: Any) -> AebSample:
    return AebSample(log_time, int(m.system_state), bool(m.brake_demand))


def _xbr(log_time: int, m: Any) -> XbrSample:
    return XbrSample(log_time, float(m.accel_demand_mps2))


def _label(log_time: int, m: Any) -> LabelRecord:
    truth = Truth(
        motion_state_from_proto(m.state).value,
        float(m.speed_kmh),
        tuple(m.confounders),
        tuple(m.faults),
    )
    return LabelRecord(log_time, truth)


def _result(log_time: int, m: Any) -> ResultRecord:
    return ResultRecord(log_time, detector_result_from_proto(m), live=False)


def _live_result(log_time: int, m: Any) -> ResultRecord:
    return ResultRecord(log_time, detector_result_from_proto(m), live=True)


_DECODERS: Mapping[str, Callable[[int, Any], Record]] = MappingProxyType(
    {
        t.VEHICLE_SPEED: _speed,
        t.AEB_STATE: _aeb,
        t.BRAKE_REQUEST: _xbr,
        t.GROUND_TRUTH_LABEL: _label,
        t.DETECTOR_RESULT: _result,
        t.DETECTOR_LIVE_RESULT: _live_result,
    }
)

VEHICLE_TOPICS = (t.VEHICLE_SPEED, t.AEB_STATE, t.BRAKE_REQUEST)
"""The decoded vehicle signals a replay reads beside the camera (a new signal goes here)."""


def decode(msg: RecordedMessage) -> Record | None:
    """The typed record of ``msg``; None for a topic without one or a foreign schema on it."""
    make = _DECODERS.get(msg.topic)
    if make is None or msg.schema_name != t.SCHEMA_BY_TOPIC[msg.topic]:
        return None
    return make(msg.log_time, msg.message)


def present(reader: RecordingReader, *wanted: str) -> list[str]:
    """Those of ``wanted`` topics that the recording has, in the order asked."""
    names = {ti.topic for ti in reader.summary().topics}
    return [name for name in wanted if name in names]


def read_labels(reader: RecordingReader) -> dict[int, Truth]:
    """Labels by frame log time; empty when the recording has none."""
    out: dict[int, Truth] = {}
    topics = present(reader, t.GROUND_TRUTH_LABEL)
    if not topics:
        return out
    for msg in reader.messages(topics):
        record = decode(msg)
        if isinstance(record, LabelRecord):
            out[record.log_time] = record.truth
    return out


SPEED_STALE_NS = 1_000_000_000
"""A CAN speed older than this at a frame is not known to the detector (replay and live)."""


class SpeedJoin:
    """The one speed join: the newest speed sample at or before a time, if valid and fresh.

    Causal, as on the truck: feed samples in log-time order with :meth:`update` and ask
    with :meth:`at` for a time no earlier than the last sample fed. The newest sample
    decides: when it says "not available" (or is NaN) the speed is not known, whatever an
    older sample said, and a speed older than ``stale_ns`` at the time asked is not known
    either (None). Replay joins it to each frame, the gate to each brake request, review
    and the event finder to each stored result.
    """

    def __init__(self, stale_ns: int) -> None:
        self.stale_ns = stale_ns
        self._last: SpeedSample | None = None

    def update(self, sample: SpeedSample) -> None:
        """Take the next sample."""
        self._last = sample

    def fresh(self, log_time: int) -> SpeedSample | None:
        """The newest sample, valid or not, if no older than ``stale_ns`` at ``log_time``."""
        last = self._last
        if last is None or log_time - last.log_time > self.stale_ns:
            return None
        return last

    def at(self, log_time: int) -> SpeedSample | None:
        """The speed known at ``log_time``: the newest sample if valid and fresh, else None."""
        last = self.fresh(log_time)
        if last is None or last.speed_kmh is None or math.isnan(last.speed_kmh):
            return None
        return last


class SpeedSeries:
    """The speed join over a stored, time-ordered list of samples, asked in time order."""

    def __init__(self, samples: Sequence[SpeedSample], stale_ns: int) -> None:
        self._samples = samples
        self._join = SpeedJoin(stale_ns)
        self._fed = 0

    def at(self, log_time: int) -> SpeedSample | None:
        """The speed known at ``log_time`` (see :meth:`SpeedJoin.at`)."""
        samples = self._samples
        while self._fed < len(samples) and samples[self._fed].log_time <= log_time:
            self._join.update(samples[self._fed])
            self._fed += 1
        return self._join.at(log_time)
