"""The ``zsd-replay`` command line: each command parses its arguments and calls the library."""

from __future__ import annotations

import sys
from collections.abc import Callable
from functools import wraps
from pathlib import Path
from typing import Any, TypeVar

import click

from zsd_replay import __version__
from zsd_replay.errors import ZsdError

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
