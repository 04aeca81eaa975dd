"""The ``zsd-replay`` command line: each command parses its arguments and calls the library."""

from __future__ import annotations

import os

# OpenCV and its FFmpeg backend print warnings of their own on a bad file; the CLI reports
# errors in one line of its own, so they are silenced before cv2 is first imported.
os.environ.setdefault("OPENCV_LOG_LEVEL", "SILENT")
os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")

import json
import sys
from collections.abc import Callable
from functools import wraps
from pathlib import Path
from typing import Any, TextIO, TypeVar

import click

from zsd_replay import __version__
from zsd_replay.bench import run_bench
from zsd_replay.config import PROFILES, DetectorConfig, load_config, load_profile
from zsd_replay.detect import detect_video
from zsd_replay.detector import ZeroSpeedDetector
from zsd_replay.errors import ZsdError
from zsd_replay.formatting import format_bench, format_summary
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
