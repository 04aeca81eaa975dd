"""One replay of one recording: detector, sinks, the live-result comparison and the report."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any, BinaryIO, TextIO

from zsd_replay import __version__
from zsd_replay.config import DetectorConfig, config_digest, config_to_toml
from zsd_replay.detector import DetectorResult
from zsd_replay.gate.rule import GateConfig
from zsd_replay.gate.run import GateRun
from zsd_replay.recording import RecordedMessage, RecordingMetadata, RecordingReader
from zsd_replay.recording import topics as t
from zsd_replay.recording.records import ResultRecord, XbrSample, decode, present
from zsd_replay.recording.recover import RECOVERED_PROBLEM, recovered_loss
from zsd_replay.replay.engine import (
    FrameStep,
    ReplayOptions,
    replay_camera_topic,
    replay_steps,
)
from zsd_replay.replay.sinks import JsonlSink, ResultsMcapSink
from zsd_replay.results import DIGEST_IGNORED, ResultSummary, SummaryBuilder

__all__ = ["FrameDifference", "LiveComparison", "ReplayReport", "run_replay"]

_LIVE_IGNORED = DIGEST_IGNORED | {"frame"}
"""A live detector may have skipped frames, so its frame counter differs: compare the rest."""


@dataclass(frozen=True, slots=True)
class FrameDifference:
    """A frame whose replayed result differs from the one recorded live."""

    log_time: int
    frame: int
    live_state: str
    replay_state: str
    fields: tuple[str, ...]


@dataclass(slots=True)
class LiveComparison:
    """Replayed results against the results recorded live by ``record --detect``."""

    live_results: int = 0
    compared: int = 0
    differing: int = 0
    first: list[FrameDifference] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        """The JSON form."""
        return {
            "live_results": self.live_results,
            "compared": self.compared,
            "differing": self.differing,
            "first": [
                {
                    "log_time": d.log_time,
                    "frame": d.frame,
                    "live_state": d.live_state,
                    "replay_state": d.replay_state,
                    "fields": list(d.fields),
                }
                for d in self.first
            ],
        }


@dataclass(slots=True)
class ReplayReport:
    """What a replay did: the summary with its digest and what it noticed on the way.

    ``camera_topic`` is ``None`` for a recording with no camera (recorded while it was
    away): no frame, and every brake message passed.
    """

    camera_topic: str | None
    recording_start: int
    profile: str
    config_digest: str
    summary: ResultSummary
    undecodable_frames: int = 0
    live: LiveComparison | None = None
    gate_decisions: int = 0  # brake messages decided
    gate_suppressions: int = 0  # of them held back
    gate_changes: int = 0  # decisions recorded: where a decision differs from the one before
    gate: GateRun | None = field(default=None, repr=False)
    results: list[DetectorResult] = field(default_factory=list, repr=False)
    input_complete: bool = True
    input_problems: tuple[str, ...] = ()

    @property
    def digest(self) -> str:
        """The digest of the results."""
        return self.summary.digest

    def to_json(self) -> dict[str, Any]:
        """The JSON form."""
        return {
            "camera_topic": self.camera_topic,
            "recording_start": self.recording_start,
            "profile": self.profile,
            "config_digest": self.config_digest,
            **self.summary.to_json(),
            "undecodable_frames": self.undecodable_frames,
            "live": None if self.live is None else self.live.to_json(),
            "gate": {
                "decisions": self.gate_decisions,
                "suppressions": self.gate_suppressions,
                "changes": self.gate_changes,
            },
            "input_complete": self.input_complete,
            "input_problems": list(self.input_problems),
        }


def _live_results(reader: RecordingReader, options: ReplayOptions) -> dict[int, DetectorResult]:
    topics = present(reader, t.DETECTOR_LIVE_RESULT)
    if not topics:
        return {}
    live: dict[int, DetectorResult] = {}
    for msg in reader.messages(topics, options.start, options.end):
        record = decode(msg)
        if isinstance(record, ResultRecord):
            # By its frame's time: the recorder stamps the message when the detector is
            # done with the frame, later than the frame (none was ever compared).
            live[record.result.log_time] = record.result
    return live


def _differences(live: DetectorResult, replayed: DetectorResult) -> tuple[str, ...]:
    a = live.to_json()
    b = replayed.to_json()
    return tuple(k for k in b if k not in _LIVE_IGNORED and a.get(k) != b[k])


def _metadata(reader: RecordingReader, config: DetectorConfig) -> RecordingMetadata:
    meta = reader.metadata()
    roi = config.roi.default_profile
    if meta is None:
        return RecordingMetadata(
            vehicle_id="",
            camera_name="",
            width=0,
            height=0,
            roi_profile=roi,
            software_version=__version__,
        )
    return RecordingMetadata(
        vehicle_id=meta.vehicle_id,
        camera_name=meta.camera_name,
        width=meta.width,
        height=meta.height,
        roi_profile=roi,
        software_version=__version__,
        recording_id=meta.recording_id,
        segment_index=meta.segment_index,
    )


def run_replay(
    reader: RecordingReader,
    config: DetectorConfig,
    options: ReplayOptions | None = None,
    *,
    results: BinaryIO | None = None,
    jsonl: TextIO | None = None,
    copy_inputs: bool = False,
    on_frame: Callable[[FrameStep], None] | None = None,
    gate_config: GateConfig | None = None,
    keep_results: bool = False,
    overlays: bool = True,
) -> ReplayReport:
    """Replay ``reader``'s recording through a fresh detector built from ``config``.

    ``results`` receives a results MCAP (results, overlays, gate decisions, the config as
    an attachment, and with ``copy_inputs`` every input message too); ``jsonl`` one JSON
    object per frame. ``on_frame`` sees every step (progress, a viewer). The AEB gate runs
    over the recording's brake requests (``report.gate``); with ``keep_results`` the report
    keeps every result too (without overlays), for the event finder. Without ``overlays``
    the results file has no ``/camera/annotations`` and the detector draws none.
    """
    options = options or ReplayOptions()
    camera = replay_camera_topic(reader, options.camera_topic)
    live = _live_results(reader, options)
    comparison = LiveComparison(live_results=len(live)) if live else None
    mcap = (
        ResultsMcapSink(
            results,
            metadata=_metadata(reader, config),
            config_toml=config_to_toml(config),
            annotations=overlays,
            copy_inputs=copy_inputs,
        )
        if results is not None
        else None
    )
    lines = JsonlSink(jsonl) if jsonl is not None else None
    builder = SummaryBuilder()
    undecodable = 0
    gate = GateRun(gate_config)
    kept: list[DetectorResult] = []

    def on_message(msg: RecordedMessage) -> None:
        if mcap is not None:
            mcap.message(msg)
        record = decode(msg)
        decided = gate.record(record)
        # A results file records a decision where it changes (a 20 Hz demand held back
        # is one record, not twenty a second); the report counts every message.
        if decided is not None and mcap is not None and gate.changes[-1] is decided:
            accel = record.accel_mps2 if isinstance(record, XbrSample) else 0.0
            mcap.gate(decided, accel_demand_mps2=accel)

    def on_bad(msg: RecordedMessage) -> None:
        nonlocal undecodable
        undecodable += 1

    if mcap is not None and overlays and not options.overlay:
        options = replace(options, overlay=True)  # the results file carries overlays
    steps = replay_steps(
        reader,
        config,
        options,
        on_message=on_message,
        all_topics=copy_inputs,
        on_undecodable=on_bad,
        without_camera=True,
    )
    for step in steps:
        builder.add(step.result)
        gate.observe(step.result)
        if keep_results:
            kept.append(replace(step.result, overlay=None))
        if mcap is not None and camera is not None:
            mcap.frame(step, camera)
        if lines is not None:
            lines.frame(step)
        if comparison is not None:
            recorded = live.get(step.log_time)
            if recorded is not None:
                comparison.compared += 1
                diff = _differences(recorded, step.result)
                if diff:
                    comparison.differing += 1
                    if len(comparison.first) < 20:
                        comparison.first.append(
                            FrameDifference(
                                step.log_time,
                                step.result.frame,
                                recorded.state.value,
                                step.result.state.value,
                                diff,
                            )
                        )
        if on_frame is not None:
            on_frame(step)
    if mcap is not None:
        mcap.close()
    read = reader.report
    problems = tuple(read.problems)
    lost = recovered_loss(reader)
    if lost is not None:  # whole as a file, but only part of the drive
        problems += (f"{RECOVERED_PROBLEM}: {lost.splitlines()[0] if lost else 'data lost'}",)
    return ReplayReport(
        camera_topic=camera,
        recording_start=reader.summary().start_time or 0,
        profile=config.name,
        config_digest=config_digest(config),
        summary=builder.finish(),
        undecodable_frames=undecodable,
        live=comparison,
        gate_decisions=len(gate.decisions),
        gate_suppressions=gate.held_back,
        gate_changes=len(gate.changes),
        gate=gate,
        results=kept,
        input_complete=not read.data_lost and lost is None,
        input_problems=problems,
    )
