"""The regression check: replay each recording with each profile and compare with its expected file.

``check_recordings`` finds the recordings, picks the profiles each is checked with, replays,
compares with ``NAME.PROFILE.expected.tsv`` (``replay.regression``) and, with ``update``,
writes the actual outputs as the new expected ones through ``update_expected``. It returns a
``CheckReport`` whose ``exit_code`` is the command's; nothing here prints.
"""

from __future__ import annotations

import contextlib
import enum
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from zsd_replay.atomic import write_text
from zsd_replay.config import PROFILES, DetectorConfig, load_profile
from zsd_replay.errors import RecordingError, ZsdError
from zsd_replay.recording.open import camera_message_count
from zsd_replay.recording.recover import require_intact
from zsd_replay.replay.engine import FrameStep
from zsd_replay.replay.regression import (
    ExpectedOutput,
    RegressionDiff,
    compare,
    expected_path,
    expected_profiles,
    format_expected,
    parse_expected,
)
from zsd_replay.replay.session import run_replay
from zsd_replay.sources.inputs import open_input

__all__ = [
    "CheckEntry",
    "CheckReport",
    "CheckStatus",
    "FrameProgress",
    "check_configs",
    "check_recordings",
    "read_expected",
    "update_expected",
]


FrameProgress = Callable[
    [int | None, str], contextlib.AbstractContextManager[Callable[[FrameStep], None]]
]
"""Given a replay's frame count (``None``: unknown) and label, a context whose value is
called once per replayed frame."""


@contextlib.contextmanager
def _no_progress(_total: int | None, _label: str) -> Iterator[Callable[[FrameStep], None]]:
    yield lambda _step: None


class CheckStatus(str, enum.Enum):
    """How one recording compared with one profile's expected output."""

    OK = "ok"
    DIFFERS = "differs"
    MISSING = "missing"
    """No expected output (none for the profile, or no profile to check with at all)."""
    ERROR = "error"
    """The recording (or its expected file) could not be read: damaged, unreadable."""


@dataclass(frozen=True, slots=True)
class CheckEntry:
    """One recording checked with one profile (``profile`` ``None``: no profile to check with)."""

    recording: Path
    status: CheckStatus
    failed: bool
    """Whether this entry fails the check (a missing expected file does not with ``update``)."""
    profile: str | None = None
    expected_file: Path | None = None
    diff: RegressionDiff | None = None
    recording_start: int = 0
    updated: bool | None = None
    """With ``update``: whether the expected file was (re)written; ``None`` without."""
    message: str | None = None
    """Why an ``ERROR`` entry could not be checked (one line naming the file)."""
    expected: ExpectedOutput | None = field(default=None, compare=False, repr=False)
    """The expected output compared with, for reports that show every frame."""
    actual: ExpectedOutput | None = field(default=None, compare=False, repr=False)
    """What the replay gave, for reports that show every frame."""

    def to_json(self) -> dict[str, Any]:
        """The JSON form, as ``check --json`` prints it."""
        if self.profile is None:
            return {"recording": str(self.recording), "status": "missing", "error": self.error}
        entry: dict[str, Any] = {
            "recording": str(self.recording),
            "profile": self.profile,
            "expected_file": str(self.expected_file),
            "status": self.status.value,
        }
        if self.message is not None:
            entry["error"] = self.message
        if self.diff is not None:
            entry["diff"] = self.diff.to_json()
        if self.updated is not None:
            entry["updated"] = self.updated
        return entry

    @property
    def error(self) -> str | None:
        """The one-line reason of an entry without a profile or in error, else ``None``."""
        if self.message is not None:
            return self.message
        if self.profile is not None:
            return None
        return f"{self.recording}: no expected output (make one with --update)"


@dataclass(frozen=True, slots=True)
class CheckReport:
    """Every entry of a check, in the order they ran."""

    entries: tuple[CheckEntry, ...]
    update: bool

    @property
    def passed(self) -> bool:
        """No entry failed."""
        return not any(e.failed for e in self.entries)

    @property
    def exit_code(self) -> int:
        """0 when everything matched or the expected files were updated, else 1.

        A recording that could not be checked at all (unreadable, damaged) is 1 with
        ``--update`` too: its expected output was not written, and CI must not go green.
        """
        if any(e.message is not None for e in self.entries):
            return 1
        return 0 if self.update or self.passed else 1

    def to_json(self) -> dict[str, Any]:
        """The JSON form, as ``check --json`` prints it."""
        return {"passed": self.passed, "checks": [e.to_json() for e in self.entries]}


def check_configs(
    recording: Path,
    config: DetectorConfig | None = None,
    profiles: Sequence[str] = (),
    update: bool = False,
) -> list[DetectorConfig]:
    """The configurations ``recording`` is checked with.

    ``config`` alone when given; else ``profiles``; else each shipped profile with an
    expected file beside the recording; with none of those and ``update``, every shipped one.
    """
    if config is not None:
        return [config]
    names = list(profiles) or [p for p in expected_profiles(recording) if p in PROFILES]
    if not names:
        names = list(PROFILES) if update else []
    return [load_profile(n) for n in names]


def read_expected(path: Path) -> ExpectedOutput | None:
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


def update_expected(path: Path, output: ExpectedOutput) -> bool:
    """Write ``output`` as the expected file at ``path`` unless it holds it already.

    Returns whether the file was written; the one way ``check --update`` writes a file.
    """
    text = format_expected(output)
    try:
        old = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        old = None
    except (OSError, UnicodeDecodeError):
        old = None  # unreadable: overwrite it (the write reports a real failure)
    if text == old:
        return False
    write_text(path, text)  # atomic: a killed update never leaves a torn expected file
    return True


def _check_one(
    recording: Path,
    cfg: DetectorConfig,
    *,
    update: bool,
    progress: FrameProgress,
    topic_map: Path | None = None,
) -> CheckEntry:
    target = expected_path(recording, cfg.name)
    expected = read_expected(target)
    with open_input(recording, topic_map=topic_map) as reader:  # a ROS bag too
        # A damaged recording gives results that look complete, and --update would write
        # them over good expected outputs: it is an error of its own, never compared.
        require_intact(reader.report, str(recording), None)
        label = f"{recording.name} [{cfg.name}]"
        with progress(camera_message_count(reader), label) as on_frame:
            report = run_replay(reader, cfg, keep_results=True, on_frame=on_frame)
    actual = ExpectedOutput.from_report(report, recording=recording.name)
    diff = None if expected is None else compare(expected, actual)
    if diff is None:
        status, failed = CheckStatus.MISSING, not update
    else:
        status = CheckStatus.OK if diff.passed else CheckStatus.DIFFERS
        failed = not diff.passed
    return CheckEntry(
        recording=recording,
        status=status,
        failed=failed,
        profile=cfg.name,
        expected_file=target,
        diff=diff,
        recording_start=report.recording_start,
        updated=update_expected(target, actual) if update else None,
        expected=expected,
        actual=actual,
    )


def _error_entry(recording: Path, cfg: DetectorConfig, err: ZsdError | OSError) -> CheckEntry:
    """The entry of a recording that could not be checked: failed, with the one-line reason."""
    text = str(err) if isinstance(err, ZsdError) else (err.strerror or str(err))
    # Opening a recording names its path already; anything else gets it here.
    message = text if text.startswith(f"{recording}") else f"{recording}: {text}"
    return CheckEntry(
        recording=recording,
        status=CheckStatus.ERROR,
        failed=True,
        profile=cfg.name,
        expected_file=expected_path(recording, cfg.name),
        message=message,
    )


def check_recordings(
    paths: Sequence[Path],
    *,
    profiles: Sequence[str] = (),
    config: DetectorConfig | None = None,
    update: bool = False,
    on_entry: Callable[[CheckEntry], None] | None = None,
    progress: FrameProgress | None = None,
    topic_map: Path | None = None,
    keep_going: bool = False,
) -> CheckReport:
    """Check every recording of ``paths`` (see ``collect_recordings``), in order.

    ``topic_map``: the vehicle's ROS topic map, for recordings that are ROS bags.
    ``keep_going``: a recording that cannot be read (damaged, not MCAP) becomes an
    ``ERROR`` entry and the others are still checked; without it, its error is raised.

    Each is checked with ``check_configs``; ``on_entry`` sees each entry as soon as it is
    done, ``progress`` makes the per-frame callback of each replay. With ``update`` every
    actual output is written as the new expected one (after it was compared).
    """
    show = on_entry or (lambda _entry: None)
    if update and not keep_going:
        # Every recording is whole before one expected output is written: a damaged one
        # later in the list stopped the update with the earlier ones already rewritten.
        for recording in paths:
            with open_input(recording, verify=True, topic_map=topic_map) as reader:
                require_intact(reader.report, str(recording), None)
    entries: list[CheckEntry] = []
    for recording in paths:
        configs = check_configs(recording, config, profiles, update)
        if not configs:
            entries.append(CheckEntry(recording, CheckStatus.MISSING, failed=True))
            show(entries[-1])
            continue
        for cfg in configs:
            try:
                entry = _check_one(
                    recording,
                    cfg,
                    update=update,
                    progress=progress or _no_progress,
                    topic_map=topic_map,
                )
            except (ZsdError, OSError) as err:
                if not keep_going:
                    raise
                entry = _error_entry(recording, cfg, err)
            entries.append(entry)
            show(entry)
    return CheckReport(tuple(entries), update=update)
