"""Regression checks: expected outputs beside recordings, their diffs and the check command."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner
from hypothesis import given
from hypothesis import strategies as st

from tests.framegen import clip
from tests.recgen import write_recording
from zsd_replay.cli import main
from zsd_replay.config import load_config, load_profile
from zsd_replay.errors import RecordingError
from zsd_replay.recording import RecordingReader
from zsd_replay.replay import run_replay
from zsd_replay.replay.regression import (
    COLUMNS,
    DEFAULT_TOLERANCES,
    ExpectedOutput,
    ExpectedRow,
    compare,
    expected_path,
    format_expected,
    parse_expected,
)

ROOT = Path(__file__).parents[2]
STATES = ("static", "vibration", "moving", "unknown")


FRAMES = 16


def _set_cell(line: str, column: str, value: str) -> str:
    """``line`` of an expected file with ``column`` set to ``value``."""
    cells = line.split("\t")
    cells[COLUMNS.index(column)] = value
    return "\t".join(cells)


def _motion(i: int) -> tuple[float, float]:
    return (0.5 * i if i > 8 else 0.0, 0.0)


@pytest.fixture(scope="module")
def base(tmp_path_factory) -> Path:
    """A recordings folder with one recording and its expected outputs for both profiles."""
    folder = tmp_path_factory.mktemp("recordings")
    write_recording(folder / "stop.mcap", clip(_motion, frames=FRAMES), speed=lambda i: 0.0)
    result = CliRunner().invoke(main, ["check", str(folder), "--update"])
    assert result.exit_code == 0, result.output
    return folder


@pytest.fixture(scope="module")
def default_report(base):
    with (base / "stop.mcap").open("rb") as f:
        return run_replay(RecordingReader(f), load_profile("default"), keep_results=True)


@pytest.fixture()
def recs(base, tmp_path) -> Path:
    folder = tmp_path / "recordings"
    shutil.copytree(base, folder)
    return folder


@pytest.fixture(scope="module")
def strict_config(tmp_path_factory) -> Path:
    """The default profile with no room for spread: every static frame becomes vibration."""
    text = (ROOT / "configs" / "default.toml").read_text(encoding="utf-8")
    lines = [
        "sigma_threshold_px = 0.0" if ln.startswith("sigma_threshold_px") else ln
        for ln in text.splitlines()
    ]
    path = tmp_path_factory.mktemp("cfg") / "strict.toml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _check(*args: str):
    return CliRunner().invoke(main, ["check", *args])


def _replay(path: Path, cfg):
    with path.open("rb") as f:
        return run_replay(RecordingReader(f), cfg, keep_results=True)


def _edit_row(path: Path, frame: int, **cells: str) -> None:
    lines = path.read_text(encoding="utf-8").splitlines()
    for n, line in enumerate(lines):
        parts = line.split("\t")
        if not line.startswith("#") and parts[0] == str(frame):
            for col, value in cells.items():
                parts[COLUMNS.index(col)] = value
            lines[n] = "\t".join(parts)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def test_update_writes_one_expected_file_per_shipped_profile(base, default_report):
    names = sorted(p.name for p in base.iterdir())
    assert names == ["stop.default.expected.tsv", "stop.mcap", "stop.paper.expected.tsv"]
    text = (base / "stop.default.expected.tsv").read_text(encoding="utf-8")
    report = default_report
    assert "# recording: stop.mcap\n" in text
    assert f"# digest: {report.digest}\n" in text
    assert f"# config_digest: {report.config_digest}\n" in text
    assert f"# frames: {FRAMES}\n" in text
    counts = " ".join(f"{s}={report.summary.states.get(s, 0)}" for s in STATES)
    assert f"# states: {counts}\n" in text
    rows = [ln for ln in text.splitlines() if not ln.startswith("#")]
    assert rows[0].split("\t") == list(COLUMNS)
    assert len(rows) == FRAMES + 1


def test_check_passes_on_an_unchanged_recording(recs):
    result = _check(str(recs))
    assert result.exit_code == 0, result.output
    assert "stop.mcap [default]: ok" in result.output
    assert "stop.mcap [paper]: ok" in result.output
    assert "digest: equal" in result.output


def test_the_expected_file_round_trips(recs, default_report):
    actual = ExpectedOutput.from_report(default_report, recording="stop.mcap")
    path = expected_path(recs / "stop.mcap", "default")
    parsed = parse_expected(path.read_text(encoding="utf-8"), source=str(path))
    assert parsed == actual
    assert format_expected(parsed) == path.read_text(encoding="utf-8")


@given(
    st.lists(
        st.builds(
            ExpectedRow,
            frame=st.integers(0, 10**6),
            log_time=st.integers(0, 2**63 - 1),
            state=st.sampled_from(STATES),
            valid=st.booleans(),
            reason=st.sampled_from(["", "warmup", "few_tracks", "low_texture"]),
            mean_displacement_px=st.floats(0, 1e4).map(lambda v: round(v, 6)),
            sigma_x_px=st.floats(0, 1e3).map(lambda v: round(v, 6)),
            sigma_y_px=st.floats(0, 1e3).map(lambda v: round(v, 6)),
            sigma_px=st.floats(0, 1e3).map(lambda v: round(v, 6)),
            shake_px=st.floats(0, 1e3).map(lambda v: round(v, 6)),
            last_motion_px=st.floats(0, 1e3).map(lambda v: round(v, 6)),
            onset_excess_px=st.floats(0, 1e3).map(lambda v: round(v, 6)),
            onset_envelope_px=st.floats(0, 1e3).map(lambda v: round(v, 6)),
            window_motion_px=st.floats(0, 1e3).map(lambda v: round(v, 6)),
            return_gap_px=st.floats(0, 1e3).map(lambda v: round(v, 6)),
            returned=st.booleans(),
            onset_held=st.booleans(),
            keypoints=st.integers(0, 10**5),
            matches=st.integers(0, 10**5),
            inliers=st.integers(0, 10**5),
            tracks=st.integers(0, 10**5),
            full_tracks=st.integers(0, 10**5),
            roi_profile=st.from_regex(r"[a-z_]{1,12}", fullmatch=True),
            roi_switched=st.booleans(),
            roi_px=st.tuples(*[st.integers(0, 4096)] * 4),
            clahe_clip=st.floats(0, 40).map(lambda v: round(v, 6)),
            contrast_threshold=st.floats(0, 1).map(lambda v: round(v, 6)),
            edge_threshold=st.floats(0, 100).map(lambda v: round(v, 6)),
        ),
        max_size=5,
    )
)
def test_any_rows_round_trip_through_the_text(rows):
    out = ExpectedOutput("r.mcap", "default", "c" * 64, "d" * 64, tuple(rows), {"static": 1})
    assert parse_expected(format_expected(out), source="x.tsv").rows == out.rows


def _changed(column: str, value):
    """A value of ``column`` that differs from ``value`` by more than its tolerance."""
    if isinstance(value, bool):
        return not value
    if isinstance(value, int):
        return value + 1
    if isinstance(value, float):
        return value + 10 * DEFAULT_TOLERANCES.of(column) + 1e-3
    if isinstance(value, tuple):
        return (value[0] + 1, *value[1:])
    if column == "reason":
        return "low_texture" if value != "low_texture" else "warmup"
    return value + "x"


@pytest.mark.parametrize("column", [c for c in COLUMNS if c not in ("frame", "state")])
def test_check_fails_on_a_change_to_any_digested_field(default_report, column):
    """Every field the digest covers is compared: none can change while the check passes."""
    expected = ExpectedOutput.from_report(default_report, recording="stop.mcap")
    rows = list(expected.rows)
    last = rows[-1]
    changed = {c: getattr(last, c) for c in COLUMNS}
    changed[column] = _changed(column, changed[column])
    rows[-1] = ExpectedRow(**changed)
    actual = ExpectedOutput(
        expected.recording, expected.profile, expected.config_digest, "other", tuple(rows)
    )
    diff = compare(expected, actual)
    assert not diff.passed
    assert [d.field for d in diff.drifts] == [column]


def test_the_columns_are_the_digested_result_fields():
    from zsd_replay.detector.result import RESULT_FIELDS
    from zsd_replay.results import DIGEST_IGNORED

    assert set(COLUMNS) == {f.name for f in RESULT_FIELDS} - DIGEST_IGNORED
    assert {"latency_ms", "thresholds"} == DIGEST_IGNORED


def test_another_sigma_threshold_fails_with_the_changed_frames(recs, strict_config, default_report):
    result = _check(str(recs), "--config", str(strict_config), "--json")
    assert result.exit_code == 1, result.output
    (entry,) = json.loads(result.output)["checks"]
    diff = entry["diff"]
    # What the two configurations give, replayed independently.
    old = default_report.results
    new = _replay(recs / "stop.mcap", load_config(strict_config)).results
    changed = [(a, b) for a, b in zip(old, new, strict=True) if a.state is not b.state]
    assert changed, "the stricter threshold must change some state"
    assert diff["passed"] is False and diff["digest_equal"] is False
    assert diff["edited"] is False and diff["note"] is None  # a real change, not an edit
    assert diff["config_changed"] is True
    assert diff["state_changes"] == len(changed)
    assert [(c["frame"], c["old"], c["new"]) for c in diff["first_state_changes"]] == [
        (a.frame, a.state.value, b.state.value) for a, b in changed[:10]
    ]
    assert diff["first_state_changes"][0]["log_time"] == changed[0][1].log_time
    for s_old in STATES:
        for s_new in STATES:
            want = sum(
                a.state.value == s_old and b.state.value == s_new
                for a, b in zip(old, new, strict=True)
            )
            assert diff["transitions"][s_old][s_new] == want


def test_a_hand_edited_row_is_reported_with_its_frame_and_transition(recs, default_report):
    path = expected_path(recs / "stop.mcap", "default")
    expected = parse_expected(path.read_text(encoding="utf-8"), source=str(path))
    frame = next(r for r in expected.rows if r.state == "static")
    other = next(r for r in expected.rows if r.valid and r.frame != frame.frame)
    _edit_row(path, frame.frame, state="moving")
    _edit_row(path, other.frame, sigma_px=f"{other.sigma_px + 0.01:.6f}", inliers="1")
    result = _check(str(recs), "--profile", "default")
    assert result.exit_code == 1
    out = result.output
    assert "stop.mcap [default]: DIFFERS" in out
    assert f"state changed on 1 of {FRAMES} frames" in out
    assert f"frame {frame.frame} at {frame.frame * 0.04:.3f} s: moving -> static" in out
    assert f"sigma_px (tolerance 0.0001): 1 frames, max |delta| 0.01; first {other.frame}" in out
    assert f"inliers (exact): 1 frames, max |delta| {other.inliers - 1}; first {other.frame}" in out
    edited = parse_expected(path.read_text(encoding="utf-8"), source=str(path))
    diff = compare(edited, ExpectedOutput.from_report(default_report, recording="stop.mcap"))
    assert diff.transitions[("moving", "static")] == 1
    assert sum(diff.transitions[(s, "static")] for s in STATES) == expected.states["static"]
    assert sum(diff.transitions.values()) == FRAMES


def test_a_hand_edited_state_is_said_an_edit_not_differs_beside_digest_equal(recs):
    """One state edited in the file, its digest left: the replay gives that very digest.

    It said "DIFFERS" and "digest: equal" together; the rows still differ, so it fails.
    """
    path = expected_path(recs / "stop.mcap", "default")
    expected = parse_expected(path.read_text(encoding="utf-8"), source=str(path))
    frame = next(r for r in expected.rows if r.state == "static")
    _edit_row(path, frame.frame, state="moving")
    result = _check(str(recs), "--profile", "default")
    assert result.exit_code == 1
    out = result.output
    assert "stop.mcap [default]: DIFFERS" in out
    assert "note: the expected file's rows do not match its own digest (edited by hand?)" in out
    assert "digest: equal (" not in out
    digest = expected.digest[:16]
    assert (
        "digest: equal to the expected file's header, which its rows do not match "
        f"(expected {digest}, actual {digest})"
    ) in out
    assert f"frame {frame.frame} at {frame.frame * 0.04:.3f} s: moving -> static" in out
    (entry,) = json.loads(_check(str(recs), "--profile", "default", "--json").output)["checks"]
    assert entry["status"] == "differs"
    assert entry["diff"]["edited"] is True and entry["diff"]["digest_equal"] is True
    assert "edited by hand" in entry["diff"]["note"]


def test_a_digest_change_inside_the_tolerances_passes_with_a_note(recs):
    path = expected_path(recs / "stop.mcap", "default")
    expected = parse_expected(path.read_text(encoding="utf-8"), source=str(path))
    row = next(r for r in expected.rows if r.valid)
    _edit_row(path, row.frame, sigma_px=f"{row.sigma_px + 5e-5:.6f}")
    text = path.read_text(encoding="utf-8").replace(expected.digest, "0" * 64)
    path.write_text(text, encoding="utf-8")
    result = _check(str(recs), "--profile", "default")
    assert result.exit_code == 0, result.output
    assert "stop.mcap [default]: ok" in result.output
    assert "note: digest differs but every value is within tolerance" in result.output


def test_update_rewrites_and_then_the_check_passes(recs, strict_config):
    updated = _check(str(recs), "--config", str(strict_config), "--update")
    assert updated.exit_code == 0
    assert "DIFFERS" in updated.output and "updated" in updated.output
    again = _check(str(recs), "--config", str(strict_config))
    assert again.exit_code == 0, again.output
    # The strict config is named "default": it replaced that expected output, not paper's.
    assert _check(str(recs), "--profile", "default").exit_code == 1
    assert _check(str(recs), "--profile", "paper").exit_code == 0


def test_a_missing_expected_output_fails(recs):
    expected_path(recs / "stop.mcap", "paper").unlink()
    result = _check(str(recs / "stop.mcap"), "--profile", "paper")
    assert result.exit_code == 1
    assert "no expected output" in result.output


def test_a_profile_whose_expected_output_was_deleted_is_said_not_checked(recs):
    """Checked with the profiles that have an expected output, a recording whose paper file
    was deleted passes on default, and stderr names the profile left out and its file."""
    expected_path(recs / "stop.mcap", "paper").unlink()
    result = CliRunner().invoke(main, ["check", str(recs)])
    assert result.exit_code == 0, result.output
    assert "stop.mcap [default]: ok" in result.stdout and "[paper]" not in result.stdout
    assert "not checked with profile 'paper': no stop.paper.expected.tsv" in result.stderr
    # asked for one profile only, nothing is said about the other
    quiet = CliRunner().invoke(main, ["check", str(recs), "--profile", "default"])
    assert quiet.exit_code == 0 and "not checked" not in quiet.stderr


def test_a_shorter_replay_lists_the_missing_frames(recs):
    path = expected_path(recs / "stop.mcap", "default")
    expected = parse_expected(path.read_text(encoding="utf-8"), source=str(path))
    last = expected.rows[-1]
    extra = ExpectedRow(**{**{c: getattr(last, c) for c in COLUMNS}, "frame": last.frame + 1})
    longer = ExpectedOutput(
        expected.recording,
        expected.profile,
        expected.config_digest,
        expected.digest,
        (*expected.rows, extra),
        expected.states,
    )
    diff = compare(longer, expected, DEFAULT_TOLERANCES)
    assert not diff.passed
    assert diff.missing_frames == (last.frame + 1,)
    assert diff.extra_frames == ()
    assert diff.state_changes == 0 and diff.drifts == ()


CORRUPT = {
    "not_ours": (lambda lines: ["frame\tstate", *lines[1:]], ":1: not an expected output"),
    "bad_state": (
        lambda lines: [*lines[:9], lines[9].replace("\tunknown\t", "\tparked\t"), *lines[10:]],
        ":10: column state: bad value 'parked'",
    ),
    "short_row": (
        lambda lines: [*lines[:10], lines[10].rsplit("\t", 2)[0], *lines[11:]],
        f":11: {len(COLUMNS) - 2} tab-separated cells, want {len(COLUMNS)}",
    ),
    "truncated": (
        lambda lines: lines[:-3],
        f":{FRAMES + 5}: {FRAMES - 3} rows but the header says '# frames: {FRAMES}'",
    ),
    "bad_header": (
        lambda lines: [lines[0], "# vehicle: x", *lines[1:]],
        ":2: header line '# vehicle: x'",
    ),
    "bad_number": (
        lambda lines: [*lines[:11], _set_cell(lines[11], "keypoints", "many"), *lines[12:]],
        ":12: column keypoints: bad value 'many'",
    ),
}


@pytest.mark.parametrize("case", sorted(CORRUPT))
def test_a_corrupt_expected_file_gives_one_line_naming_the_file_and_line(recs, case):
    edit, message = CORRUPT[case]
    path = expected_path(recs / "stop.mcap", "default")
    lines = path.read_text(encoding="utf-8").splitlines()
    path.write_text("\n".join(edit(lines)) + "\n", encoding="utf-8")
    with pytest.raises(RecordingError, match=r"expected\.tsv"):
        parse_expected(path.read_text(encoding="utf-8"), source=str(path))
    result = _check(str(recs), "--profile", "default")
    assert result.exit_code == 1
    assert result.exception is None or isinstance(result.exception, SystemExit)
    err = result.stderr if result.stderr_bytes is not None else result.output
    (line,) = [ln for ln in err.splitlines() if ln.startswith("zsd-replay: error:")]
    assert f"{path}{message}" in line


def test_check_without_recordings_is_one_line_error(tmp_path):
    result = _check(str(tmp_path))
    assert result.exit_code == 1
    assert "no .mcap recordings" in result.output
