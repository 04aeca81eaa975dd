"""The ``zsd-replay`` command line: each command parses its arguments and calls the library."""

from __future__ import annotations

import os

# OpenCV and its FFmpeg backend print warnings of their own on a bad file; the CLI reports
# errors in one line of its own, so they are silenced before cv2 is first imported.
os.environ.setdefault("OPENCV_LOG_LEVEL", "SILENT")
os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")

import contextlib
import json
import sys
from collections.abc import Callable, Iterator
from functools import wraps
from pathlib import Path
from typing import Any, BinaryIO, TextIO, TypeVar, cast

import click

from zsd_replay import __version__
from zsd_replay.bench import run_bench
from zsd_replay.config import PROFILES, DetectorConfig, load_config, load_profile
from zsd_replay.detect import detect_video
from zsd_replay.detector import ZeroSpeedDetector
from zsd_replay.errors import RecordingError, ZsdError
from zsd_replay.formatting import format_bench, format_summary
from zsd_replay.recording import RecordingReader, topics
from zsd_replay.replay import ReplayOptions, ReplayReport, run_replay
from zsd_replay.timespec import parse_time
from zsd_replay.video import VideoSource

__all__ = ["main"]

F = TypeVar("F", bound=Callable[..., Any])


def handle_errors(func: F) -> F:
    """Turn a ``ZsdError`` into one line on stderr and exit code 1."""

    @wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except ZsdError as err:
            click.echo(f"zsd-replay: error: {err}", err=True)
            sys.exit(1)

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


def _open_reader(path: Path, stream: Any) -> Any:
    """Open a ``RecordingReader`` on ``stream``; errors name ``path``."""
    from zsd_replay.errors import RecordingError
    from zsd_replay.recording import RecordingReader

    try:
        return RecordingReader(stream)
    except RecordingError as err:
        raise RecordingError(f"{path}: {err}") from err


def _jsonable(value: Any) -> Any:
    """Plain JSON types of dataclasses, enums, mappings and tuples."""
    import dataclasses
    import enum
    from collections.abc import Mapping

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


def _format_info(path: Path, result: Any) -> list[str]:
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
    import json

    from zsd_replay.recording import recording_info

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
    from zsd_replay.errors import RecordingError
    from zsd_replay.recording import RecoverOutcome, recover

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


# ---------------------------------------------------------------------------------------------
# Regression checks and fleet batch: `check`, `batch`, `bench-replay` (zsd_replay.replay).
# ---------------------------------------------------------------------------------------------


def _check_configs(
    recording: Path, config: DetectorConfig | None, profiles: tuple[str, ...], update: bool
) -> list[DetectorConfig]:
    """The configurations to check ``recording`` with (see ``check``)."""
    from zsd_replay.replay.regression import expected_profiles

    if config is not None:
        return [config]
    names = list(profiles) or [p for p in expected_profiles(recording) if p in PROFILES]
    if not names:
        names = list(PROFILES) if update else []
    return [load_profile(n) for n in names]


def _read_expected(path: Path) -> Any:
    """The parsed expected output at ``path``, or ``None`` when there is none yet."""
    from zsd_replay.replay.regression import parse_expected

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
    from zsd_replay.replay.regression import (
        ExpectedOutput,
        compare,
        expected_path,
        find_recordings,
        format_diff,
        format_expected,
    )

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
    import time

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
    from zsd_replay.replay.batch import BatchEngine, batch_replay
    from zsd_replay.replay.regression import find_recordings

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
    from zsd_replay.bench_replay import format_replay_bench, run_replay_bench
    from zsd_replay.errors import ConfigError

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
