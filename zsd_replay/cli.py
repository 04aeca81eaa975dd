"""The ``zsd-replay`` command line: each command parses its arguments and calls the library."""

from __future__ import annotations

import math
import os
import signal
import stat
import threading

# OpenCV and its FFmpeg backend print warnings of their own on a bad file; the CLI reports
# errors in one line of its own, so they are silenced before cv2 is first imported.
os.environ.setdefault("OPENCV_LOG_LEVEL", "SILENT")
os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")

import contextlib
import json
import sys
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from functools import wraps
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO, TypeVar

import click
from click.core import ParameterSource

# Only what every command needs is imported here: `--help` and `info` start in a fraction
# of a second. Each command imports the rest (cv2, rerun, ray, python-can, cantools, synth,
# the benchmarks) in its body.
from zsd_replay import __version__
from zsd_replay.errors import ConfigError, ZsdError
from zsd_replay.formatting import (
    counted,
    first_few,
    format_batch,
    format_bench,
    format_check,
    format_events,
    format_info,
    format_record,
    format_recorder_bench,
    format_replay,
    format_summary,
    jsonable,
)

if TYPE_CHECKING:
    from zsd_replay.config import DetectorConfig
    from zsd_replay.gate import GateConfig
    from zsd_replay.recording import RecordingReader
    from zsd_replay.replay import ReplayOptions
    from zsd_replay.replay.batch import BatchRow
    from zsd_replay.vehicle_config import VehicleConfig

__all__ = ["main"]

F = TypeVar("F", bound=Callable[..., Any])


_MAX_ERROR = 400  # characters: a library's message quoting a file's bytes can run to pages


def _one_line(text: str) -> str:
    """``text`` on one line, cut at ``_MAX_ERROR`` characters."""
    line = " ".join(text.split())
    return line if len(line) <= _MAX_ERROR else line[: _MAX_ERROR - 5] + " ..."


def handle_errors(func: F) -> F:
    """Turn a ``ZsdError`` into one line on stderr and exit code 1 (Ctrl-C: 130)."""

    @wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except ZsdError as err:
            click.echo(f"zsd-replay: error: {_one_line(str(err))}", err=True)
            sys.exit(1)
        except _Terminated:
            click.echo("zsd-replay: terminated", err=True)
            sys.exit(143)
        except KeyboardInterrupt:
            click.echo("zsd-replay: interrupted", err=True)
            sys.exit(130)

    return wrapper  # type: ignore[return-value]


class _Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the program is, so that it unwinds as from Ctrl-C."""


def _terminate(_signum: int, _frame: Any) -> None:
    raise _Terminated


class _OneLineErrors(click.Group):
    """The command group, with a bad option or argument said in one line, as every error is.

    Click's own form is four lines (usage, a hint, a blank line, the error); here it is
    ``zsd-replay: error: ...`` with where to find the usage, exit status 2 as Click's.
    """

    def main(self, *args: Any, **kwargs: Any) -> Any:
        """Run the command line; every error ends in one line and an exit status."""
        kwargs["standalone_mode"] = False
        if threading.current_thread() is threading.main_thread():
            # A SIGTERM (a service manager, `timeout`, a CI job cancelled) unwinds as Ctrl-C
            # does: outputs being written are removed, not left as .NAME.tmp files, and a
            # server started is stopped. `record` sets its own handlers while it records.
            signal.signal(signal.SIGTERM, _terminate)
        try:
            code = super().main(*args, **kwargs)
        except click.exceptions.NoArgsIsHelpError as err:
            click.echo(err.format_message(), err=True)  # `zsd-replay` alone: the help
            sys.exit(err.exit_code)
        except click.UsageError as err:
            where = err.ctx.command_path if err.ctx is not None else "zsd-replay"
            hint = f"(see '{where} --help')"
            click.echo(f"zsd-replay: error: {_one_line(err.format_message())} {hint}", err=True)
            sys.exit(err.exit_code)
        except click.ClickException as err:
            click.echo(f"zsd-replay: error: {_one_line(err.format_message())}", err=True)
            sys.exit(err.exit_code)
        except click.Abort:
            click.echo("zsd-replay: interrupted", err=True)
            sys.exit(130)
        # Without standalone mode Click returns --help's and --version's exit status.
        sys.exit(code if isinstance(code, int) else 0)


@click.group(cls=_OneLineErrors, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="zsd-replay")
def main() -> None:
    """Record, replay and inspect camera + CAN logs for the zero-speed detector."""


class _FiniteRange(click.FloatRange):
    """A closed float range that refuses NaN, which compares false with either bound."""

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        number = super().convert(value, param, ctx)
        if math.isnan(number):
            self.fail(f"{value!r} is not a number.", param, ctx)
        return number


def _same_file(a: Path, b: Path) -> bool:
    """Whether ``a`` and ``b`` name one file (or folder), existing or to be written."""
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
        return a.resolve() == b.resolve()
    except (OSError, RuntimeError):  # a symlink loop (RuntimeError before Python 3.13)
        return os.path.abspath(a) == os.path.abspath(b)


def _creatable_folder(path: Path | None, option: str) -> None:
    """Refuse, before the work, an output folder that cannot be made (under a file).

    Found only when the report was written, it cost the whole run and a traceback.
    """
    if path is None:
        return
    existing = path
    while not existing.exists() and existing.parent != existing:
        existing = existing.parent
    if not existing.is_dir():
        raise ZsdError(f"{option} {path}: cannot create: {existing} is not a folder")


def _seekable_output(path: Path | None, option: str) -> None:
    """Refuse a FIFO or socket as an MCAP output: the writer seeks back into what it wrote."""
    from zsd_replay.atomic import stream_mode

    if path is not None and stream_mode(path) in (stat.S_IFIFO, stat.S_IFSOCK):
        raise ZsdError(f"{option} {path}: a recording needs a file it can seek in, not a pipe")


def _keep_inputs(inputs: Iterable[Path | None], outputs: Iterable[Path | None]) -> None:
    """Refuse, in one line, an output that is one of the inputs or given twice.

    Writing it would replace the input: the atomic rename replaces even a read-only file,
    so a recording, a video or a CAN log given as its own output would be gone.
    """
    from zsd_replay.atomic import stream_mode

    given = [p for p in inputs if p is not None]
    seen: list[Path] = []
    for out in outputs:
        if out is None or str(out) == "-" or stream_mode(out):
            continue  # a device or FIFO is written into, never replaced
        for p in given:
            if _same_file(out, p):
                raise ZsdError(f"{out}: is the input {p}: writing it would destroy the input")
        for q in seen:
            if _same_file(out, q):
                raise ZsdError(f"{out}: given as two outputs ({q}): one would replace the other")
        seen.append(out)


def _bag_files(source: Path | None) -> list[Path]:
    """A rosbag2 folder's own files (its storage and metadata.yaml), inputs all of them.

    An output compared with the folder alone passed: ``import BAG -o BAG/BAG.db3`` wrote a
    recording over the bag's data (audit). Any other input: none.
    """
    if source is None or not source.is_dir():
        return []
    try:
        return [p for p in source.iterdir() if p.is_file()]
    except OSError:
        return []


def _warn_if_damaged(reader: Any, recording: Path) -> None:
    """Say on stderr that ``recording`` lost data: what follows shows only what is readable.

    A file ``recover`` rewrote is whole again, and says what it lost: said here too.
    """
    report = reader.report
    if report.data_lost:
        first = report.problems[0] if report.problems else "data lost"
        click.echo(
            f"zsd-replay: warning: {recording}: damaged, showing what is readable: {first}",
            err=True,
        )
    _warn_if_recovered(reader, recording)


def _warn_if_recovered(reader: Any, recording: Path) -> None:
    """Say on stderr that ``recording`` is a file ``recover`` rewrote after a loss."""
    from zsd_replay.recording.recover import recovered_loss

    lost = recovered_loss(reader)
    if lost is not None:
        click.echo(
            f"zsd-replay: warning: {recording}: recovered after a loss, not the whole drive: "
            f"{_one_line(lost)}",
            err=True,
        )


def _progress_enabled() -> bool:
    return sys.stderr.isatty() and not os.environ.get("CI")


def _detector_config(config: Path | None, profile: str) -> DetectorConfig:
    from zsd_replay.config import load_config, load_profile

    return load_config(config) if config is not None else load_profile(profile)


def _vehicle_file(config: Path | None, vehicle: Path | None) -> VehicleConfig | None:
    """The vehicle file given with --vehicle, read and checked; None without one."""
    if vehicle is None:
        return None
    if config is not None:
        raise ConfigError("--vehicle and --config: give one (a vehicle file names its config)")
    from zsd_replay.vehicle_config import load_vehicle

    return load_vehicle(vehicle)


def _setup(
    config: Path | None, profile: str, vehicle: Path | None
) -> tuple[DetectorConfig, GateConfig | None]:
    """The detector's and the gate's configuration: a vehicle file's, or the profile's."""
    chosen = _vehicle_file(config, vehicle)
    if chosen is None:
        return _detector_config(config, profile), None
    return chosen.detector, chosen.gate


def _setup_args(config: Path | None, vehicle: Path | None) -> tuple[str, ...]:
    """The options that give another command the setup of ``_setup`` (a profile is not one).

    Absolute, as the recordings' paths are: the report's view commands are run from
    anywhere (a relative vehicle file worked only from the folder the batch ran in; audit).
    """
    if vehicle is not None:
        return ("--vehicle", str(vehicle.absolute()))
    if config is not None:
        return ("--config", str(config.absolute()))
    return ()


class _LazyChoice(click.Choice[str]):
    """A ``click.Choice`` whose choices are looked up when first needed, not at start-up."""

    def __init__(self, choices: Callable[[], Sequence[str]]) -> None:
        self._load = choices
        self._choices: tuple[str, ...] | None = None
        self.case_sensitive = True

    @property
    def choices(self) -> tuple[str, ...]:
        """The choices, loaded once."""
        if self._choices is None:
            self._choices = tuple(self._load())
        return self._choices

    @choices.setter
    def choices(self, value: tuple[str, ...]) -> None:
        self._choices = tuple(value)


def _profiles() -> tuple[str, ...]:
    from zsd_replay.config import PROFILES

    return PROFILES


_config_option = click.option(
    "--config",
    "config_path",
    type=click.Path(path_type=Path, dir_okay=False),
    help="A detector configuration TOML (overrides --profile).",
)
_vehicle_option = click.option(
    "--vehicle",
    "vehicle_path",
    type=click.Path(path_type=Path, dir_okay=False),
    help="A vehicle's configuration TOML: its profile, overrides and [gate] (over --profile).",
)
_topic_map_option = click.option(
    "--topic-map",
    type=click.Path(path_type=Path, dir_okay=False),
    help="A ROS bag's topics: camera, CAN, speed field (TOML).",
)
_profile_option = click.option(
    "--profile",
    type=_LazyChoice(_profiles),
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
@_vehicle_option
@click.option("--max-frames", type=click.IntRange(min=1), help="Stop after this many frames.")
@click.option(
    "--open-timeout",
    type=_FiniteRange(0.1, 600.0),
    default=3.0,
    show_default=True,
    help="A stream URL: give up opening it after this many seconds.",
)
@click.option(
    "--read-timeout",
    type=_FiniteRange(0.1, 600.0),
    default=2.0,
    show_default=True,
    help="A stream URL: take it as ended after this many seconds without a frame.",
)
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON.")
@handle_errors
def detect(
    source: str,
    jsonl_path: Path | None,
    config_path: Path | None,
    profile: str,
    vehicle_path: Path | None,
    max_frames: int | None,
    open_timeout: float,
    read_timeout: float,
    as_json: bool,
) -> None:
    """Run the detector over SOURCE: a video file, a camera index or a stream URL.

    Per-frame results go out as JSON lines; the state spans follow as a summary (on stderr
    when the JSON lines take stdout).
    """
    from zsd_replay.detector import ZeroSpeedDetector
    from zsd_replay.replay.detect import detect_video
    from zsd_replay.sources.video import VideoSource

    _keep_inputs([Path(source), config_path, vehicle_path], [jsonl_path])
    cfg, _ = _setup(config_path, profile, vehicle_path)
    to_stdout = jsonl_path is None or str(jsonl_path) == "-"
    summary_stream = sys.stderr if to_stdout else sys.stdout
    with contextlib.ExitStack() as stack:
        # The output before the source: a path it cannot write is said at once, not after
        # a stream's open timeout (it was never said: the stream's error came first).
        out = sys.stdout if to_stdout else stack.enter_context(_open_text(jsonl_path))  # type: ignore[arg-type]
        video = VideoSource(
            source,
            max_frames=max_frames,
            open_timeout_s=open_timeout,
            read_timeout_s=read_timeout,
        )
        total = video.declared_frames or None
        if max_frames is not None and total is not None:
            total = min(total, max_frames)
        progress = stack.enter_context(
            _frame_progress(total, "detecting", lines_on_stdout=to_stdout)
        )
        summary = detect_video(
            video,
            ZeroSpeedDetector(cfg),
            lambda line: out.write(line + "\n"),
            on_frame=progress,
        )
    if video.cut_short:
        click.echo(f"zsd-replay: warning: {source}: {video.cut_short}", err=True)
    if as_json:
        click.echo(json.dumps({"profile": cfg.name, **summary.to_json()}), file=summary_stream)
    else:
        click.echo(format_summary(summary, profile=cfg.name), file=summary_stream)


def _open_text(path: Path) -> contextlib.AbstractContextManager[TextIO]:
    # Written beside under a temporary name, renamed when whole: never a torn file.
    from zsd_replay.atomic import atomic_text

    return atomic_text(path)


# --- bench ------------------------------------------------------------------------------


@main.command()
@click.option(
    "--frames",
    type=click.IntRange(min=5, max=100_000),
    default=60,
    show_default=True,
    help="Frames timed per case.",
)
@click.option(
    "--profile",
    "profiles",
    type=_LazyChoice(_profiles),
    multiple=True,
    help="Profiles to time (default: both).",
)
@click.option("--json", "as_json", is_flag=True, help="Print the figures as JSON.")
@handle_errors
def bench(frames: int, profiles: tuple[str, ...], as_json: bool) -> None:
    """Time the detector per stage at 704x576 and 1280x720 (p50 / p95 / p99, ms)."""
    from zsd_replay.bench.detector import run_bench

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


@main.command()
@click.argument("recording", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@_topic_map_option
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@handle_errors
def info(recording: Path, topic_map: Path | None, as_json: bool) -> None:
    """Show the topics, rates, gaps, camera-to-CAN offset and metadata of RECORDING."""
    from zsd_replay.recording import recording_info
    from zsd_replay.sources.inputs import open_input

    with open_input(recording, verify=True, topic_map=topic_map) as reader:
        result = recording_info(reader)
    if as_json:
        click.echo(json.dumps({"path": str(recording), **jsonable(result)}, indent=2))
    else:
        click.echo(format_info(recording, result))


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
    from zsd_replay.recording import RecoverOutcome, describe_loss, recover_file

    _seekable_output(output, "-o")
    result = recover_file(broken, output)
    read = result.read
    for problem in read.problems:
        click.echo(f"{broken}: {problem}", err=True)
    for note in read.notes:
        click.echo(f"{broken}: note: {note}", err=True)
    if result.outcome is RecoverOutcome.NOTHING_READ:
        click.echo(f"zsd-replay: error: {broken}: no messages could be read", err=True)
    else:
        click.echo(
            f"{output}: {result.messages_written} messages on {result.channels_written} "
            f"channels, {result.metadata_written} metadata, {result.attachments_written} "
            f"attachments; {describe_loss(result)}"
        )
    sys.exit(result.outcome.exit_code)


# --- replay -----------------------------------------------------------------------------


@contextlib.contextmanager
def _frame_progress(
    total: int | None, label: str, *, lines_on_stdout: bool = False
) -> Iterator[Callable[[Any], None]]:
    """A progress bar with counts and rate on a terminal; nothing in CI or a pipe.

    ``lines_on_stdout``: the command's JSON lines go to stdout; on the same terminal the
    bar would be drawn into them, so there is none then.
    """
    if not _progress_enabled() or (lines_on_stdout and sys.stdout.isatty()):
        yield lambda _step: None
        return
    if not total:  # not known ahead (a bag): a count, not a bar stuck at 0/0
        done = 0

        def count(_step: Any) -> None:
            nonlocal done
            done += 1
            if done % 25 == 0:
                click.echo(f"\r{label}: {done} frames", err=True, nl=False)

        try:
            yield count
        finally:
            click.echo(f"\r{label}: {done} frames", err=True)
        return
    with click.progressbar(
        length=total or 0, label=label, file=sys.stderr, show_pos=True, show_eta=True
    ) as bar:
        yield lambda _step: bar.update(1)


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
    help="Write one JSON object per frame here ('-': stdout, the report then on stderr).",
)
@_config_option
@_profile_option
@_vehicle_option
@click.option(
    "--start",
    help="Start at this time: seconds into the recording, HH:MM[:SS] UTC, "
    "or an absolute log time with 'ns'.",
)
@click.option("--end", help="Stop before this time (same forms as --start).")
@click.option("--camera-topic", help="The camera topic (default: the only CompressedImage one).")
@_topic_map_option
@click.option(
    "--rate",
    type=_FiniteRange(min=0.01, max=1000.0),
    help="Pace at this multiple of real time, 0.01-1000 (default: as fast as possible).",
)
@click.option(
    "--copy-inputs",
    is_flag=True,
    help="Copy every input topic into the results MCAP, so it opens with everything.",
)
@click.option(
    "--allow-damaged",
    is_flag=True,
    help="Replay what is readable of a damaged recording (the damage is said on stderr).",
)
@click.option("--json", "as_json", is_flag=True, help="Print the report as JSON.")
@handle_errors
def replay(
    recording: Path,
    output: Path | None,
    jsonl_path: Path | None,
    config_path: Path | None,
    profile: str,
    vehicle_path: Path | None,
    start: str | None,
    end: str | None,
    camera_topic: str | None,
    topic_map: Path | None,
    rate: float | None,
    copy_inputs: bool,
    allow_damaged: bool,
    as_json: bool,
) -> None:
    """Replay RECORDING through the detector, deterministically, in log-time order.

    Each frame is joined with the newest vehicle speed at or before it. The summary ends
    with the digest of the results: the same recording and configuration give the same
    digest in any run, process or thread count. A ROS bag replays as its import would.
    """
    from zsd_replay.atomic import atomic_binary
    from zsd_replay.recording import camera_message_count, require_intact
    from zsd_replay.recording.recover import RECOVERED_PROBLEM
    from zsd_replay.replay import run_replay
    from zsd_replay.sources.inputs import open_input, with_bag_channels
    from zsd_replay.sources.ros.kind import is_ros_bag

    _keep_inputs([recording, config_path, vehicle_path, topic_map], [output, jsonl_path])
    _seekable_output(output, "-o")
    cfg, gate_config = _setup(config_path, profile, vehicle_path)
    bag = is_ros_bag(recording)
    with contextlib.ExitStack() as stack:
        # Going on past damage: check every chunk first, so a corrupt one is left out, not fatal.
        reader = stack.enter_context(
            open_input(
                recording, scan=allow_damaged, topic_map=topic_map, camera_topic=camera_topic
            )
        )
        # A bag's camera topic chose what its import holds, on our own camera topic.
        options = _window(reader, start, end, camera_topic=None if bag else camera_topic, rate=rate)
        if not allow_damaged:
            require_intact(reader.report, str(recording), "replay")
        _warn_if_recovered(reader, recording)  # the damage itself is said after the replay
        results = stack.enter_context(atomic_binary(output)) if output else None
        if bag and copy_inputs and results is not None:
            # The bag's own channels join the results once they are whole.
            results = stack.enter_context(
                with_bag_channels(
                    results, recording, topic_map=topic_map, camera_topic=camera_topic
                )
            )
        to_stdout = jsonl_path is not None and str(jsonl_path) == "-"
        lines: TextIO | None = None
        if to_stdout:
            lines = sys.stdout
        elif jsonl_path is not None:
            lines = stack.enter_context(_open_text(jsonl_path))
        progress = stack.enter_context(
            _frame_progress(
                camera_message_count(reader, options.camera_topic),
                "replaying",
                lines_on_stdout=to_stdout,
            )
        )
        report = run_replay(
            reader,
            cfg,
            options,
            results=results,
            jsonl=lines,
            copy_inputs=copy_inputs,
            on_frame=progress,
            gate_config=gate_config,
        )
        _frames_in_window(
            report.summary.frames, start, end, report.camera_topic
        )  # before the outputs are kept
    for problem in report.input_problems:
        if not problem.startswith(RECOVERED_PROBLEM):  # said before the replay
            click.echo(f"zsd-replay: warning: {recording}: {problem}", err=True)
    # With the JSON lines on stdout (--jsonl -) the report goes to stderr.
    if as_json:
        click.echo(
            json.dumps({"recording": str(recording), **report.to_json()}, indent=2), err=to_stdout
        )
    else:
        click.echo(format_replay(report, recording), err=to_stdout)


# --- synth and eval ---------------------------------------------------------------------


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError as err:
        raise click.BadParameter(
            f"{text!r}: expected WIDTHxHEIGHT, e.g. 704x576", param_hint="--size"
        ) from err
    if not (32 <= w <= 4096 and 32 <= h <= 4096):
        raise click.BadParameter(
            f"{text!r}: width and height must be 32..4096", param_hint="--size"
        )
    return w, h


def _mount_names() -> list[str]:
    from zsd_replay.synth.mounts import Mount

    return [m.value for m in Mount]


def _bad_value(err: ZsdError, option: str) -> click.BadParameter:
    """A value refused by the library as a bad option value: exit 2, pointing at --help."""
    text = str(err).removeprefix(f"{option} ").removeprefix(f"{option}: ")
    return click.BadParameter(text, param_hint=option)


def _scenarios() -> list[str]:
    from zsd_replay.synth import SCENARIOS

    return sorted(SCENARIOS)


def _confounders() -> list[str]:
    from zsd_replay.synth import Confounder

    return [c.value for c in Confounder]


_jpeg_quality_option = click.option(
    "--jpeg-quality",
    type=click.IntRange(1, 100),
    default=85,
    show_default=True,
    help="JPEG quality of the frames written (1-100).",
)
_size_option = click.option(
    "--size", default="704x576", show_default=True, help="WIDTHxHEIGHT, each 32-4096 px."
)


@main.command()
@click.argument("scenario", type=_LazyChoice(_scenarios))
@click.option(
    "-o",
    "--output",
    required=True,
    type=click.Path(path_type=Path, dir_okay=False),
    help="The recording to write (.mcap).",
)
@click.option(
    "--seed",
    type=click.IntRange(min=0),
    default=0,
    show_default=True,
    help="Every random choice (scene, shake, noise) comes from it: the same seed, the same clip.",
)
@click.option(
    "--seconds",
    type=click.FloatRange(min=0.2, max=3600),
    default=10.0,
    show_default=True,
    help="Length of the clip (0.2-3600).",
)
@_size_option
@click.option(
    "--fps",
    type=click.FloatRange(min=1, max=120),
    default=25.0,
    show_default=True,
    help="Frame rate (1-120).",
)
@click.option(
    "--confounder",
    "confounders",
    multiple=True,
    type=_LazyChoice(_confounders),
    help="Add a confounder (repeatable).",
)
@_jpeg_quality_option
@click.option(
    "--mount",
    default="blind_spot",
    show_default=True,
    type=_LazyChoice(_mount_names),
    help="Camera mount: blind_spot (down at the ground), side, forward (hood, visor), rear.",
)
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
    mount: str,
) -> None:
    """Simulate SCENARIO (camera over a road plane, truck-like CAN, labels) into a recording.

    The same seed gives the same recording, byte for byte. Confounders depth, traffic,
    cyclists and crowd put objects in the world at their own depth.
    """
    from zsd_replay.synth import ClipSpec
    from zsd_replay.synth.confounders import parse_confounders
    from zsd_replay.synth.mounts import parse_mount
    from zsd_replay.synth.record import write_synth_file

    spec = ClipSpec(
        scenario,
        seed,
        seconds,
        _size(size),
        fps,
        parse_confounders(confounders),
        mount=parse_mount(mount),
    )
    _seekable_output(output, "-o")
    report = write_synth_file(spec, output, jpeg_quality=jpeg_quality)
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
@_size_option
@click.option("--seeds", default="0,1", show_default=True, help="Comma-separated seeds.")
@_jpeg_quality_option
@click.option(
    "--faults",
    is_flag=True,
    help="Write the fault matrix instead: camera and bus faults, expected states in the labels.",
)
@click.option(
    "--mount",
    "mounts",
    multiple=True,
    help="Write the world set for this mount instead (repeatable; 'all' for every mount).",
)
@click.option(
    "--held-out",
    is_flag=True,
    help="Use the held-out seeds (seed N becomes 1,000,000 + N): look only after a rule change.",
)
@handle_errors
def synth_set(
    outdir: Path,
    seconds: float,
    size: str,
    seeds: str,
    jpeg_quality: int,
    faults: bool,
    mounts: tuple[str, ...],
    held_out: bool,
) -> None:
    """Write the whole benchmark set: every scenario, every confounder, some combinations.

    Per seed also idling and stop-and-go under the strongest cab shake (the image swings
    1-1.5 px; the default draws give 0.2-0.6 px). With --faults, the fault matrix: a
    frozen camera (whole clip, halfway), dropped and duplicated frames, a camera clock
    that jumps, a covered lens, CAN silence, a stuck speed, CCVS1 "not available", an
    AEBS1 demand held across a launch, OBD-II polled slowly. With --mount, the world set
    of each mount: every scenario among kerbs, poles, walls, parked vehicles and trees at
    their depth, with traffic, cyclists and groups of pedestrians passing.
    """
    from zsd_replay.synth import benchmark_set, fault_set
    from zsd_replay.synth.clip import select_seeds, world_set
    from zsd_replay.synth.record import write_benchmark_set

    try:
        seed_list = tuple(int(s) for s in seeds.split(",") if s.strip())
    except ValueError as err:
        raise click.BadParameter(f"{seeds!r}: expected integers like 0,1") from err
    if not seed_list:
        raise click.BadParameter(f"{seeds!r}: expected integers like 0,1", param_hint="--seeds")
    if len(set(seed_list)) != len(seed_list):
        # A seed twice wrote its clips twice over under the same names, and counted them.
        raise click.BadParameter(f"{seeds!r}: a seed is given twice", param_hint="--seeds")
    try:
        chosen = select_seeds(seed_list, held_out=held_out)
    except ConfigError as err:
        raise _bad_value(err, "--seeds") from err
    if mounts:
        if faults:
            raise click.UsageError("--faults and --mount are different sets: choose one")
        names = [m for name in mounts for m in name.split(",") if m.strip()]
        if not names:
            raise click.BadParameter(f"{mounts!r}: no mount named", param_hint="--mount")
        unknown = [n.strip() for n in names if n.strip() not in ("all", *_mount_names())]
        if unknown:
            raise click.BadParameter(
                f"{unknown[0]!r}: not a mount (known: all, {', '.join(_mount_names())})",
                param_hint="--mount",
            )
        everything = any(n.strip() == "all" for n in names)
        from zsd_replay.synth.mounts import Mount

        picked = tuple(Mount) if everything else tuple(n.strip() for n in names)
        specs = world_set(mounts=picked, seconds=seconds, size=_size(size), seeds=chosen)
    else:
        make = fault_set if faults else benchmark_set
        specs = make(seconds=seconds, size=_size(size), seeds=chosen)
    with _frame_progress(len(specs), "simulating") as progress:
        write_benchmark_set(specs, outdir, jpeg_quality=jpeg_quality, on_clip=progress)
    click.echo(f"{outdir}: {counted(len(specs), 'recording')}")


def _recording_paths(items: tuple[Path, ...]) -> list[Path]:
    """The recordings given and in the folders given, each once however often it is named.

    A file named twice (``a.mcap ./a.mcap``, or a folder and a file in it) was scored twice,
    its frames counted twice in every figure (audit).
    """
    paths: list[Path] = []
    seen: set[tuple[int, int]] = set()
    for item in items:
        if item.is_dir():
            found = sorted(item.glob("*.mcap"))
        elif item.exists():
            found = [item]
        else:
            raise ZsdError(f"{item}: no such file or directory")
        for path in found:
            st = path.stat()
            if (st.st_dev, st.st_ino) not in seen:
                seen.add((st.st_dev, st.st_ino))
                paths.append(path)
    if not paths:
        raise ZsdError("no .mcap recordings found in " + ", ".join(map(str, items)))
    return paths


@main.command(name="eval")
@click.argument("recordings", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option(
    "--profile",
    "profiles",
    multiple=True,
    type=_LazyChoice(_profiles),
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
@click.option(
    "--vehicle-for",
    "vehicle_for",
    multiple=True,
    metavar="MOUNT=FILE",
    help="Also score a 'vehicles' column: recordings of MOUNT run with this vehicle file "
    "(repeatable; other mounts run the default profile). Alone, the only column.",
)
@_topic_map_option
@click.option("--json", "as_json", is_flag=True, help="Print the scores as JSON.")
@handle_errors
def eval_command(
    recordings: tuple[Path, ...],
    profiles: tuple[str, ...],
    config_paths: tuple[Path, ...],
    report_dir: Path | None,
    vehicle_for: tuple[str, ...],
    topic_map: Path | None,
    as_json: bool,
) -> None:
    """Score profiles on labelled RECORDINGS (files or directories), side by side.

    Three- and two-class precision, recall and F1 laid out like the paper's tables 3 and 4,
    confusion matrices, the unknown rate, the unsafe rate (moving frames called static or
    vibration) by true speed band, and latency at the recordings' resolution (table 5).
    """
    from zsd_replay.config import PROFILES, load_config, load_profile
    from zsd_replay.evaluation import evaluate
    from zsd_replay.evaluation.per_mount import PerMount, parse_vehicle_for
    from zsd_replay.evaluation.report import format_tables, write_report
    from zsd_replay.vehicle_config import load_vehicle

    paths = _recording_paths(recordings)
    _creatable_folder(report_dir, "--report")
    alone = config_paths or vehicle_for
    configs: list[DetectorConfig | PerMount] = [
        load_profile(p) for p in (profiles or (() if alone else PROFILES))
    ]
    configs += [load_config(p) for p in config_paths]
    if vehicle_for:
        try:
            files = parse_vehicle_for(vehicle_for)
        except ConfigError as err:
            raise _bad_value(err, "--vehicle-for") from err
        vehicles = {m: load_vehicle(f) for m, f in files.items()}
        configs.append(
            PerMount(
                "vehicles",
                load_profile("default"),
                {m: v.detector for m, v in vehicles.items()},
                {m: v.gate for m, v in vehicles.items()},
            )
        )
    names = [c.name for c in configs]
    for name in names:
        if names.count(name) > 1:
            # One column per name: their frames were pooled into one column of wrong figures.
            raise ConfigError(
                f"{names.count(name)} configurations are named {name!r}: eval shows one column "
                "per name; give each --config file a `name` of its own"
            )
    total = len(paths) * len(configs)
    with _frame_progress(total, "evaluating") as progress:
        run = evaluate(
            paths, configs, on_progress=lambda name, path: progress(path), topic_map=topic_map
        )
    if len(run.unlabelled) == len(run.recordings):
        # Tables of zeros would read as a score; there is nothing to score.
        raise ZsdError(
            f"no labelled recording among the {len(paths)} given (labels are on "
            "/ground_truth/label: `synth`, or `import --labels`)"
        )
    if run.unlabelled:
        # The tables score the others only; the JSON and the report list these, the text
        # said nothing of them (audit).
        click.echo(
            f"zsd-replay: warning: {len(run.unlabelled)} of {len(run.recordings)} recordings "
            f"have no labels and are left out of the scores: {first_few(run.unlabelled)}",
            err=True,
        )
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
@click.option(
    "--camera-name",
    default="camera",
    show_default=True,
    help="The camera's name in the metadata (blind_spot, front...).",
)
@click.option("--can-interface", help="python-can interface (socketcan, pcan, virtual...).")
@click.option("--can-channel", help="CAN channel, e.g. can0 (needed with --can-interface).")
@click.option("--can-bitrate", type=click.IntRange(min=1), help="CAN bitrate in bit/s.")
@click.option("--dbc", type=click.Path(path_type=Path, dir_okay=False), help="Fleet DBC.")
@click.option(
    "--obd-poll-hz",
    type=click.FloatRange(0, 100),
    default=2.0,
    show_default=True,
    help="Poll OBD-II speed (PID 0x0D) this often; 0: never. 2 Hz keeps it fresh for the gate.",
)
@click.option(
    "-o",
    "--output",
    "output_dir",
    required=True,
    type=click.Path(path_type=Path, file_okay=False),
    help="The folder the MCAP segments go into (made if missing).",
)
@click.option(
    "--segment-seconds",
    type=click.FloatRange(min=0.1),
    default=60.0,
    show_default=True,
    help="Start a new segment after this long.",
)
@click.option("--segment-bytes", type=click.IntRange(min=0), default=0, help="0: no limit.")
@click.option(
    "--min-free-mb",
    type=_FiniteRange(min=0.0, max=1e9),
    help="Disk floor: oldest non-event segments go below it (default: 300 MiB or 5 % of the "
    "disk, whichever is less; 0: off).",
)
@click.option(
    "--snapshot-before",
    type=click.FloatRange(min=0),
    default=0.0,
    help="Seconds before a trigger that its snapshot keeps.",
)
@click.option(
    "--snapshot-after",
    type=click.FloatRange(min=0),
    default=0.0,
    help="Seconds after a trigger that its snapshot keeps.",
)
@click.option(
    "--snapshot-max",
    type=_FiniteRange(0.1, 3600.0),
    default=60.0,
    show_default=True,
    help="The longest one event grows while triggers keep coming (a brake demand held on); "
    "then it ends, and that demand starts no new one until it clears.",
)
@click.option("--trigger-can-id", help="A CAN id (0x.. or decimal) that triggers a snapshot.")
@click.option("--detect", is_flag=True, help="Run the detector live (/detector/live_result).")
@_config_option
@_profile_option
@_vehicle_option
@click.option(
    "--vehicle-id",
    help="The vehicle's id in the metadata [default: the vehicle file's name, or 'vehicle'].",
)
@click.option("--duration", type=click.FloatRange(min=0, min_open=True), help="Stop after S s.")
@click.option(
    "--jpeg-quality",
    type=click.IntRange(1, 100),
    default=85,
    show_default=True,
    help="JPEG quality of frames the camera gives decoded (1-100; MJPEG is kept as sent).",
)
@click.option(
    "--camera-wait",
    type=click.FloatRange(min=0),
    default=0.0,
    show_default=True,
    help="A camera not there at start (one that boots after the recorder): keep trying this "
    "many seconds, recording CAN meanwhile, then stop with an error; 0: stop at once; inf: "
    "forever. A camera lost later is always retried.",
)
@click.option(
    "--can-wait",
    type=click.FloatRange(min=0),
    default=0.0,
    show_default=True,
    help="A CAN interface not there at start (an adapter not yet up): keep trying this many "
    "seconds, recording the camera meanwhile, then stop with an error; 0: stop at once; inf: "
    "forever. A bus that fails later is opened again.",
)
@click.option(
    "--simulate-ecu-kmh",
    type=_FiniteRange(0.0, 400.0),
    hidden=True,
    help="Test aid: ECU sim (virtual).",
)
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
    min_free_mb: float | None,
    snapshot_before: float,
    snapshot_after: float,
    snapshot_max: float,
    trigger_can_id: str | None,
    detect: bool,
    config_path: Path | None,
    profile: str,
    vehicle_path: Path | None,
    vehicle_id: str | None,
    duration: float | None,
    jpeg_quality: int,
    camera_wait: float,
    can_wait: float,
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
    from zsd_replay.recorder import RecordOptions, run_recorder

    chosen = _vehicle_file(config_path, vehicle_path)
    config = chosen.detector if chosen is not None else _detector_config(config_path, profile)
    if vehicle_id is None:
        vehicle_id = chosen.name if chosen is not None else "vehicle"
    options = RecordOptions(
        camera_source=camera_source,
        output_dir=output_dir,
        config=config,
        camera_name=camera_name,
        can_interface=can_interface,
        can_channel=can_channel,
        can_bitrate=can_bitrate,
        dbc=dbc,
        obd_poll_hz=obd_poll_hz,
        segment_seconds=segment_seconds,
        segment_bytes=segment_bytes,
        min_free_mb=min_free_mb,
        snapshot_before_s=snapshot_before,
        snapshot_after_s=snapshot_after,
        snapshot_max_s=snapshot_max,
        trigger_can_id=_can_id(trigger_can_id),
        detect=detect,
        vehicle_id=vehicle_id,
        duration_s=duration,
        jpeg_quality=jpeg_quality,
        camera_wait_s=camera_wait,
        can_wait_s=can_wait,
        simulate_ecu_kmh=simulate_ecu_kmh,
    )
    result = run_recorder(options)
    for seg in result.recovered:
        if seg.outcome is None:  # no room for its copy: it is as it was
            why = seg.problems[0] if seg.problems else "its copy could not be written"
            click.echo(
                f"zsd-replay: warning: {seg.open_path}: crash-left segment not recovered "
                f"({why}): kept as it was, for the next start",
                err=True,
            )
    if as_json:
        payload = {
            "segments": [str(p) for p in result.segments],
            "recovered": [str(r.path) for r in result.recovered if r.outcome is not None],
            "not_recovered": [str(r.path) for r in result.recovered if r.outcome is None],
            "deleted": [str(p) for p in result.deleted],
            "stats": jsonable(result.stats),
        }
        click.echo(json.dumps(payload, indent=2))
    else:
        click.echo(format_record(result, output_dir))


@main.command(name="import")
@click.argument("video", metavar="VIDEO|BAG", type=click.Path(path_type=Path))
@click.option(
    "--can",
    "can_log",
    type=click.Path(path_type=Path, dir_okay=False),
    help="A CAN log (ASC, BLF, candump .log, TRC, CSV, MF4), read by its suffix.",
)
@click.option(
    "--labels",
    type=click.Path(path_type=Path, dir_okay=False),
    help="Ground truth: a CSV of frame,state[,speed_kmh] (state: static, vibration, moving, "
    "unknown). A frame without speed_kmh has no known speed: eval counts it, moving, with "
    "the frames at speed.",
)
@click.option(
    "--can-offset",
    type=_FiniteRange(-86_400.0, 86_400.0),
    default=0.0,
    show_default=True,
    help="Seconds added to the --can log's times (a day either way at most).",
)
@click.option("--dbc", type=click.Path(path_type=Path, dir_okay=False), help="Fleet DBC.")
@click.option(
    "--topic-map",
    type=click.Path(path_type=Path, dir_okay=False),
    help="A bag's topics: camera, CAN, speed field (TOML).",
)
@click.option("--camera-topic", help="A bag's camera topic (else the topic map's, else by type).")
@click.option(
    "--vehicle-id", default="imported", show_default=True, help="The vehicle's id in the metadata."
)
@click.option(
    "-o",
    "--output",
    required=True,
    type=click.Path(path_type=Path, dir_okay=False),
    help="The recording to write (.mcap).",
)
@click.option("--strict", is_flag=True, help="Fail on a malformed CAN log line (default: skip).")
@handle_errors
def import_command(
    video: Path,
    can_log: Path | None,
    labels: Path | None,
    can_offset: float,
    dbc: Path | None,
    topic_map: Path | None,
    camera_topic: str | None,
    vehicle_id: str,
    output: Path,
    strict: bool,
) -> None:
    """Turn VIDEO, a CAN log (ASC, BLF, .log, TRC, CSV, MF4) and labels into one recording.

    Frame times come from the video's frame rate, CAN times from the log's timestamps
    relative to its earliest frame, shifted by --can-offset seconds. A ROS bag (ROS 1 .bag,
    rosbag2 .mcap, .db3 or folder) is imported with its own times, its camera, its
    can_msgs/msg/Frame topics and the --topic-map's speed field.
    """
    from zsd_replay.sources.import_file import import_file
    from zsd_replay.sources.video import declared_frame_count

    ctx = click.get_current_context()
    if can_log is None and ctx.get_parameter_source("can_offset") != ParameterSource.DEFAULT:
        # It shifts the times of a CAN log: with none, what it was meant for is not done.
        raise click.UsageError(
            "--can-offset shifts the --can log's times, and no --can is given", ctx
        )
    _keep_inputs([video, *_bag_files(video), can_log, labels, dbc, topic_map], [output])
    _seekable_output(output, "-o")
    total = declared_frame_count(str(video)) if video.is_file() else None
    with _frame_progress(total, "importing") as progress:
        report = import_file(
            video,
            output,
            can_log=can_log,
            labels=labels,
            dbc=dbc,
            can_offset_s=can_offset,
            topic_map=topic_map,
            camera_topic=camera_topic,
            vehicle_id=vehicle_id,
            strict=strict,
            on_frame=progress,
        )
    if report.can_skipped is not None and (
        report.can_skipped.count or report.can_skipped.rest_unreadable
    ):
        click.echo(f"zsd-replay: warning: {can_log}: {report.can_skipped.summary()}", err=True)
    if report.video_cut_short:
        click.echo(f"zsd-replay: warning: {video}: {report.video_cut_short}", err=True)
    if report.can_origin:
        click.echo(f"zsd-replay: warning: {can_log}: {report.can_origin}", err=True)
    if can_log is not None and report.can_frames == 0:
        click.echo(
            f"zsd-replay: warning: {can_log}: not one CAN frame could be read, so the "
            "recording has no CAN (an ASC, BLF, candump .log, TRC, CSV or MF4 log is read "
            "by its suffix)",
            err=True,
        )
    click.echo(
        f"{output}: {report.frames} frames ({report.width}x{report.height} at "
        f"{report.fps:g} fps), {report.can_frames} CAN frames, {report.vehicle_messages} "
        f"vehicle messages, {report.labels} labels"
    )


@main.command(name="bench-recorder")
@click.option(
    "--seconds",
    type=_FiniteRange(1, 3600),
    default=60.0,
    show_default=True,
    help="How long to record generated frames and CAN (1-3600).",
)
@click.option(
    "--fps",
    type=_FiniteRange(1, 120),
    default=30.0,
    show_default=True,
    help="Camera frame rate (1-120).",
)
@click.option(
    "--width", type=click.IntRange(16, 4096), default=1280, show_default=True, help="Frame width."
)
@click.option(
    "--height", type=click.IntRange(16, 4096), default=720, show_default=True, help="Frame height."
)
@click.option(
    "--can-rate",
    type=_FiniteRange(0, 20_000),
    default=2000.0,
    show_default=True,
    help="CAN frames a second on the simulated bus (a loaded 500 kbit/s bus: 2000-4000).",
)
@click.option(
    "--detect", is_flag=True, help="Run the detector live (default profile), as record --detect."
)
@click.option("--json", "as_json", is_flag=True, help="Print the figures as JSON.")
@handle_errors
def bench_recorder(
    seconds: float,
    fps: float,
    width: int,
    height: int,
    can_rate: float,
    detect: bool,
    as_json: bool,
) -> None:
    """Run the recorder on generated frames and a simulated ECU; report drops, CPU, bytes."""
    from zsd_replay.bench.recorder import run_recorder_bench
    from zsd_replay.config import load_profile
    from zsd_replay.detector import ZeroSpeedDetector

    detector = ZeroSpeedDetector(load_profile("default")) if detect else None
    r = run_recorder_bench(
        seconds=seconds,
        width=width,
        height=height,
        fps=fps,
        can_rate_hz=can_rate,
        detector=detector,
    )
    if as_json:
        click.echo(json.dumps({**jsonable(r), "cpu_cores": r.cpu_cores}, indent=2))
    else:
        click.echo(format_recorder_bench(r))


# ---------------------------------------------------------------------------------------------
# Regression checks and fleet batch: `check`, `batch`, `bench-replay` (zsd_replay.replay).
# ---------------------------------------------------------------------------------------------


@main.command()
@click.argument("recordings", nargs=-1, type=click.Path(path_type=Path))
@click.option(
    "--profile",
    "profiles",
    type=_LazyChoice(_profiles),
    multiple=True,
    help="Check with this profile (repeatable; default: each with an expected file).",
)
@_config_option
@click.option(
    "--update",
    is_flag=True,
    help="Write the actual outputs as the new expected ones (after the report; exit 0).",
)
@_topic_map_option
@click.option(
    "--junit",
    "junit_path",
    type=click.Path(path_type=Path, dir_okay=False),
    help="Also write a JUnit XML file: one test case per recording and profile.",
)
@click.option(
    "--report",
    "report_dir",
    type=click.Path(path_type=Path, file_okay=False),
    help="Also write an HTML report of the changed recordings (before and after) here.",
)
@click.option("--json", "as_json", is_flag=True, help="Print the reports as JSON.")
@handle_errors
def check(
    recordings: tuple[Path, ...],
    profiles: tuple[str, ...],
    config_path: Path | None,
    update: bool,
    topic_map: Path | None,
    junit_path: Path | None,
    report_dir: Path | None,
    as_json: bool,
) -> None:
    """Replay regression RECORDINGS and compare with their expected outputs.

    RECORDINGS are .mcap files or directories of them (default: recordings/). The expected
    output of NAME.mcap with profile P is NAME.P.expected.tsv beside it; each recording is
    checked with every profile that has one (--update with none yet: paper and default).
    A --config file is checked against the expected output named after its `name`.
    With --junit or --report a recording that cannot be read is an error of its own and
    the others are still checked. Exit 0 when everything matches, 1 on any difference,
    missing expected output or unreadable recording.
    """
    from zsd_replay.config import load_config
    from zsd_replay.replay.batch import collect_recordings
    from zsd_replay.replay.check import check_recordings
    from zsd_replay.replay.regression import expected_path, expected_profiles

    if junit_path is not None and not junit_path.absolute().parent.is_dir():
        # Said before the check runs, not after minutes of replaying.
        parent = junit_path.absolute().parent
        why = "is not a folder" if parent.exists() else "no such folder"
        raise ZsdError(f"{junit_path}: cannot write: {why} '{junit_path.parent}'")
    _creatable_folder(report_dir, "--report")
    paths = collect_recordings(recordings or (Path("recordings"),))
    # The recordings and every expected output beside them are inputs (--update rewrites
    # the expected outputs itself, never through --junit or --report).
    have = {p: expected_profiles(p) for p in paths}
    expected = [expected_path(p, name) for p in paths for name in have[p]]
    _keep_inputs([*paths, *expected, config_path, topic_map], [junit_path, report_dir])
    if not profiles and config_path is None and not update:
        _warn_unchecked_profiles(have)
    report = check_recordings(
        paths,
        profiles=profiles,
        config=load_config(config_path) if config_path is not None else None,
        update=update,
        on_entry=None if as_json else lambda entry: click.echo(format_check(entry)),
        progress=_frame_progress,
        topic_map=topic_map,
        keep_going=junit_path is not None or report_dir is not None,
    )
    if junit_path is not None:
        from zsd_replay.report.junit import write_junit

        write_junit(report, junit_path)
    if report_dir is not None:
        from zsd_replay.report.check import write_check_report

        write_check_report(report, report_dir)
    if as_json:
        click.echo(json.dumps(report.to_json(), indent=2))
    sys.exit(report.exit_code)


def _warn_unchecked_profiles(expected: Mapping[Path, Sequence[str]]) -> None:
    """Say which shipped profile a recording with expected outputs is not checked with.

    ``expected``: each recording's profiles with an expected output beside it, the ones it
    is checked with; one deleted by mistake would silently drop that profile from the check.
    """
    from zsd_replay.config import PROFILES
    from zsd_replay.replay.regression import expected_path

    for path, profiles in expected.items():
        have = set(profiles)
        if not have & set(PROFILES):
            continue  # no expected output at all: check reports it missing
        for name in PROFILES:
            if name not in have:
                click.echo(
                    f"zsd-replay: warning: {path}: not checked with profile {name!r}: no "
                    f"{expected_path(path, name).name} (check --update --profile {name} "
                    "writes it)",
                    err=True,
                )


@contextlib.contextmanager
def _batch_progress(total: int) -> Iterator[Callable[[BatchRow], None]]:
    """Recordings done / total with frames per second on a terminal; nothing elsewhere."""
    from zsd_replay.replay.batch import BatchProgress

    if not _progress_enabled():
        yield lambda _row: None
        return
    tally = BatchProgress(total)

    def rate(_row: BatchRow | None) -> str:
        return f"{tally.frames_per_second:.1f} frames/s"

    with click.progressbar(
        length=total, label="replaying", file=sys.stderr, show_pos=True, item_show_func=rate
    ) as bar:

        def done(row: BatchRow) -> None:
            tally.add(row)
            bar.update(1, row)

        yield done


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
@_vehicle_option
@click.option(
    "--format",
    "table_format",
    type=click.Choice(["csv", "parquet"]),
    default="csv",
    show_default=True,
    help="Also write batch.parquet (needs pyarrow); batch.csv is always written.",
)
@click.option(
    "--report",
    "report_dir",
    type=click.Path(path_type=Path, file_okay=False),
    help="Also write the fleet's HTML triage report here (from the results, no replay).",
)
@click.option(
    "--cuts", is_flag=True, help="With --report: an .rrd of each event beside the report."
)
@click.option(
    "--overlays", is_flag=True, help="Also write the overlays into each NAME.results.mcap."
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
    vehicle_path: Path | None,
    table_format: str,
    report_dir: Path | None,
    cuts: bool,
    overlays: bool,
    as_json: bool,
) -> None:
    """Replay many RECORDINGS (.mcap files or directories) in parallel into OUTDIR.

    A local process pool by default, Ray with --ray. Each recording gives the same results
    and digest as `replay`; one that fails is reported and the others go on. Exit 0 when
    every recording was replayed whole, 3 when some (or all) failed or were damaged (the
    readable part replayed, said in the table), 1 when the outputs cannot be written (a
    full disk: the batch stops there, keeping what was done).
    """
    from zsd_replay.replay.batch import collect_recordings, run_batch

    if cuts and report_dir is None:
        raise ConfigError("--cuts: needs --report DIR (the cuts are written beside it)")
    _creatable_folder(report_dir, "--report")
    paths = collect_recordings(recordings)
    cfg, gate_config = _setup(config_path, profile, vehicle_path)
    report = run_batch(
        paths,
        outdir,
        config=cfg,
        gate_config=gate_config,
        workers=workers,
        ray_address=ray_address,
        table_format=table_format,
        progress=_batch_progress,
        overlays=overlays,
    )
    if as_json:
        click.echo(json.dumps(report.to_json(), indent=2))
    else:
        click.echo(format_batch(report))
    if report_dir is not None:
        from zsd_replay.report.fleet import write_fleet_report

        fleet = write_fleet_report(
            outdir,
            report_dir,
            cuts=cuts,
            config=cfg,
            gate_config=gate_config,
            setup=_setup_args(config_path, vehicle_path),
            on_cut=_cut_progress,
        )
        _warn_fleet(fleet, outdir)
        click.echo(f"report: {fleet.index}", err=as_json)
        if fleet.cut_errors:
            sys.exit(3)
    sys.exit(3 if report.failed or report.damaged else 0)


def _cut_progress(name: str) -> None:
    """Each recording whose events are being cut, on a terminal (each cut is a replay)."""
    if _progress_enabled():
        click.echo(f"cutting the events of {name}...", err=True)


def _warn_fleet(fleet: Any, batch_dir: Path) -> None:
    """Say on stderr the cuts that failed and the triage files the report left out."""
    for problem in fleet.cut_errors:
        click.echo(f"zsd-replay: cut failed: {problem}", err=True)
    if fleet.unlisted:
        names = first_few([p.name for p in fleet.unlisted])
        click.echo(
            f"zsd-replay: warning: {batch_dir}: {len(fleet.unlisted)} triage files that "
            f"batch.csv does not name are left out of the report (from an earlier batch into "
            f"the folder, or rows edited out of the table): {names}",
            err=True,
        )


@main.command(name="report")
@click.argument("batch_dir", type=click.Path(path_type=Path, file_okay=False))
@click.option(
    "-o",
    "--outdir",
    required=True,
    type=click.Path(path_type=Path, file_okay=False),
    help="Where index.html, rec/, thumbs/ (and cuts/) go.",
)
@click.option("--cuts", is_flag=True, help="Also write an .rrd of each event (replays its window).")
@_config_option
@_vehicle_option
@handle_errors
def report_command(
    batch_dir: Path,
    outdir: Path,
    cuts: bool,
    config_path: Path | None,
    vehicle_path: Path | None,
) -> None:
    """The fleet's HTML triage report of a batch already run into BATCH_DIR (no replay).

    Reads BATCH_DIR/batch.csv and each NAME.triage.json; --cuts replays each event's window
    with the profile the batch ran with (its name in the triage), or with --config FILE or
    --vehicle FILE (give the batch's). The view commands shown carry the same option.
    Exit 0, or 3 when a cut asked for could not be made (the report is written).
    """
    from zsd_replay.report.fleet import write_fleet_report

    cfg = gate_config = None
    if config_path is not None or vehicle_path is not None:
        cfg, gate_config = _setup(config_path, "default", vehicle_path)
    fleet = write_fleet_report(
        batch_dir,
        outdir,
        cuts=cuts,
        config=cfg,
        gate_config=gate_config,
        setup=_setup_args(config_path, vehicle_path),
        on_cut=_cut_progress,
    )
    _warn_fleet(fleet, batch_dir)
    click.echo(
        f"{counted(len(fleet.rows), 'recording')} ({fleet.damaged} damaged), "
        f"{counted(len(fleet.cuts), 'cut')}: "
        f"{fleet.index}"
    )
    if fleet.cut_errors:
        sys.exit(3)  # the report is there, some of the cuts asked for are not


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
    from zsd_replay.bench.replay import format_replay_bench, run_replay_bench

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


def _window(
    reader: RecordingReader,
    start: str | None,
    end: str | None,
    *,
    camera_topic: str | None = None,
    rate: float | None = None,
) -> ReplayOptions:
    """The replay options of --start/--end (times in the recording's terms) and the rest."""
    from zsd_replay.replay import ReplayOptions
    from zsd_replay.timespec import parse_time

    summary = reader.summary()
    first = summary.start_time or 0
    lo = parse_time(start, first) if start else None
    hi = parse_time(end, first) if end else None
    if lo is not None and hi is not None and hi <= lo:
        raise ZsdError(f"--end {end} is not after --start {start}: no frame lies between")
    last = summary.end_time
    if last is not None and lo is not None and lo > last:
        raise ZsdError(
            f"--start {start}: after the recording's end ({(last - first) / 1e9:.3f} s in):"
            " no frame lies after it"
        )
    if hi is not None and hi <= first:
        raise ZsdError(f"--end {end}: at or before the recording's start: no frame lies before it")
    return ReplayOptions(camera_topic=camera_topic, start=lo, end=hi, rate=rate)


def _frames_in_window(frames: int, start: str | None, end: str | None, camera: str | None) -> None:
    """Refuse a --start/--end window in which no frame lay, as ``_window`` refuses one.

    Raised inside the outputs' block, so that an earlier file under their names stays (a
    window after the last frame but before the CAN's end wrote empty outputs, exit 0). A
    recording with no camera (``camera`` None) has no frame in any window: its CAN is kept.
    """
    if frames == 0 and (start or end) and camera is not None:
        span = (
            f"--start {start} --end {end}"
            if start and end
            else f"--{'start' if start else 'end'} {start or end}"
        )
        raise ZsdError(f"{span}: no camera frame lies in the window")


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
@_vehicle_option
@_start_option
@_end_option
@_replay_option
@_topic_map_option
@click.option(
    "--cuts",
    "cuts_dir",
    type=click.Path(path_type=Path, file_okay=False),
    help="Write one .rrd per event here (3 s either side), as view --start/--end --save would.",
)
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@handle_errors
def events(
    recording: Path,
    config_path: Path | None,
    profile: str,
    vehicle_path: Path | None,
    start: str | None,
    end: str | None,
    force_replay: bool | None,
    topic_map: Path | None,
    cuts_dir: Path | None,
    as_json: bool,
) -> None:
    """List the moments worth a look in RECORDING, sorted by time, with their evidence.

    Where CAN and the camera disagree about moving, where a brake request met a standing
    truck, where the gate held one back, where the camera could not tell. RECORDING is a
    recording (replayed now) or a results file written by 'replay --copy-inputs' (read
    back without replaying).
    """
    from zsd_replay.recording import camera_message_count
    from zsd_replay.replay.review import clock_time, event_record, review_recording
    from zsd_replay.sources.inputs import open_input

    cfg, gate_config = _setup(config_path, profile, vehicle_path)
    with open_input(recording, verify=True, topic_map=topic_map) as reader:
        _warn_if_damaged(reader, recording)
        options = _window(reader, start, end)
        with _frame_progress(camera_message_count(reader), "replaying") as progress:
            review = review_recording(
                reader,
                cfg,
                options,
                use_results=_use_results(force_replay),
                overlay=False,
                on_frame=progress,
                gate_config=gate_config,
            )
        _frames_in_window(review.frames, start, end, review.camera_topic)
        cut_paths: list[Path] = []
        if cuts_dir is not None:
            from zsd_replay.report.cuts import write_event_cuts

            made = write_event_cuts(
                reader,
                review.config,
                review.events,
                cuts_dir,
                stem=recording.stem,
                gate_config=gate_config,
            )
            cut_paths = [c.path for c in made]
    if as_json:
        origin = review.recording_start
        payload: dict[str, Any] = {
            "recording": str(recording),
            "source": review.source.value,
            "profile": review.config.name,
            "recording_start": origin,
            "recording_start_utc": clock_time(origin),
            "frames": review.frames,
            "events": [event_record(e, origin) for e in review.events],
        }
        if cuts_dir is not None:
            payload["cuts"] = [str(p) for p in cut_paths]
        click.echo(json.dumps(payload, indent=2))
    else:
        click.echo(format_events(review, recording))
        for path in cut_paths:
            click.echo(f"rerun: {path}")


@main.command()
@click.argument("recording", type=click.Path(path_type=Path, dir_okay=False))
@click.option(
    "-o",
    "--output",
    "output",
    type=click.Path(path_type=Path, dir_okay=False),
    help="The vehicle file to write [default: the --vehicle file, updated in place].",
)
@click.option(
    "--min-pairs",
    type=click.IntRange(min=1),
    default=100,
    show_default=True,
    help="Fewest frame pairs with the scene moving to learn from (100: 4 s at 25 fps).",
)
@_profile_option
@_vehicle_option
@_topic_map_option
@click.option(
    "--mask-only",
    is_flag=True,
    help="Learn the mask alone (a drive without CAN speed), not the motion sensitivity.",
)
@click.option("--json", "as_json", is_flag=True, help="Print what was learned as JSON.")
@handle_errors
def calibrate(
    recording: Path,
    output: Path | None,
    min_pairs: int,
    profile: str,
    vehicle_path: Path | None,
    topic_map: Path | None,
    mask_only: bool,
    as_json: bool,
) -> None:
    """Learn the vehicle's mask and motion sensitivity from a drive in RECORDING.

    The mask: the image regions that stay still while the scene moves (CAN speed at or
    above 5 km/h, or the detector's moving frames without one): hood, cab, mirror arms,
    visor, burned-in text; it goes into every ROI profile of the file's detector. The
    sensitivity (needs CAN speed at 3-8 km/h): the camera's px per km/h, which sets the
    mean threshold to 0.22 km/h (under the 0.3 km/h the gate must never miss, by the
    profile's own margin), or says the camera cannot resolve standing. The file's other
    keys and comments stay as they were. Calibrate on a drive of minutes.
    """
    from zsd_replay.atomic import write_text
    from zsd_replay.recording import camera_message_count
    from zsd_replay.recording.recover import require_whole_drive
    from zsd_replay.replay.calibrate import calibrate_recording, vehicle_text_with_mask
    from zsd_replay.replay.sensitivity import calibrate_sensitivity
    from zsd_replay.sources.inputs import open_input

    target = output if output is not None else vehicle_path
    if target is None:
        raise ConfigError("calibrate: give -o VEHICLE.toml or --vehicle FILE (updated in place)")
    # The vehicle file may be its own output (updated in place); the recording may not.
    _keep_inputs([recording, topic_map], [target])
    cfg, _ = _setup(None, profile, vehicle_path)
    with open_input(recording, topic_map=topic_map) as reader:
        # What is learned goes into the vehicle's file: never from a part of a drive.
        require_whole_drive(reader, str(recording))
        with _frame_progress(camera_message_count(reader), "learning the mask") as progress:
            found = calibrate_recording(reader, cfg, min_pairs=min_pairs, on_frame=progress)
    text, profiles = vehicle_text_with_mask(
        target, found, base=vehicle_path, name=recording.stem, profile=profile
    )
    sens = None
    if not mask_only:
        with (
            open_input(recording, topic_map=topic_map) as reader,
            _frame_progress(camera_message_count(reader), "learning the sensitivity") as progress,
        ):
            text, sens = calibrate_sensitivity(reader, text, target, on_frame=progress)
    write_text(target, text)
    if as_json:
        payload = {**found.to_dict(), "profiles": profiles, "output": str(target)}
        click.echo(json.dumps({**payload, "sensitivity": sens.to_dict() if sens else None}))
        return
    click.echo(
        f"{target}: {len(found.rects)} mask rectangles ({found.cells} of "
        f"{found.grid[0] * found.grid[1]} cells) in ROI profiles {', '.join(profiles)}, "
        f"from {found.pairs} moving frame pairs ({found.basis})"
    )
    if sens is None:
        click.echo("sensitivity: not learned (--mask-only); the profile's mean threshold stays")
    elif not sens.standing_resolvable:
        why = (
            f"{sens.to_dict()['threshold_kmh']:g} km/h is {sens.learned_px:.3f} px, under the "
            f"{sens.to_dict()['resolve_px']:g} px the tracker resolves"
            if not sens.resolvable
            else "the vehicle file already said so, and a calibration never undoes it"
        )
        click.echo(
            f"sensitivity: {sens.px_per_kmh:.3f} px per km/h (the {sens.quantile:.0%} quantile "
            f"of {sens.frames} frames): {why}: standing is unknown on this camera "
            "(standing_resolvable = false), no brake is suppressed"
        )
    else:
        kept = (
            f"; the file's lower {sens.kept_px:g} px kept (a calibration never raises it)"
            if sens.keeps_file_threshold
            else ""
        )
        click.echo(
            f"sensitivity: {sens.px_per_kmh:.3f} px per km/h (the {sens.quantile:.0%} quantile "
            f"of {sens.frames} frames, median {sens.median_px_per_kmh:.3f}): mean threshold "
            f"{sens.threshold_px:.3f} px (profile {sens.profile_px:g}){kept}"
        )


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
@_vehicle_option
@_start_option
@_end_option
@_replay_option
@_topic_map_option
@handle_errors
def view(
    recording: Path,
    save_path: Path | None,
    web: bool,
    web_port: int,
    grpc_port: int,
    config_path: Path | None,
    profile: str,
    vehicle_path: Path | None,
    start: str | None,
    end: str | None,
    force_replay: bool | None,
    topic_map: Path | None,
) -> None:
    """Open RECORDING in rerun: frames, keypoints, statistics, CAN, brakes, events.

    Replays it (or reads back the results of 'replay --copy-inputs') and spawns a rerun
    viewer; --save writes an .rrd instead; --web serves the web viewer on 127.0.0.1. The
    events are listed here too, with their times, to jump to.
    """
    # rerun takes a second to import: only this command pays for it.
    import tempfile

    from zsd_replay.atomic import atomic_path
    from zsd_replay.recording import camera_message_count
    from zsd_replay.sources.inputs import open_input
    from zsd_replay.viewer import ViewMode, require_free_ports, serve_web, view_recording

    _keep_inputs([recording, config_path, vehicle_path, topic_map], [save_path])
    if web:
        if web_port == grpc_port:
            raise ConfigError(f"--web-port and --grpc-port are both {web_port}: give two ports")
        require_free_ports(web_port, grpc_port)  # said before the replay, not after it
    cfg, gate_config = _setup(config_path, profile, vehicle_path)
    with contextlib.ExitStack() as stack:
        if web and save_path is None:
            tmp = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="zsd-view-")))
            save_path = tmp / f"{recording.stem}.rrd"
        # A saved .rrd is written under a temporary name and renamed when whole.
        with (
            open_input(recording, verify=True, topic_map=topic_map) as reader,
            atomic_path(save_path)
            if save_path is not None and not web
            else contextlib.nullcontext(None) as rrd_tmp,
            _frame_progress(camera_message_count(reader), "viewing") as progress,
        ):
            _warn_if_damaged(reader, recording)
            review = view_recording(
                reader,
                cfg,
                _window(reader, start, end),
                mode=ViewMode.SAVE if save_path is not None else ViewMode.SPAWN,
                rrd_path=rrd_tmp or save_path,
                use_results=_use_results(force_replay),
                on_frame=progress,
                gate_config=gate_config,
            )
            _frames_in_window(
                review.frames, start, end, review.camera_topic
            )  # before the .rrd is kept
        click.echo(format_events(review, recording))
        if save_path is not None and not web:
            click.echo(f"rerun: {save_path}")
        if web:
            assert save_path is not None
            code = serve_web(
                save_path,
                web_port=web_port,
                grpc_port=grpc_port,
                on_ready=lambda url: click.echo(f"web viewer: {url} (Ctrl-C to stop)"),
            )
            if code != 0:
                raise ZsdError(f"the web viewer stopped with exit status {code}")
