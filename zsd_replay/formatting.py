"""Plain-text forms of results and figures for the terminal; nothing here prints."""

from __future__ import annotations

import dataclasses
import enum
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # the CLI imports this module at start-up: types only, no cv2 or numpy
    from zsd_replay.bench.detector import BenchReport
    from zsd_replay.bench.recorder import RecorderBenchReport
    from zsd_replay.recorder import RecordResult
    from zsd_replay.recording import RecordingInfo
    from zsd_replay.replay import ReplayReport
    from zsd_replay.replay.batch import BatchReport
    from zsd_replay.replay.check import CheckEntry
    from zsd_replay.replay.review import Review
    from zsd_replay.results import ResultSummary

__all__ = [
    "format_batch",
    "format_bench",
    "format_check",
    "format_duration",
    "format_events",
    "format_info",
    "format_record",
    "format_recorder_bench",
    "format_replay",
    "format_summary",
    "jsonable",
]


def jsonable(value: Any) -> Any:
    """Plain JSON types of dataclasses, enums, mappings and tuples."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, enum.Enum):
        return value.value
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    return value


def format_duration(ns: int) -> str:
    """Nanoseconds as seconds with millisecond precision."""
    return f"{ns / 1e9:.3f} s"


def first_few(items: Sequence[object], shown: int = 3) -> str:
    """The first ``shown`` of ``items``, comma-separated, with ``...`` when there are more."""
    head = ", ".join(map(str, items[:shown]))
    return head + (", ..." if len(items) > shown else "")


def counted(n: int, word: str) -> str:
    """``1 recording``, ``2 recordings``: ``n`` and ``word``, plural unless one."""
    return f"{n} {word}" if n == 1 else f"{n} {word}s"


def format_summary(summary: ResultSummary, *, profile: str | None = None, origin: int = 0) -> str:
    """Frames, state counts and the span table of a run; span times are after ``origin``."""
    lines = []
    head = f"{summary.frames} frames"
    if profile:
        head += f", profile {profile}"
    lines.append(head)
    if summary.frames:
        counts = ", ".join(f"{k} {v}" for k, v in sorted(summary.states.items()))
        lines.append(f"states: {counts}")
        lines.append(f"{'state':<10} {'frames':>13} {'count':>6} {'start':>11} {'end':>11}")
    for span in summary.spans:
        lines.append(
            f"{span.state.value:<10} {span.first_frame:>6}-{span.last_frame:<6} {span.frames:>6} "
            f"{format_duration(span.start_time - origin):>11} "
            f"{format_duration(span.end_time - origin):>11}"
        )
    lines.append(f"digest: {summary.digest}")
    return "\n".join(lines)


def format_bench(report: BenchReport) -> str:
    """A latency table per case: ms at p50 / p95 / p99 and mean +/- std, per stage."""
    from zsd_replay.bench.detector import STAGES

    lines = [f"machine: {report.machine.one_line()}"]
    for case in report.cases:
        lines.append("")
        lines.append(f"{case.profile} at {case.width}x{case.height}, {case.frames} frames (ms)")
        lines.append(f"  {'stage':<11} {'p50':>7} {'p95':>7} {'p99':>7} {'mean':>7} {'std':>6}")
        for stage in STAGES:
            f = case.stages[stage]
            lines.append(
                f"  {stage:<11} {f.p50:7.2f} {f.p95:7.2f} {f.p99:7.2f} {f.mean:7.2f} {f.std:6.2f}"
            )
    return "\n".join(lines)


def _ns(value: int | None) -> str:
    return "-" if value is None else f"{value / 1e9:.6f} s"


def format_info(path: Path, result: RecordingInfo) -> str:
    """What ``info`` prints of a ``RecordingInfo``."""
    from zsd_replay.recording.metadata import RECOVERED_NAME

    lines = [f"recording: {path}"]
    report = result.report
    state = (
        "complete"
        if report.complete
        else "INCOMPLETE (read record by record: no valid summary, or a damaged chunk)"
    )
    lines.append(f"file:      {report.bytes_total} bytes, {state}, library {result.library!r}")
    for problem in report.problems:
        lines.append(f"  problem: {problem}")
    for name, record in result.metadata_records:
        if name == RECOVERED_NAME:
            lines.append(f"  recovered: rewritten after a loss: {record.get('lost', 'data lost')}")
    for name in result.damaged_attachments:
        lines.append(f"  problem: attachment {name!r} is damaged (CRC mismatch)")
    lines.append(
        f"messages:  {result.message_count} in {result.chunk_count} chunks, "
        f"duration {_ns(result.duration_ns)}, log time {result.start_time} .. {result.end_time}"
    )
    meta = result.metadata
    if meta is not None:
        lines.append(
            f"vehicle:   {meta.vehicle_id!r}, camera {meta.camera_name!r} {meta.resolution}, "
            f"roi profile {meta.roi_profile!r}, software {meta.software_version!r}"
        )
        lines.append(f"config:    sha256 {meta.config_hash or '-'}")
    for name, record in result.metadata_records:
        if name != "zsd_replay":
            lines.append(f"metadata:  {name}: {dict(record)!r}")
    for att in result.attachments:
        lines.append(f"attached:  {att.name} ({att.media_type}, {att.size} bytes)")
    lines.append("topics:")
    width = max((len(t.topic) for t in result.topics), default=5)
    for t in result.topics:
        rate = "-" if t.rate_hz is None else f"{t.rate_hz:.2f} Hz"
        gap = "-" if t.largest_gap_ns is None else f"{t.largest_gap_ns / 1e6:.1f} ms"
        lines.append(
            f"  {t.topic:<{width}}  {t.schema_name:<26} {t.message_count:>8}  {rate:>11}  "
            f"largest gap {gap:>10}  gaps>3x {t.gaps}"
        )
    offset = result.camera_can
    if offset is not None:
        lines.append(
            f"camera-CAN: first {offset.camera_topic} - first {offset.can_topic} = "
            f"{offset.first_offset_ns / 1e6:.3f} ms; median to nearest CAN frame "
            f"{offset.median_nearest_offset_ns / 1e6:.3f} ms"
        )
    return "\n".join(lines)


def format_replay(report: ReplayReport, source: Path) -> str:
    """The replay summary for a terminal."""
    camera = report.camera_topic or "none (CAN only: every brake message passes)"
    lines = [f"{source}: camera {camera}"]
    lines.append(
        format_summary(report.summary, profile=report.profile, origin=report.recording_start)
    )
    if report.undecodable_frames:
        lines.append(f"undecodable frames (unknown, bad_frame): {report.undecodable_frames}")
    if not report.input_complete:
        lines.append("input was damaged (see stderr); replayed what was readable")
    live = report.live
    if live is not None:
        lines.append(
            f"live results: {live.live_results}, compared {live.compared}, "
            f"differing {live.differing}"
        )
        for d in live.first:
            lines.append(
                f"  frame {d.frame} at {d.log_time}: live {d.live_state} -> replay "
                f"{d.replay_state} ({', '.join(d.fields)})"
            )
    if report.gate_decisions:
        lines.append(
            f"gate: {report.gate_decisions} brake requests, {report.gate_suppressions} suppressed"
        )
    return "\n".join(lines)


def format_check(entry: CheckEntry) -> str:
    """What ``check`` prints of one recording checked with one profile."""
    from zsd_replay.replay.regression import format_diff

    if entry.profile is None:
        return entry.error or ""
    if entry.message is not None:
        return f"{entry.recording.name} [{entry.profile}]: ERROR {entry.message}"
    if entry.diff is None:
        text = f"{entry.recording.name} [{entry.profile}]: no expected output {entry.expected_file}"
    else:
        text = format_diff(entry.diff, origin=entry.recording_start)
    if entry.updated:
        text += f"\n  updated {entry.expected_file}"
    return text


def format_batch(report: BatchReport) -> str:
    """The batch summary for a terminal: one line per recording, then the totals."""
    lines = []
    width = max((len(r.name) for r in report.rows), default=4)
    for r in report.rows:
        if r.ok:
            counts = " ".join(f"{s} {n}" for s, n in r.states.items())
            damaged = "" if r.input_complete else " (input damaged)"
            lines.append(
                f"{r.name:<{width}}  {r.frames:>6} frames  {r.seconds:>7.2f} s  "
                f"{r.digest[:16]}  {counts}{damaged}"
            )
        else:
            lines.append(f"{r.name:<{width}}  FAILED: {r.error}")
    j = report.to_json()
    part = f" ({j['damaged']} of them in part: input damaged)" if j["damaged"] else ""
    lines.append(
        f"{counted(j['recordings'], 'recording')}, {j['succeeded']} replayed{part}, "
        f"{j['failed']} failed; {j['frames']} frames in {report.seconds:.2f} s "
        f"({report.frames_per_second:.1f} frames/s) on "
        f"{counted(report.workers, report.engine.value + ' worker')}, profile {j['profile']}"
    )
    tables = [report.csv_path] + ([report.parquet_path] if report.parquet_path else [])
    lines.append("table: " + ", ".join(tables))

    return "\n".join(lines)


def format_events(review: Review, source: Path) -> str:
    """The events of a review for a terminal: seconds into the recording and UTC clock time."""
    from zsd_replay.replay.review import ReviewSource, clock_time

    origin = review.recording_start
    how = (
        "read back from its results"
        if review.source is ReviewSource.RESULTS
        else f"replayed with profile {review.config.name!r}"
    )
    lines = [
        f"{source}: {len(review.events)} events in {review.frames} frames ({how}); "
        f"recording starts {clock_time(origin)} UTC"
    ]
    for e in review.events:
        lines.append(f"  {clock_time(e.start_ns)}-{clock_time(e.end_ns)} UTC  {e.summary(origin)}")
    return "\n".join(lines)


def format_record(result: RecordResult, output_dir: Path) -> str:
    """What ``record`` prints when it stops: recovered segments, then the totals."""
    lines = [
        f"recovered {seg.open_path} -> {seg.path} ({seg.messages} messages)"
        for seg in result.recovered
        if seg.outcome is not None  # the others are warned of on stderr
    ]
    s = result.stats
    lines.append(
        f"{len(result.segments)} segments in {output_dir}: {s.frames_recorded} frames recorded "
        f"of {s.frames_captured} captured ({s.frames_dropped} dropped), {s.can_recorded} CAN "
        f"frames ({s.can_dropped} messages dropped, {s.can_errors} errors), "
        f"{s.detector_results} detector results ({s.detector_skipped} skipped), "
        f"{s.bytes_written} bytes, {s.files_deleted} old segments deleted"
    )
    return "\n".join(lines)


def format_recorder_bench(r: RecorderBenchReport) -> str:
    """The figures of ``bench-recorder`` for a terminal."""
    detector = (
        f"  detector: {r.detector_results} results, {r.detector_dropped} frames dropped; "
        f"CPU {r.detector_cpu_ms_p50:.1f} ms a frame p50, {r.detector_cpu_ms_p99:.1f} p99, "
        f"{r.detector_cpu_s:.1f} s in all\n"
        if r.detect
        else ""
    )
    return (
        f"recorder, {r.width}x{r.height} at {r.fps:g} fps + {r.can_rate_hz:g} CAN frames/s "
        f"for {r.wall_s:.1f} s\n"
        f"  camera: {r.frames_captured} captured, {r.frames_recorded} recorded, "
        f"{r.frames_dropped} dropped\n"
        f"{detector}"
        f"  CAN:    {r.can_sent} sent, {r.can_received} received, {r.can_recorded} recorded, "
        f"{r.can_dropped} messages dropped\n"
        f"  CPU:    {r.cpu_s:.1f} s over {r.wall_s:.1f} s = {r.cpu_cores:.2f} cores "
        f"(recorder and ECU sim)\n"
        f"  disk:   {r.bytes_written} bytes in {r.segments} segments "
        f"({r.bytes_written / r.wall_s / 1e6:.2f} MB/s)"
    )
