"""Plain-text forms of results and figures for the terminal; nothing here prints."""

from __future__ import annotations

from zsd_replay.bench.detector import STAGES, BenchReport
from zsd_replay.results import ResultSummary

__all__ = ["format_bench", "format_duration", "format_summary"]


def format_duration(ns: int) -> str:
    """Nanoseconds as seconds with millisecond precision."""
    return f"{ns / 1e9:.3f} s"


def format_summary(summary: ResultSummary, *, profile: str | None = None, origin: int = 0) -> str:
    """Frames, state counts and the span table of a run; span times are after ``origin``."""
    lines = []
    head = f"{summary.frames} frames"
    if profile:
        head += f", profile {profile}"
    lines.append(head)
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
