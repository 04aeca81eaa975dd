"""What a fleet report needs of one replayed recording, kept beside its results.

A batch replays every recording once; :func:`triage_of` condenses that replay (its results,
the gate's decisions and the events found in them, exactly as ``events`` finds them) into
a small :class:`Triage`: the recording's vehicle and times, its state counts, the gate's
held-back brake messages, every event with the detector's figures against its thresholds
at the event and a thumbnail of that frame, the state timeline in ``STRIP_BINS`` bins and
histograms of the statistics by state. ``batch`` writes it as ``NAME.triage.json``; the HTML
report reads those files and never replays, so its cost does not grow with the footage.
Nothing here prints.
"""

from __future__ import annotations

import base64
import bisect
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from zsd_replay.detector.result import DetectorResult, MotionState
from zsd_replay.errors import RecordingError
from zsd_replay.gate.events import Event, EventKind, find_events
from zsd_replay.recording import RecordingReader
from zsd_replay.replay.review import clock_time, event_record
from zsd_replay.replay.session import ReplayReport

__all__ = [
    "DISAGREEMENTS",
    "HISTOGRAMS",
    "STRIP_BINS",
    "STRIP_CODES",
    "TRIAGE_SUFFIX",
    "Triage",
    "read_triage",
    "state_strip",
    "strip_of",
    "thumbnail",
    "triage_of",
    "triage_path",
]

TRIAGE_SUFFIX = ".triage.json"
FORMAT = "zsd-replay triage v1"
STRIP_BINS = 240
"""Bins of a recording's state timeline: its shape at a glance, whatever its length."""
STRIP_CODES = {"static": "s", "vibration": "v", "moving": "m", "unknown": "u"}
"""One letter per state in a strip; ``-`` is a bin without frames (a gap)."""
HISTOGRAMS: Mapping[str, tuple[float, int]] = {
    "mean_displacement_px": (0.25, 24),
    "sigma_px": (0.05, 30),
}
"""Each histogram's bin width (px) and bin count; the last bin also holds what lies beyond."""
DISAGREEMENTS = (EventKind.CAN_ZERO_CAMERA_MOVING, EventKind.CAN_MOVING_CAMERA_STANDING)
HOLD_NS = 500_000_000
"""How long a result stands in the strip when no frame follows (a longer gap shows)."""
THUMB_WIDTH = 128
"""Thumbnail width (px): about 2 KB a JPEG, so a thousand recordings' events stay a few MB."""
THUMB_QUALITY = 60
_NS = 1_000_000_000
_FIGURES = (
    "mean_displacement_px",
    "sigma_px",
    "shake_px",
    "last_motion_px",
    "onset_excess_px",
    "return_gap_px",
    "full_tracks",
    "inliers",
)


def triage_path(outdir: Path, name: str) -> Path:
    """Where ``batch`` keeps the triage of recording ``name``."""
    return outdir / f"{name}{TRIAGE_SUFFIX}"


@dataclass(frozen=True, slots=True)
class Triage:
    """One replayed recording as the fleet report shows it (see the module docstring)."""

    name: str
    path: str
    vehicle: str
    camera: str
    profile: str
    config_digest: str
    digest: str
    start_ns: int
    end_ns: int
    frames: int
    states: Mapping[str, int]
    brake_messages: int
    held_back: int
    events: tuple[Mapping[str, Any], ...]
    strip: str
    histograms: Mapping[str, Mapping[str, list[int]]]
    input_complete: bool = True
    input_problems: tuple[str, ...] = ()
    events_by_kind: Mapping[str, int] = field(default_factory=dict)

    @property
    def duration_s(self) -> float:
        """Seconds from the recording's first to its last message."""
        return (self.end_ns - self.start_ns) / _NS

    @property
    def disagreements(self) -> int:
        """Events where CAN and the camera disagree about moving."""
        return sum(self.events_by_kind.get(k.value, 0) for k in DISAGREEMENTS)

    def to_json(self) -> dict[str, Any]:
        """The JSON form, as ``NAME.triage.json`` holds it."""
        return {
            "format": FORMAT,
            "name": self.name,
            "path": self.path,
            "vehicle": self.vehicle,
            "camera": self.camera,
            "profile": self.profile,
            "config_digest": self.config_digest,
            "digest": self.digest,
            "start_ns": self.start_ns,
            "end_ns": self.end_ns,
            "start_utc": clock_time(self.start_ns),
            "frames": self.frames,
            "states": dict(self.states),
            "brake_messages": self.brake_messages,
            "held_back": self.held_back,
            "events_by_kind": dict(self.events_by_kind),
            "events": [dict(e) for e in self.events],
            "strip": self.strip,
            "histograms": {k: dict(v) for k, v in self.histograms.items()},
            "input_complete": self.input_complete,
            "input_problems": list(self.input_problems),
        }

    @classmethod
    def from_json(cls, data: Mapping[str, Any], *, source: str) -> Triage:
        """Parse ``to_json``'s form; anything else is a ``RecordingError`` naming ``source``."""
        if data.get("format") != FORMAT:
            raise RecordingError(f"{source}: not a triage file (format {data.get('format')!r})")
        try:
            return cls(
                name=str(data["name"]),
                path=str(data["path"]),
                vehicle=str(data["vehicle"]),
                camera=str(data["camera"]),
                profile=str(data["profile"]),
                config_digest=str(data["config_digest"]),
                digest=str(data["digest"]),
                start_ns=int(data["start_ns"]),
                end_ns=int(data["end_ns"]),
                frames=int(data["frames"]),
                states={str(k): int(v) for k, v in data["states"].items()},
                brake_messages=int(data["brake_messages"]),
                held_back=int(data["held_back"]),
                events=tuple(_event(e) for e in _list(data["events"])),
                strip=str(data["strip"]),
                histograms={
                    str(k): {str(s): [int(c) for c in counts] for s, counts in v.items()}
                    for k, v in data["histograms"].items()
                },
                input_complete=bool(data["input_complete"]),
                input_problems=tuple(str(p) for p in data["input_problems"]),
                events_by_kind={str(k): int(v) for k, v in data["events_by_kind"].items()},
            )
        except (KeyError, TypeError, ValueError, AttributeError) as err:
            raise RecordingError(f"{source}: damaged triage file: {err!r}") from err


def _list(value: Any) -> list[Any]:
    if not isinstance(value, list):
        raise TypeError(f"expected a list, got {type(value).__name__}")
    return value


def _event(value: Any) -> dict[str, Any]:
    """One event of a triage file, its fields of the types the report reads them as."""
    if not isinstance(value, dict):
        raise TypeError(f"an event is {type(value).__name__}, not an object")
    event = dict(value)
    event["kind"] = str(event["kind"])
    for key in ("start_s", "end_s"):
        event[key] = float(event[key])
    for key in ("start_ns", "end_ns"):
        event[key] = int(event[key])
    for key in ("start_utc", "end_utc"):
        event[key] = str(event[key])
    for key in ("figures", "thresholds"):
        table = event.get(key) or {}
        if not isinstance(table, dict):
            raise TypeError(f"an event's {key} is not an object")
        for name, value in table.items():
            # The report compares figures with thresholds: numbers (or none); the state,
            # the reason and the state a large spread gives are the only words among them.
            words = name in ("state", "reason", "spread_state")
            if value is not None and not isinstance(value, str if words else int | float):
                raise TypeError(f"an event's {key}.{name} is {value!r}")
    return event


def read_triage(path: Path) -> Triage:
    """The triage at ``path``; a missing, unreadable or foreign file is a ``RecordingError``."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as err:
        raise RecordingError(f"{path}: cannot read: {err.strerror or err}") from err
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise RecordingError(f"{path}: not a triage file: {err}") from err
    if not isinstance(data, dict):
        raise RecordingError(f"{path}: not a triage file")
    return Triage.from_json(data, source=str(path))


def state_strip(
    results: Sequence[DetectorResult], start_ns: int, end_ns: int, hold_ns: int = HOLD_NS
) -> str:
    """The state timeline of ``results`` in ``STRIP_BINS`` letters (see ``strip_of``)."""
    return strip_of([(r.log_time, r.state.value) for r in results], start_ns, end_ns, hold_ns)


def strip_of(
    states: Sequence[tuple[int, str]], start_ns: int, end_ns: int, hold_ns: int = HOLD_NS
) -> str:
    """A timeline of (log time, state) in ``STRIP_BINS`` letters: each bin's most frequent.

    A state stands until the next one, for at most ``hold_ns``: a short recording fills its
    strip, a real gap in the frames shows as ``-``. Ties go to the warning order (moving,
    unknown, vibration, static) so that a short launch inside a long stop still shows.
    """
    span = max(end_ns - start_ns, 1)
    counts = [dict.fromkeys(STRIP_CODES, 0) for _ in range(STRIP_BINS)]

    def bin_of(t: int) -> int:
        return min(STRIP_BINS - 1, max(0, (t - start_ns) * STRIP_BINS // span))

    for i, (t, state) in enumerate(states):
        stop = t + hold_ns
        if i + 1 < len(states):
            stop = min(stop, states[i + 1][0] - 1)
        for b in range(bin_of(t), max(bin_of(t), bin_of(stop)) + 1):
            counts[b][state] += 1
    order = ("moving", "unknown", "vibration", "static")
    out = []
    for c in counts:
        best = max(order, key=lambda s: c[s])
        out.append(STRIP_CODES[best] if c[best] else "-")
    return "".join(out)


def _histograms(results: Sequence[DetectorResult]) -> dict[str, dict[str, list[int]]]:
    out: dict[str, dict[str, list[int]]] = {}
    for name, (width, bins) in HISTOGRAMS.items():
        by_state = {s.value: [0] * bins for s in MotionState}
        for r in results:
            value = getattr(r, name)
            if not r.valid or value != value:  # invalid frames and NaN carry no figure
                continue
            by_state[r.state.value][min(bins - 1, max(0, int(value / width)))] += 1
        out[name] = by_state
    return out


def _result_at(results: Sequence[DetectorResult], times: Sequence[int], t: int) -> int | None:
    """The index of the newest result at or before ``t`` (else the first), ``None`` if none."""
    if not results:
        return None
    return max(0, bisect.bisect_right(times, t) - 1)


def thumbnail(reader: RecordingReader, camera: str, log_time: int) -> str | None:
    """A small JPEG of the frame at ``log_time``, base64; ``None`` when it cannot be decoded."""
    import cv2
    import numpy as np

    for msg in reader.messages([camera], log_time, log_time + 1):
        data = getattr(msg.message, "data", b"")
        image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
        if image is None:
            return None
        h, w = image.shape[:2]
        small = cv2.resize(
            image, (THUMB_WIDTH, max(1, h * THUMB_WIDTH // w)), interpolation=cv2.INTER_AREA
        )
        ok, jpeg = cv2.imencode(".jpg", small, [cv2.IMWRITE_JPEG_QUALITY, THUMB_QUALITY])
        return base64.b64encode(jpeg.tobytes()).decode("ascii") if ok else None
    return None


def _event_entry(
    event: Event,
    origin: int,
    results: Sequence[DetectorResult],
    times: Sequence[int],
    thumbnail: str | None,
) -> dict[str, Any]:
    entry = event_record(event, origin)
    i = _result_at(results, times, event.start_ns)
    if i is not None:
        r = results[i]
        entry["frame"] = r.frame
        entry["frame_log_time"] = r.log_time
        entry["figures"] = {
            "state": r.state.value,
            "reason": r.reason.value,
            **{name: getattr(r, name) for name in _FIGURES},
        }
        entry["thresholds"] = None if r.thresholds is None else r.thresholds.to_json()
    entry["thumbnail_jpeg"] = thumbnail
    return entry


def triage_of(
    reader: RecordingReader,
    report: ReplayReport,
    *,
    name: str,
    path: str,
    events: Sequence[Event] | None = None,
    thumbnails: bool = True,
) -> Triage:
    """The triage of ``report``, a replay of ``reader`` run with ``keep_results=True``.

    ``events`` defaults to ``find_events`` over the replay's results and gate streams, the
    same events ``events`` lists for the recording; ``reader`` gives each event's thumbnail.
    """
    if len(report.results) != report.summary.frames:
        raise ValueError("the replay must keep its results (run_replay(keep_results=True))")
    gate = report.gate
    if events is None:
        events = (
            find_events(report.results, gate.speeds, gate.requests, gate.decisions)
            if gate is not None
            else find_events(report.results, (), ())
        )
    summary = reader.summary()
    start = summary.start_time or report.recording_start
    end = summary.end_time or start
    meta = reader.metadata()
    results = report.results
    times = [r.log_time for r in results]
    entries = []
    for event in events:
        i = _result_at(results, times, event.start_ns)
        thumb = (
            thumbnail(reader, report.camera_topic, results[i].log_time)
            if thumbnails and i is not None and report.camera_topic is not None
            else None
        )
        entries.append(_event_entry(event, start, results, times, thumb))
    by_kind = {k.value: 0 for k in EventKind}
    for event in events:
        by_kind[event.kind.value] += 1
    return Triage(
        name=name,
        path=path,
        vehicle=meta.vehicle_id if meta is not None else "",
        camera=meta.camera_name if meta is not None else "",
        profile=report.profile,
        config_digest=report.config_digest,
        digest=report.digest,
        start_ns=start,
        end_ns=end,
        frames=report.summary.frames,
        states={s.value: report.summary.states.get(s.value, 0) for s in MotionState},
        brake_messages=report.gate_decisions,
        held_back=report.gate_suppressions,
        events=tuple(entries),
        strip=state_strip(results, start, end),
        histograms=_histograms(results),
        input_complete=report.input_complete,
        input_problems=report.input_problems,
        events_by_kind=by_kind,
    )
