"""The regression check as a library: entries, the outcome, and the one writer of expected files."""

from __future__ import annotations

import contextlib
import shutil
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from tests.framegen import clip
from tests.recgen import write_recording
from zsd_replay.config import load_profile
from zsd_replay.errors import RecordingError, ZsdError
from zsd_replay.replay.batch import collect_recordings
from zsd_replay.replay.check import (
    CheckEntry,
    CheckStatus,
    check_configs,
    check_recordings,
    read_expected,
    update_expected,
)
from zsd_replay.replay.regression import COLUMNS, expected_path

FRAMES = 12


@pytest.fixture(scope="module")
def pristine(tmp_path_factory) -> Path:
    """A folder with one short recording and no expected outputs."""
    folder = tmp_path_factory.mktemp("pristine")
    motion = lambda i: (0.5 * i if i > 6 else 0.0, 0.0)  # noqa: E731
    write_recording(folder / "stop.mcap", clip(motion, frames=FRAMES), speed=lambda i: 0.0)
    return folder


@pytest.fixture(scope="module")
def expected(pristine, tmp_path_factory) -> Path:
    """The same folder after an update: an expected file per shipped profile."""
    folder = tmp_path_factory.mktemp("expected")
    shutil.copy(pristine / "stop.mcap", folder / "stop.mcap")
    report = check_recordings([folder / "stop.mcap"], update=True)
    assert report.exit_code == 0
    return folder


@pytest.fixture()
def recs(expected, tmp_path) -> Path:
    folder = tmp_path / "recs"
    shutil.copytree(expected, folder)
    return folder


def _check(folder: Path, **kwargs) -> tuple[object, list[CheckEntry]]:
    seen: list[CheckEntry] = []
    report = check_recordings(collect_recordings([folder]), on_entry=seen.append, **kwargs)
    return report, seen


def test_no_expected_output_and_no_update_fails_with_one_entry(pristine) -> None:
    report, seen = _check(pristine)
    [entry] = report.entries
    assert seen == [entry]
    assert entry.status is CheckStatus.MISSING and entry.failed and entry.profile is None
    assert entry.error == f"{pristine / 'stop.mcap'}: no expected output (make one with --update)"
    assert entry.to_json() == {
        "recording": str(pristine / "stop.mcap"),
        "status": "missing",
        "error": entry.error,
    }
    assert not report.passed and report.exit_code == 1


def test_update_writes_every_shipped_profile_and_passes(expected) -> None:
    rec = expected / "stop.mcap"
    for profile in ("default", "paper"):
        output = read_expected(expected_path(rec, profile))
        assert output is not None and output.frames == FRAMES and output.profile == profile
    # A second update finds nothing to change.
    report, seen = _check(expected, update=True)
    assert [e.profile for e in seen] == ["default", "paper"]
    assert all(e.status is CheckStatus.OK and e.updated is False for e in report.entries)
    assert report.passed and report.exit_code == 0


def test_an_unchanged_recording_passes_and_reports_progress(recs) -> None:
    calls: list[tuple[int | None, str]] = []
    frames: list[int] = []

    @contextlib.contextmanager
    def progress(total: int | None, label: str) -> Iterator[Callable[[object], None]]:
        calls.append((total, label))
        yield lambda step: frames.append(1)

    report, _ = _check(recs, progress=progress)
    assert calls == [(FRAMES, "stop.mcap [default]"), (FRAMES, "stop.mcap [paper]")]
    assert len(frames) == 2 * FRAMES
    assert [e.status for e in report.entries] == [CheckStatus.OK, CheckStatus.OK]
    assert all(e.updated is None and "updated" not in e.to_json() for e in report.entries)
    assert report.to_json()["passed"] is True and report.exit_code == 0


def _edit_state(path: Path, frame: int, state: str) -> None:
    lines = path.read_text(encoding="utf-8").splitlines()
    for n, line in enumerate(lines):
        cells = line.split("\t")
        if not line.startswith("#") and cells[0] == str(frame):
            cells[COLUMNS.index("state")] = state
            lines[n] = "\t".join(cells)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def test_a_changed_row_fails_and_update_rewrites_it(recs) -> None:
    target = expected_path(recs / "stop.mcap", "default")
    before = target.read_text(encoding="utf-8")
    _edit_state(target, 10, "unknown")
    report, _ = _check(recs, profiles=("default",))
    [entry] = report.entries
    assert entry.status is CheckStatus.DIFFERS and entry.failed
    assert entry.diff is not None and entry.diff.state_changes == 1
    assert entry.to_json()["diff"]["first_state_changes"][0]["frame"] == 10
    assert report.exit_code == 1
    # --update: still reported as differing (the JSON says not passed), but exit 0 and fixed.
    report, _ = _check(recs, profiles=("default",), update=True)
    assert report.entries[0].updated is True and not report.passed and report.exit_code == 0
    assert target.read_text(encoding="utf-8") == before


def test_a_config_is_checked_against_the_file_named_after_it(recs) -> None:
    cfg = load_profile("paper")
    assert [c.name for c in check_configs(recs / "stop.mcap", cfg)] == ["paper"]
    assert [c.name for c in check_configs(recs / "stop.mcap")] == ["default", "paper"]
    assert check_configs(recs / "nothing.mcap") == []
    assert [c.name for c in check_configs(recs / "nothing.mcap", update=True)] == [
        "default",
        "paper",
    ]


def test_update_expected_writes_only_a_change(recs) -> None:
    target = expected_path(recs / "stop.mcap", "default")
    output = read_expected(target)
    assert output is not None
    assert update_expected(target, output) is False
    fresh = recs / "fresh.default.expected.tsv"
    assert update_expected(fresh, output) is True
    assert read_expected(fresh) == output
    with pytest.raises(ZsdError, match="cannot write"):
        update_expected(recs / "no" / "such" / "dir.tsv", output)


def test_a_corrupt_expected_file_is_one_error_naming_it(recs) -> None:
    target = expected_path(recs / "stop.mcap", "default")
    target.write_bytes(b"\xff\xfe not text")
    with pytest.raises(RecordingError, match="not UTF-8"):
        _check(recs)
    assert read_expected(recs / "absent.default.expected.tsv") is None


def test_collect_recordings_rejects_a_missing_root_and_an_empty_folder(tmp_path) -> None:
    with pytest.raises(ZsdError, match="no such file or directory"):
        collect_recordings([tmp_path / "nope"])
    with pytest.raises(ZsdError, match=r"^no \.mcap recordings in "):
        collect_recordings([tmp_path])


def test_a_recording_named_twice_is_collected_once_where_it_first_came(tmp_path) -> None:
    for name in ("a", "b", "c"):
        (tmp_path / f"{name}.mcap").write_bytes(b"")
    a, b, c = (tmp_path / f"{n}.mcap" for n in "abc")
    got = collect_recordings([b, tmp_path, tmp_path / "." / "b.mcap", a])
    assert got == [b, a, c]
