"""The ``zsd-replay`` command line: each command parses its arguments and calls the library."""

from __future__ import annotations

import os

# OpenCV and its FFmpeg backend print warnings of their own on a bad file; the CLI reports
# errors in one line of its own, so they are silenced before cv2 is first imported.
os.environ.setdefault("OPENCV_LOG_LEVEL", "SILENT")
os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")

import contextlib
import dataclasses
import enum
import json
import signal
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator, Mapping
from functools import wraps
from pathlib import Path
from typing import Any, BinaryIO, TextIO, TypeVar, cast

import click

from zsd_replay import __version__
from zsd_replay.bench import run_bench
from zsd_replay.bench_recorder import run_recorder_bench
from zsd_replay.bench_replay import format_replay_bench, run_replay_bench
from zsd_replay.config import PROFILES, DetectorConfig, config_to_toml, load_config, load_profile
from zsd_replay.detect import detect_video
from zsd_replay.detector import ZeroSpeedDetector
from zsd_replay.errors import ConfigError, RecordingError, SourceError, ZsdError
from zsd_replay.evaluation import evaluate
from zsd_replay.evaluation.report import format_tables, write_report
from zsd_replay.formatting import format_bench, format_summary
from zsd_replay.importer import import_recording, read_labels
from zsd_replay.recorder import CvCamera, Recorder, RecorderConfig
from zsd_replay.recording import (
    RecordingInfo,
    RecordingReader,
    RecoverOutcome,
    recording_info,
    recover,
    topics,
)
from zsd_replay.replay import ReplayOptions, ReplayReport, run_replay
from zsd_replay.replay.batch import BatchEngine, batch_replay
from zsd_replay.replay.regression import (
    ExpectedOutput,
    compare,
    expected_path,
    expected_profiles,
    find_recordings,
    format_diff,
    format_expected,
    parse_expected,
)
from zsd_replay.replay.review import (
    Review,
    ReviewSource,
    clock_time,
    event_record,
    review_recording,
)
from zsd_replay.synth import (
    SCENARIOS,
    ClipSpec,
    Confounder,
    benchmark_set,
    fault_set,
    generate_clip,
)
from zsd_replay.synth.confounders import parse_confounders
from zsd_replay.synth.record import SynthWriteReport, write_synth_recording
from zsd_replay.timespec import parse_time
from zsd_replay.vehicle import CanDecoder, SimulatedTruckEcu, load_dbc, open_bus
from zsd_replay.video import VideoSource

__all__ = ["main"]

F = TypeVar("F", bound=Callable[..., Any])


def handle_errors(func: F) -> F:
    """Turn a ``ZsdError`` into one line on stderr and exit code 1 (Ctrl-C: 130)."""

    @wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except ZsdError as err:
            click.echo(f"zsd-replay: error: {err}", err=True)
            sys.exit(1)
        except KeyboardInterrupt:
            click.echo("zsd-replay: interrupted", err=True)
            sys.exit(130)

    return wrapper  # type: ignore[return-value]


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="zsd-replay")
def main() -> None:
    """Record, replay and inspect camera + CAN logs for the zero-speed detector."""


def _progress_enabled() -> bool:
    return sys.stderr.isatty() and not os.environ.get("CI")


def _detector_config(config: Path | None, profile: str) -> DetectorConfig:
    return load_config(config) if config is not None else load_profile(profile)


_config_option = click.option(
    "--config",
    "config_path",
    type=click.Path(path_type=Path, dir_okay=False),
    help="A detector configuration TOML (overrides --profile).",
)
_profile_option = click.option(
    "--profile",
    type=click.Choice(PROFILES),
    default="default",
    show_default=True,
    help="Shipped configuration: 'paper' as published, 'default' ours.",
)


# --- detect -----------------------------------------------------------------------------


@main.command()
@click.argument("source")
@click.option(
    "--jsonl",
    "jsonl_path",
    type=click.Path(path_type=Path, dir_okay=False, allow_dash=True),
    help="Write one JSON object per frame here ('-' or omitted: stdout).",
)
@_config_option
@_profile_option
@click.option("--max-frames", type=click.IntRange(min=1), help="Stop after this many frames.")
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON.")
@handle_errors
def detect(
    source: str,
    jsonl_path: Path | None,
    config_path: Path | None,
    profile: str,
    max_frames: int | None,
    as_json: bool,
) -> None:
    """Run the detector over SOURCE: a video file, a camera index or a stream URL.

    Per-frame results go out as JSON lines; the state spans follow as a summary (on stderr
    when the JSON lines take stdout).
    """
    cfg = _detector_config(config_path, profile)
    video = VideoSource(source, max_frames=max_frames)
    to_stdout = jsonl_path is None or str(jsonl_path) == "-"
    out = sys.stdout if to_stdout else _open_text(jsonl_path)  # type: ignore[arg-type]
    summary_stream = sys.stderr if to_stdout else sys.stdout
    try:
        summary = detect_video(video, ZeroSpeedDetector(cfg), lambda line: out.write(line + "\n"))
    finally:
        if not to_stdout:
            out.close()
    if as_json:
        click.echo(json.dumps({"profile": cfg.name, **summary.to_json()}), file=summary_stream)
    else:
        click.echo(format_summary(summary, profile=cfg.name), file=summary_stream)


def _open_text(path: Path) -> TextIO:
    try:
        return path.open("w", encoding="utf-8")
    except OSError as err:
        raise ZsdError(f"{path}: cannot write: {err.strerror or err}") from err


# --- bench ------------------------------------------------------------------------------


@main.command()
@click.option(
    "--frames",
    type=click.IntRange(min=5),
    default=60,
    show_default=True,
    help="Frames timed per case.",
)
@click.option(
    "--profile",
    "profiles",
    type=click.Choice(PROFILES),
    multiple=True,
    help="Profiles to time (default: both).",
)
@click.option("--json", "as_json", is_flag=True, help="Print the figures as JSON.")
@handle_errors
def bench(frames: int, profiles: tuple[str, ...], as_json: bool) -> None:
    """Time the detector per stage at 704x576 and 1280x720 (p50 / p95 / p99, ms)."""

    def on_case(name: str, w: int, h: int) -> None:
        if _progress_enabled():
            click.echo(f"timing {name} at {w}x{h}...", err=True)

    report = run_bench(profiles=profiles or ("paper", "default"), frames=frames, on_case=on_case)
    if as_json:
        click.echo(json.dumps(report.to_json(), indent=2))
    else:
        click.echo(format_bench(report))


# ---------------------------------------------------------------------------------------------
# Recording format: `info` and `recover` (zsd_replay.recording).
# ---------------------------------------------------------------------------------------------


def _open_reader(path: Path, stream: BinaryIO) -> RecordingReader:
    """Open a ``RecordingReader`` on ``stream``; errors name ``path``."""
    try:
        return RecordingReader(stream)
    except RecordingError as err:
        raise RecordingError(f"{path}: {err}") from err


def _jsonable(value: Any) -> Any:
    """Plain JSON types of dataclasses, enums, mappings and tuples."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, enum.Enum):
        return value.value
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    return value


def _ns(value: int | None) -> str:
    return "-" if value is None else f"{value / 1e9:.6f} s"


def _format_info(path: Path, result: RecordingInfo) -> list[str]:
    """Human-readable lines of a ``RecordingInfo``."""
    lines = [f"recording: {path}"]
    report = result.report
    state = (
        "complete" if report.complete else "INCOMPLETE (no valid summary; read record by record)"
    )
    lines.append(f"file:      {report.bytes_total} bytes, {state}, library {result.library!r}")
    for problem in report.problems:
        lines.append(f"  problem: {problem}")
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
    return lines


@main.command()
@click.argument("recording", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@handle_errors
def info(recording: Path, as_json: bool) -> None:
    """Show the topics, rates, gaps, camera-to-CAN offset and metadata of RECORDING."""
    with recording.open("rb") as stream:
        result = recording_info(_open_reader(recording, stream))
    if as_json:
        click.echo(json.dumps({"path": str(recording), **_jsonable(result)}, indent=2))
    else:
        click.echo("\n".join(_format_info(recording, result)))


@main.command(name="recover")
@click.argument("broken", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option(
    "-o",
    "--output",
    required=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="Where to write the repaired recording.",
)
@handle_errors
def recover_command(broken: Path, output: Path) -> None:
    """Rewrite what is readable of BROKEN into a valid MCAP file.

    Exit 0 when nothing was lost, 3 when some data was lost, 1 when nothing could be read.
    """
    if output.exists() and output.resolve() == broken.resolve():
        raise RecordingError(f"{output}: the output must not be the damaged file itself")
    with broken.open("rb") as src:
        try:
            with output.open("wb") as dst:
                result = recover(src, dst)
        except RecordingError as err:
            output.unlink(missing_ok=True)
            raise RecordingError(f"{broken}: {err}") from err
        except OSError as err:
            raise RecordingError(f"{output}: cannot write: {err}") from err
    read = result.read
    for problem in read.problems:
        click.echo(f"{broken}: {problem}", err=True)
    if result.outcome is RecoverOutcome.NOTHING_READ:
        output.unlink(missing_ok=True)
        click.echo(f"zsd-replay: error: {broken}: no messages could be read", err=True)
    else:
        click.echo(
            f"{output}: {result.messages_written} messages on {result.channels_written} "
            f"channels, {result.attachments_written} attachments; "
            f"{read.chunks_lost} chunks lost, {read.bytes_unread} bytes unreadable"
        )
    sys.exit(result.outcome.exit_code)


# --- replay -----------------------------------------------------------------------------


@contextlib.contextmanager
def _frame_progress(total: int | None, label: str) -> Iterator[Callable[[Any], None]]:
    """A progress bar with counts and rate on a terminal; nothing in CI or a pipe."""
    if not _progress_enabled():
        yield lambda _step: None
        return
    with click.progressbar(
        length=total or 0, label=label, file=sys.stderr, show_pos=True, show_eta=True
    ) as bar:
        yield lambda _step: bar.update(1)


def _camera_count(reader: RecordingReader, topic: str | None) -> int | None:
    wanted = topic or topics.CAMERA_IMAGE
    for ti in reader.summary().topics:
        if ti.topic == wanted or (topic is None and ti.schema_name == "foxglove.CompressedImage"):
            return ti.message_count
    return None


def format_replay(report: ReplayReport, source: Path) -> str:
    """The replay summary for a terminal."""
    lines = [f"{source}: camera {report.camera_topic}"]
    lines.append(
        format_summary(report.summary, profile=report.profile, origin=report.recording_start)
    )
    if report.undecodable_frames:
        lines.append(f"undecodable frames skipped: {report.undecodable_frames}")
    if not report.input_complete:
        lines.append(
            "input was damaged; replayed what was readable: " + "; ".join(report.input_problems)
        )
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


@main.command()
@click.argument("recording", type=click.Path(path_type=Path, dir_okay=False))
@click.option(
    "-o",
    "--output",
    type=click.Path(path_type=Path, dir_okay=False),
    help="Write a results MCAP here (results, overlays, gate decisions, config).",
)
@click.option(
    "--jsonl",
    "jsonl_path",
    type=click.Path(path_type=Path, dir_okay=False),
    help="Write one JSON object per frame here.",
)
@_config_option
@_profile_option
@click.option(
    "--start",
    help="Start at this time: seconds into the recording, HH:MM[:SS] UTC, "
    "or an absolute log time with 'ns'.",
)
@click.option("--end", help="Stop before this time (same forms as --start).")
@click.option("--camera-topic", help="The camera topic (default: the only CompressedImage one).")
@click.option(
    "--rate",
    type=click.FloatRange(min=0.0, min_open=True),
    help="Pace at this multiple of real time (default: as fast as possible).",
)
@click.option(
    "--copy-inputs",
    is_flag=True,
    help="Copy every input topic into the results MCAP, so it opens with everything.",
)
@click.option("--json", "as_json", is_flag=True, help="Print the report as JSON.")
@handle_errors
def replay(
    recording: Path,
    output: Path | None,
    jsonl_path: Path | None,
    config_path: Path | None,
    profile: str,
    start: str | None,
    end: str | None,
    camera_topic: str | None,
    rate: float | None,
    copy_inputs: bool,
    as_json: bool,
) -> None:
    """Replay RECORDING through the detector, deterministically, in log-time order.

    Each frame is joined with the newest vehicle speed at or before it. The summary ends
    with the digest of the results: the same recording and configuration give the same
    digest in any run, process or thread count.
    """
    cfg = _detector_config(config_path, profile)
    with contextlib.ExitStack() as stack:
        stream = stack.enter_context(_open_binary(recording, "rb"))
        reader = _open_reader(recording, stream)
        first = reader.summary().start_time or 0
        options = ReplayOptions(
            camera_topic=camera_topic,
            start=parse_time(start, first) if start else None,
            end=parse_time(end, first) if end else None,
            rate=rate,
        )
        results = stack.enter_context(_open_binary(output, "wb")) if output else None
        lines = stack.enter_context(_open_text(jsonl_path)) if jsonl_path else None
        progress = stack.enter_context(
            _frame_progress(_camera_count(reader, camera_topic), "replaying")
        )
        try:
            report = run_replay(
                reader,
                cfg,
                options,
                results=results,
                jsonl=lines,
                copy_inputs=copy_inputs,
                on_frame=progress,
            )
        except RecordingError as err:
            raise RecordingError(f"{recording}: {err}") from err
    if as_json:
        click.echo(json.dumps({"recording": str(recording), **report.to_json()}, indent=2))
    else:
        click.echo(format_replay(report, recording))


def _open_binary(path: Path, mode: str) -> BinaryIO:
    try:
        return cast(BinaryIO, path.open(mode))
    except FileNotFoundError as err:
        raise ZsdError(f"{path}: no such file") from err
    except IsADirectoryError as err:
        raise ZsdError(f"{path}: is a directory") from err
    except OSError as err:
        raise ZsdError(f"{path}: cannot open: {err.strerror or err}") from err


# --- synth and eval ---------------------------------------------------------------------


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError as err:
        raise click.BadParameter(f"{text!r}: expected WIDTHxHEIGHT, e.g. 704x576") from err
    if not (32 <= w <= 4096 and 32 <= h <= 4096):
        raise click.BadParameter(f"{text!r}: width and height must be 32..4096")
    return w, h


def _write_synth(spec: ClipSpec, path: Path, quality: int) -> SynthWriteReport:
    with _open_binary(path, "wb") as stream:
        return write_synth_recording(generate_clip(spec), stream, jpeg_quality=quality)


@main.command()
@click.argument("scenario", type=click.Choice(sorted(SCENARIOS)))
@click.option(
    "-o",
    "--output",
    required=True,
    type=click.Path(path_type=Path, dir_okay=False),
    help="The recording to write (.mcap).",
)
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True)
@click.option(
    "--seconds", type=click.FloatRange(min=0.2, max=3600), default=10.0, show_default=True
)
@click.option("--size", default="704x576", show_default=True, help="WIDTHxHEIGHT.")
@click.option("--fps", type=click.FloatRange(min=1, max=120), default=25.0, show_default=True)
@click.option(
    "--confounder",
    "confounders",
    multiple=True,
    type=click.Choice([c.value for c in Confounder]),
    help="Add a confounder (repeatable).",
)
@click.option("--jpeg-quality", type=click.IntRange(1, 100), default=85, show_default=True)
@handle_errors
def synth(
    scenario: str,
    output: Path,
    seed: int,
    seconds: float,
    size: str,
    fps: float,
    confounders: tuple[str, ...],
    jpeg_quality: int,
) -> None:
    """Simulate SCENARIO (camera over a road plane, truck-like CAN, labels) into a recording.

    The same seed gives the same recording, byte for byte.
    """
    spec = ClipSpec(scenario, seed, seconds, _size(size), fps, parse_confounders(confounders))
    report = _write_synth(spec, output, jpeg_quality)
    click.echo(
        f"{output}: {spec.name}, {report.frames} frames, {report.can_frames} CAN frames, "
        f"{report.brake_events} brake demands ({report.false_braking_events} false)"
    )


@main.command(name="synth-set")
@click.option(
    "-o",
    "--output",
    "outdir",
    required=True,
    type=click.Path(path_type=Path, file_okay=False),
    help="Directory to write into.",
)
@click.option(
    "--seconds",
    type=click.FloatRange(min=0.5, max=600),
    default=4.0,
    show_default=True,
    help="Length of each clip.",
)
@click.option("--size", default="704x576", show_default=True, help="WIDTHxHEIGHT.")
@click.option("--seeds", default="0,1", show_default=True, help="Comma-separated seeds.")
@click.option("--jpeg-quality", type=click.IntRange(1, 100), default=85, show_default=True)
@click.option(
    "--faults",
    is_flag=True,
    help="Write the fault matrix instead: camera and bus faults, expected states in the labels.",
)
@handle_errors
def synth_set(
    outdir: Path, seconds: float, size: str, seeds: str, jpeg_quality: int, faults: bool
) -> None:
    """Write the whole benchmark set: every scenario, every confounder, some combinations.

    Per seed also idling and stop-and-go under the strongest cab shake (the image swings
    1-1.5 px; the default draws give 0.2-0.6 px). With --faults, the fault matrix: a
    frozen camera (whole clip, halfway), dropped and duplicated frames, a camera clock
    that jumps, a covered lens, CAN silence, a stuck speed, CCVS1 "not available", an
    AEBS1 demand held across a launch, OBD-II polled slowly.
    """
    try:
        seed_list = tuple(int(s) for s in seeds.split(",") if s.strip())
    except ValueError as err:
        raise click.BadParameter(f"{seeds!r}: expected integers like 0,1") from err
    make = fault_set if faults else benchmark_set
    specs = make(seconds=seconds, size=_size(size), seeds=seed_list or (0,))
    try:
        outdir.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ZsdError(f"{outdir}: cannot create: {err.strerror or err}") from err
    with _frame_progress(len(specs), "simulating") as progress:
        for spec in specs:
            _write_synth(spec, outdir / f"{spec.name}.mcap", jpeg_quality)
            progress(spec)
    click.echo(f"{outdir}: {len(specs)} recordings")


def _recording_paths(items: tuple[Path, ...]) -> list[Path]:
    paths: list[Path] = []
    for item in items:
        if item.is_dir():
            paths += sorted(item.glob("*.mcap"))
        elif item.exists():
            paths.append(item)
        else:
            raise ZsdError(f"{item}: no such file or directory")
    if not paths:
        raise ZsdError("no .mcap recordings found in " + ", ".join(map(str, items)))
    return paths


@main.command(name="eval")
@click.argument("recordings", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option(
    "--profile",
    "profiles",
    multiple=True,
    type=click.Choice(PROFILES),
    help="Profile to score (repeatable; default: paper and default side by side).",
)
@click.option(
    "--config",
    "config_paths",
    multiple=True,
    type=click.Path(path_type=Path, dir_okay=False),
    help="Also score this configuration TOML (repeatable).",
)
@click.option(
    "--report",
    "report_dir",
    type=click.Path(path_type=Path, file_okay=False),
    help="Write a Markdown report with confusion-matrix PNGs here.",
)
@click.option("--json", "as_json", is_flag=True, help="Print the scores as JSON.")
@handle_errors
def eval_command(
    recordings: tuple[Path, ...],
    profiles: tuple[str, ...],
    config_paths: tuple[Path, ...],
    report_dir: Path | None,
    as_json: bool,
) -> None:
    """Score profiles on labelled RECORDINGS (files or directories), side by side.

    Three- and two-class precision, recall and F1 laid out like the paper's tables 3 and 4,
    confusion matrices, the unknown rate, the unsafe rate (moving frames called static or
    vibration) by true speed band, and latency at the recordings' resolution (table 5).
    """
    paths = _recording_paths(recordings)
    configs = [load_profile(p) for p in (profiles or (() if config_paths else PROFILES))]
    configs += [load_config(p) for p in config_paths]
    total = len(paths) * len(configs)
    with _frame_progress(total, "evaluating") as progress:
        run = evaluate(paths, configs, on_progress=lambda name, path: progress(path))
    if report_dir is not None:
        written = write_report(run, report_dir)
        click.echo(f"report: {written}", err=True)
    if as_json:
        click.echo(json.dumps(run.to_json(), indent=2))
    else:
        click.echo(format_tables(run))


# ---------------------------------------------------------------------------------------------
# Recorder and import: `record`, `import`, `bench-recorder` (zsd_replay.recorder, .importer).
# ---------------------------------------------------------------------------------------------


def _can_id(value: str | None) -> int | None:
    """Parse a CAN identifier given in decimal or 0x-hex."""
    if value is None:
        return None
    try:
        return int(value, 0)
    except ValueError as err:
        raise ConfigError(f"--trigger-can-id {value!r} is not a CAN identifier") from err


@main.command()
@click.option("--camera", "camera_source", required=True, help="Device index, URL or file.")
@click.option("--camera-name", default="camera", show_default=True)
@click.option("--can-interface", help="python-can interface (socketcan, pcan, virtual...).")
@click.option("--can-channel", help="CAN channel, e.g. can0 (needed with --can-interface).")
@click.option("--can-bitrate", type=click.IntRange(min=1), help="CAN bitrate in bit/s.")
@click.option("--dbc", type=click.Path(path_type=Path, dir_okay=False), help="Fleet DBC.")
@click.option("--obd-poll-hz", type=click.FloatRange(0, 100), default=0.0, show_default=True)
@click.option(
    "-o", "--output", "output_dir", required=True, type=click.Path(path_type=Path, file_okay=False)
)
@click.option("--segment-seconds", type=click.FloatRange(min=0.1), default=60.0, show_default=True)
@click.option("--segment-bytes", type=click.IntRange(min=0), default=0, help="0: no limit.")
@click.option("--min-free-mb", type=click.FloatRange(min=0), default=0.0, help="Disk floor.")
@click.option("--snapshot-before", type=click.FloatRange(min=0), default=0.0, help="Seconds.")
@click.option("--snapshot-after", type=click.FloatRange(min=0), default=0.0, help="Seconds.")
@click.option("--trigger-can-id", help="A CAN id (0x.. or decimal) that triggers a snapshot.")
@click.option("--detect", is_flag=True, help="Run the detector live (/detector/live_result).")
@_config_option
@_profile_option
@click.option("--vehicle-id", default="vehicle", show_default=True)
@click.option("--duration", type=click.FloatRange(min=0, min_open=True), help="Stop after S s.")
@click.option("--jpeg-quality", type=click.IntRange(1, 100), default=85, show_default=True)
@click.option("--simulate-ecu-kmh", type=float, hidden=True, help="Test aid: ECU sim (virtual).")
@click.option("--json", "as_json", is_flag=True, help="Print the totals as JSON.")
@handle_errors
def record(
    camera_source: str,
    camera_name: str,
    can_interface: str | None,
    can_channel: str | None,
    can_bitrate: int | None,
    dbc: Path | None,
    obd_poll_hz: float,
    output_dir: Path,
    segment_seconds: float,
    segment_bytes: int,
    min_free_mb: float,
    snapshot_before: float,
    snapshot_after: float,
    trigger_can_id: str | None,
    detect: bool,
    config_path: Path | None,
    profile: str,
    vehicle_id: str,
    duration: float | None,
    jpeg_quality: int,
    simulate_ecu_kmh: float | None,
    as_json: bool,
) -> None:
    """Record a camera and a CAN bus, synchronized, into MCAP segments under OUTPUT.

    Segments are cut every --segment-seconds (or --segment-bytes); the open one ends in
    '.open' and a crash-left one is recovered on the next start. With --snapshot-before/after
    only events are written: AEBS1 brake demand, SIGUSR1 or --trigger-can-id. SIGINT/SIGTERM
    stop cleanly. --simulate-ecu-kmh (hidden, tests and benchmarks) runs a simulated truck
    ECU on the same virtual bus.
    """
    if can_interface is not None and can_channel is None:
        raise ConfigError("--can-interface needs --can-channel")
    if simulate_ecu_kmh is not None and can_interface != "virtual":
        raise ConfigError("--simulate-ecu-kmh needs --can-interface virtual")
    cfg = _detector_config(config_path, profile)
    db = load_dbc(dbc) if dbc is not None else None
    attachments = []
    if dbc is not None:
        attachments.append((dbc.name, dbc.read_bytes(), "application/x-dbc"))
    rec_cfg = RecorderConfig(
        output_dir=output_dir,
        vehicle_id=vehicle_id,
        camera_name=camera_name,
        roi_profile=cfg.name,
        segment_seconds=segment_seconds,
        segment_bytes=segment_bytes,
        min_free_bytes=round(min_free_mb * 1024 * 1024),
        snapshot_before_s=snapshot_before,
        snapshot_after_s=snapshot_after,
        trigger_can_id=_can_id(trigger_can_id),
        jpeg_quality=jpeg_quality,
        obd_poll_hz=obd_poll_hz,
        can_channel=can_channel or "",
        config_toml=config_to_toml(cfg),
        duration_s=duration,
    )
    bus = ecu_bus = ecu = None
    if can_interface is not None:
        assert can_channel is not None
        bus = open_bus(can_interface, can_channel, can_bitrate)
    detector = ZeroSpeedDetector(cfg) if detect else None
    recorder = Recorder(
        rec_cfg,
        camera=lambda: CvCamera(camera_source),
        bus=bus,
        decoder=CanDecoder(db),
        detector=detector,
        attachments=attachments,
    )
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    if hasattr(signal, "SIGUSR1"):
        signal.signal(signal.SIGUSR1, lambda *_: recorder.trigger_snapshot())
    try:
        if simulate_ecu_kmh is not None:
            assert can_channel is not None
            ecu_bus = open_bus("virtual", can_channel)
            speed = simulate_ecu_kmh
            ecu = SimulatedTruckEcu(ecu_bus, lambda _t: speed)
            ecu.start()
        result = recorder.run(stop)
    finally:
        if ecu is not None:
            ecu.stop()
        for b in (bus, ecu_bus):
            if b is not None:
                b.shutdown()
    s = result.stats
    if as_json:
        payload = {
            "segments": [str(p) for p in result.segments],
            "recovered": [str(r.path) for r in result.recovered],
            "deleted": [str(p) for p in result.deleted],
            "stats": _jsonable(s),
        }
        click.echo(json.dumps(payload, indent=2))
        return
    for seg in result.recovered:
        click.echo(f"recovered {seg.open_path} -> {seg.path} ({seg.messages} messages)")
    click.echo(
        f"{len(result.segments)} segments in {output_dir}: {s.frames_recorded} frames recorded "
        f"of {s.frames_captured} captured ({s.frames_dropped} dropped), {s.can_recorded} CAN "
        f"frames ({s.can_dropped} messages dropped, {s.can_errors} errors), "
        f"{s.detector_results} detector results ({s.detector_skipped} skipped), "
        f"{s.bytes_written} bytes, {s.files_deleted} old segments deleted"
    )


@main.command(name="import")
@click.argument("video", type=click.Path(path_type=Path, dir_okay=False))
@click.option("--can", "can_log", type=click.Path(path_type=Path, dir_okay=False))
@click.option("--labels", type=click.Path(path_type=Path, dir_okay=False), help="frame,state CSV")
@click.option("--can-offset", type=float, default=0.0, show_default=True, help="Seconds.")
@click.option("--dbc", type=click.Path(path_type=Path, dir_okay=False), help="Fleet DBC.")
@click.option("--vehicle-id", default="imported", show_default=True)
@click.option("-o", "--output", required=True, type=click.Path(path_type=Path, dir_okay=False))
@handle_errors
def import_command(
    video: Path,
    can_log: Path | None,
    labels: Path | None,
    can_offset: float,
    dbc: Path | None,
    vehicle_id: str,
    output: Path,
) -> None:
    """Turn VIDEO, a CAN log (ASC, BLF, .log, TRC, CSV) and labels into one recording.

    Frame times come from the video's frame rate, CAN times from the log's timestamps
    relative to its first frame, shifted by --can-offset seconds.
    """
    if not video.is_file():
        raise SourceError(f"{video}: no such file")
    parsed = None
    if labels is not None:
        try:
            with labels.open(encoding="utf-8", newline="") as stream:
                parsed = read_labels(stream, source=str(labels))
        except (OSError, UnicodeDecodeError) as err:
            raise SourceError(f"{labels}: cannot read labels: {err}") from err
    db = load_dbc(dbc) if dbc is not None else None
    try:
        out = output.open("wb")
    except OSError as err:
        raise RecordingError(f"{output}: cannot write: {err}") from err
    try:
        with out:
            report = import_recording(
                str(video),
                out,
                can_log=str(can_log) if can_log is not None else None,
                labels=parsed,
                can_offset_s=can_offset,
                dbc=db,
                vehicle_id=vehicle_id,
            )
    except BaseException:
        output.unlink(missing_ok=True)
        raise
    click.echo(
        f"{output}: {report.frames} frames ({report.width}x{report.height} at "
        f"{report.fps:g} fps), {report.can_frames} CAN frames, {report.vehicle_messages} "
        f"vehicle messages, {report.labels} labels"
    )


@main.command(name="bench-recorder")
@click.option("--seconds", type=click.FloatRange(min=1), default=60.0, show_default=True)
@click.option("--fps", type=click.FloatRange(min=1, max=120), default=30.0, show_default=True)
@click.option("--width", type=click.IntRange(min=16), default=1280, show_default=True)
@click.option("--height", type=click.IntRange(min=16), default=720, show_default=True)
@click.option("--can-rate", type=click.FloatRange(min=0), default=2000.0, show_default=True)
@click.option("--json", "as_json", is_flag=True, help="Print the figures as JSON.")
@handle_errors
def bench_recorder(
    seconds: float, fps: float, width: int, height: int, can_rate: float, as_json: bool
) -> None:
    """Run the recorder on generated frames and a simulated ECU; report drops, CPU, bytes."""
    r = run_recorder_bench(
        seconds=seconds, width=width, height=height, fps=fps, can_rate_hz=can_rate
    )
    if as_json:
        click.echo(json.dumps({**_jsonable(r), "cpu_cores": r.cpu_cores}, indent=2))
        return
    click.echo(
        f"recorder, {r.width}x{r.height} at {r.fps:g} fps + {r.can_rate_hz:g} CAN frames/s "
        f"for {r.wall_s:.1f} s\n"
        f"  camera: {r.frames_captured} captured, {r.frames_recorded} recorded, "
        f"{r.frames_dropped} dropped\n"
        f"  CAN:    {r.can_sent} sent, {r.can_received} received, {r.can_recorded} recorded, "
        f"{r.can_dropped} messages dropped\n"
        f"  CPU:    {r.cpu_s:.1f} s over {r.wall_s:.1f} s = {r.cpu_cores:.2f} cores "
        f"(recorder and ECU sim)\n"
        f"  disk:   {r.bytes_written} bytes in {r.segments} segments "
        f"({r.bytes_written / r.wall_s / 1e6:.2f} MB/s)"
    )


# ---------------------------------------------------------------------------------------------
# Regression checks and fleet batch: `check`, `batch`, `bench-replay` (zsd_replay.replay).
# ---------------------------------------------------------------------------------------------


def _check_configs(
    recording: Path, config: DetectorConfig | None, profiles: tuple[str, ...], update: bool
) -> list[DetectorConfig]:
    """The configurations to check ``recording`` with (see ``check``)."""
    if config is not None:
        return [config]
    names = list(profiles) or [p for p in expected_profiles(recording) if p in PROFILES]
    if not names:
        names = list(PROFILES) if update else []
    return [load_profile(n) for n in names]


def _read_expected(path: Path) -> Any:
    """The parsed expected output at ``path``, or ``None`` when there is none yet."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        return None
    except UnicodeDecodeError as err:
        raise RecordingError(f"{path}: not UTF-8 text: {err}") from err
    except OSError as err:
        raise RecordingError(f"{path}: cannot read: {err.strerror or err}") from err
    return parse_expected(text, source=str(path))


@main.command()
@click.argument("recordings", nargs=-1, type=click.Path(path_type=Path))
@click.option(
    "--profile",
    "profiles",
    type=click.Choice(PROFILES),
    multiple=True,
    help="Check with this profile (repeatable; default: each with an expected file).",
)
@_config_option
@click.option(
    "--update",
    is_flag=True,
    help="Write the actual outputs as the new expected ones (after the report; exit 0).",
)
@click.option("--json", "as_json", is_flag=True, help="Print the reports as JSON.")
@handle_errors
def check(
    recordings: tuple[Path, ...],
    profiles: tuple[str, ...],
    config_path: Path | None,
    update: bool,
    as_json: bool,
) -> None:
    """Replay regression RECORDINGS and compare with their expected outputs.

    RECORDINGS are .mcap files or directories of them (default: recordings/). The expected
    output of NAME.mcap with profile P is NAME.P.expected.tsv beside it; each recording is
    checked with every profile that has one (--update with none yet: paper and default).
    A --config file is checked against the expected output named after its `name`.
    Exit 0 when everything matches, 1 on any difference or missing expected output.
    """
    roots = recordings or (Path("recordings"),)
    for root in roots:
        if not root.exists():
            raise ZsdError(f"{root}: no such file or directory")
    paths = find_recordings(roots)
    if not paths:
        raise ZsdError(f"no .mcap recordings in {', '.join(str(r) for r in roots)}")
    custom = load_config(config_path) if config_path is not None else None
    failed = False
    checks: list[dict[str, Any]] = []
    for recording in paths:
        configs = _check_configs(recording, custom, profiles, update)
        if not configs:
            failed = True
            message = f"{recording}: no expected output (make one with --update)"
            checks.append({"recording": str(recording), "status": "missing", "error": message})
            if not as_json:
                click.echo(message)
            continue
        for cfg in configs:
            target = expected_path(recording, cfg.name)
            expected = _read_expected(target)
            with _open_binary(recording, "rb") as stream:
                reader = _open_reader(recording, stream)
                label = f"{recording.name} [{cfg.name}]"
                with _frame_progress(_camera_count(reader, None), label) as progress:
                    try:
                        report = run_replay(reader, cfg, keep_results=True, on_frame=progress)
                    except RecordingError as err:
                        raise RecordingError(f"{recording}: {err}") from err
            actual = ExpectedOutput.from_report(report, recording=recording.name)
            entry: dict[str, Any] = {
                "recording": str(recording),
                "profile": cfg.name,
                "expected_file": str(target),
            }
            if expected is None:
                entry["status"] = "missing"
                text = f"{recording.name} [{cfg.name}]: no expected output {target}"
                failed = failed or not update
            else:
                diff = compare(expected, actual)
                entry["status"] = "ok" if diff.passed else "differs"
                entry["diff"] = diff.to_json()
                text = format_diff(diff, origin=report.recording_start)
                failed = failed or not diff.passed
            if update:
                new_text = format_expected(actual)
                old_text = target.read_text(encoding="utf-8") if expected is not None else None
                entry["updated"] = new_text != old_text
                if entry["updated"]:
                    try:
                        target.write_text(new_text, encoding="utf-8")
                    except OSError as err:
                        raise ZsdError(f"{target}: cannot write: {err.strerror or err}") from err
                    text += f"\n  updated {target}"
            checks.append(entry)
            if not as_json:
                click.echo(text)
    if as_json:
        click.echo(json.dumps({"passed": not failed, "checks": checks}, indent=2))
    sys.exit(0 if update or not failed else 1)


def _batch_progress(total: int) -> contextlib.AbstractContextManager[Callable[[Any], None]]:
    """Recordings done / total with frames per second on a terminal; nothing elsewhere."""

    @contextlib.contextmanager
    def bar() -> Iterator[Callable[[Any], None]]:
        if not _progress_enabled():
            yield lambda _row: None
            return
        start = time.perf_counter()
        frames = 0

        def show(_row: Any) -> str:
            elapsed = max(time.perf_counter() - start, 1e-9)
            return f"{frames / elapsed:.1f} frames/s"

        with click.progressbar(
            length=total, label="replaying", file=sys.stderr, show_pos=True, item_show_func=show
        ) as progress:

            def done(row: Any) -> None:
                nonlocal frames
                frames += row.frames
                progress.update(1, row)

            yield done

    return bar()


def format_batch(report: Any) -> str:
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
    lines.append(
        f"{j['recordings']} recordings, {j['succeeded']} replayed, {j['failed']} failed; "
        f"{j['frames']} frames in {report.seconds:.2f} s ({report.frames_per_second:.1f} "
        f"frames/s) on {report.workers} {report.engine.value} workers, profile {j['profile']}"
    )
    tables = [report.csv_path] + ([report.parquet_path] if report.parquet_path else [])
    lines.append("table: " + ", ".join(tables))

    return "\n".join(lines)


@main.command()
@click.argument("recordings", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option(
    "-o",
    "--outdir",
    required=True,
    type=click.Path(path_type=Path, file_okay=False),
    help="Where NAME.results.mcap, NAME.jsonl and batch.csv go.",
)
@click.option(
    "--workers",
    type=click.IntRange(min=1),
    default=lambda: os.cpu_count() or 1,
    show_default="the CPU count",
    help="Recordings replayed in parallel.",
)
@click.option(
    "--ray",
    "ray_address",
    is_flag=False,
    flag_value="local",
    default=None,
    metavar="[ADDRESS]",
    help="Run on Ray: alone or 'local' starts a local cluster; 'auto' or HOST:PORT joins one.",
)
@_config_option
@_profile_option
@click.option(
    "--format",
    "table_format",
    type=click.Choice(["csv", "parquet"]),
    default="csv",
    show_default=True,
    help="Also write batch.parquet (needs pyarrow); batch.csv is always written.",
)
@click.option("--json", "as_json", is_flag=True, help="Print the report as JSON.")
@handle_errors
def batch(
    recordings: tuple[Path, ...],
    outdir: Path,
    workers: int,
    ray_address: str | None,
    config_path: Path | None,
    profile: str,
    table_format: str,
    as_json: bool,
) -> None:
    """Replay many RECORDINGS (.mcap files or directories) in parallel into OUTDIR.

    A local process pool by default, Ray with --ray. Each recording gives the same results
    and digest as `replay`; one that fails is reported and the others go on. Exit 0 when
    every recording was replayed, 3 when some (or all) failed.
    """
    for root in recordings:
        if not root.exists():
            raise ZsdError(f"{root}: no such file or directory")
    paths = find_recordings(recordings)
    if not paths:
        raise ZsdError(f"no .mcap recordings in {', '.join(str(r) for r in recordings)}")
    cfg = _detector_config(config_path, profile)
    with _batch_progress(len(paths)) as progress:
        report = batch_replay(
            paths,
            outdir,
            config=cfg,
            workers=workers,
            engine=BatchEngine.POOL if ray_address is None else BatchEngine.RAY,
            ray_address=ray_address,
            on_done=progress,
            table_format=table_format,
        )
    if as_json:
        click.echo(json.dumps(report.to_json(), indent=2))
    else:
        click.echo(format_batch(report))
    sys.exit(3 if report.failed else 0)


@main.command(name="bench-replay")
@click.option(
    "--seconds",
    type=click.FloatRange(min=1.0, max=600.0),
    default=4.0,
    show_default=True,
    help="Length of each synthetic 25 fps recording.",
)
@click.option(
    "--recordings",
    type=click.IntRange(min=2, max=64),
    default=4,
    show_default=True,
    help="Recordings in the batch-scaling cases.",
)
@click.option("--size", default="704x576", show_default=True, help="Frame size WIDTHxHEIGHT.")
@_profile_option
@click.option("--no-ray", is_flag=True, help="Leave out the Ray cases.")
@click.option("--json", "as_json", is_flag=True, help="Print the figures as JSON.")
@handle_errors
def bench_replay(
    seconds: float, recordings: int, size: str, profile: str, no_ray: bool, as_json: bool
) -> None:
    """Time replay throughput (frames/s, x real time): in process, parallel, pool vs Ray."""
    try:
        w, h = (int(v) for v in size.lower().split("x"))
    except ValueError as err:
        raise ConfigError(f"--size {size!r}: want WIDTHxHEIGHT, e.g. 704x576") from err

    def on_case(name: str) -> None:
        if _progress_enabled():
            click.echo(f"{name}...", err=True)

    report = run_replay_bench(
        seconds=seconds,
        size=(w, h),
        recordings=recordings,
        profile=profile,
        engines=("pool",) if no_ray else ("pool", "ray"),
        on_case=on_case,
    )
    if as_json:
        click.echo(json.dumps(report.to_json(), indent=2))
    else:
        click.echo(format_replay_bench(report))


# At the desk: `events` and `view` (zsd_replay.replay.review, zsd_replay.viewer).
# ---------------------------------------------------------------------------------------------


def _window(reader: RecordingReader, start: str | None, end: str | None) -> ReplayOptions:
    first = reader.summary().start_time or 0
    return ReplayOptions(
        start=parse_time(start, first) if start else None,
        end=parse_time(end, first) if end else None,
    )


def format_events(review: Review, source: Path) -> str:
    """The events of a review for a terminal: seconds into the recording and UTC clock time."""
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


_start_option = click.option(
    "--start",
    help="From this time: seconds into the recording, HH:MM[:SS] UTC, or a log time with 'ns'.",
)
_end_option = click.option("--end", help="Up to this time (same forms as --start).")
_replay_option = click.option(
    "--replay/--use-results",
    "force_replay",
    default=None,
    help="Replay even when the file carries results and inputs (default: use them), "
    "or insist on the results.",
)


def _use_results(force_replay: bool | None) -> bool | None:
    return None if force_replay is None else not force_replay


@main.command()
@click.argument("recording", type=click.Path(path_type=Path, dir_okay=False))
@_config_option
@_profile_option
@_start_option
@_end_option
@_replay_option
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@handle_errors
def events(
    recording: Path,
    config_path: Path | None,
    profile: str,
    start: str | None,
    end: str | None,
    force_replay: bool | None,
    as_json: bool,
) -> None:
    """List the moments worth a look in RECORDING, sorted by time, with their evidence.

    Where CAN and the camera disagree about moving, where a brake request met a standing
    truck, where the gate held one back, where the camera could not tell. RECORDING is a
    recording (replayed now) or a results file written by 'replay --copy-inputs' (read
    back without replaying).
    """
    cfg = _detector_config(config_path, profile)
    with _open_binary(recording, "rb") as stream:
        reader = _open_reader(recording, stream)
        options = _window(reader, start, end)
        with _frame_progress(_camera_count(reader, None), "replaying") as progress:
            try:
                review = review_recording(
                    reader,
                    cfg,
                    options,
                    use_results=_use_results(force_replay),
                    overlay=False,
                    on_frame=progress,
                )
            except RecordingError as err:
                raise RecordingError(f"{recording}: {err}") from err
    if as_json:
        origin = review.recording_start
        payload = {
            "recording": str(recording),
            "source": review.source.value,
            "profile": review.config.name,
            "recording_start": origin,
            "recording_start_utc": clock_time(origin),
            "frames": review.frames,
            "events": [event_record(e, origin) for e in review.events],
        }
        click.echo(json.dumps(payload, indent=2))
    else:
        click.echo(format_events(review, recording))


@main.command()
@click.argument("recording", type=click.Path(path_type=Path, dir_okay=False))
@click.option(
    "--save",
    "save_path",
    type=click.Path(path_type=Path, dir_okay=False),
    help="Write an .rrd file here (CI artefacts, offline viewing) instead of spawning a viewer.",
)
@click.option("--web", is_flag=True, help="Serve the web viewer on 127.0.0.1 until Ctrl-C.")
@click.option("--web-port", type=click.IntRange(1, 65535), default=9090, show_default=True)
@click.option(
    "--grpc-port",
    type=click.IntRange(1, 65535),
    default=9876,
    show_default=True,
    help="Port of the data server the web viewer reads from.",
)
@_config_option
@_profile_option
@_start_option
@_end_option
@_replay_option
@handle_errors
def view(
    recording: Path,
    save_path: Path | None,
    web: bool,
    web_port: int,
    grpc_port: int,
    config_path: Path | None,
    profile: str,
    start: str | None,
    end: str | None,
    force_replay: bool | None,
) -> None:
    """Open RECORDING in rerun: frames, keypoints, statistics, CAN, brakes, events.

    Replays it (or reads back the results of 'replay --copy-inputs') and spawns a rerun
    viewer; --save writes an .rrd instead; --web serves the web viewer on 127.0.0.1. The
    events are listed here too, with their times, to jump to.
    """
    # rerun takes a second to import: only this command pays for it.
    from zsd_replay.viewer import ViewMode, serve_web, view_recording

    cfg = _detector_config(config_path, profile)
    with contextlib.ExitStack() as stack:
        if web and save_path is None:
            tmp = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="zsd-view-")))
            save_path = tmp / f"{recording.stem}.rrd"
        stream = stack.enter_context(_open_binary(recording, "rb"))
        reader = _open_reader(recording, stream)
        options = _window(reader, start, end)
        progress = stack.enter_context(_frame_progress(_camera_count(reader, None), "viewing"))
        try:
            review = view_recording(
                reader,
                cfg,
                options,
                mode=ViewMode.SAVE if save_path is not None else ViewMode.SPAWN,
                rrd_path=save_path,
                use_results=_use_results(force_replay),
                on_frame=progress,
            )
        except RecordingError as err:
            raise RecordingError(f"{recording}: {err}") from err
        click.echo(format_events(review, recording))
        if save_path is not None and not web:
            click.echo(f"rerun: {save_path}")
        if web:
            assert save_path is not None
            stream.close()
            serve_web(
                save_path,
                web_port=web_port,
                grpc_port=grpc_port,
                on_ready=lambda url: click.echo(f"web viewer: {url} (Ctrl-C to stop)"),
            )
