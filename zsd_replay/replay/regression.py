"""Expected outputs kept beside regression recordings, and how a replay differs from them.

For ``recordings/NAME.mcap`` the expected output of profile ``P`` is
``recordings/NAME.P.expected.tsv``: a ``#`` header (recording, profile, config digest, frame
and state counts, the results digest) and one tab-separated row per frame, floats with
``DECIMALS`` decimals, so that a change shows as a readable ``git diff``. ``compare`` says which
frames changed state, which statistics moved beyond ``DEFAULT_TOLERANCES`` and how states moved
(the transition matrix). Nothing here opens a file: the CLI reads and writes the text.
"""

from __future__ import annotations

import glob
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

from zsd_replay.detector.result import RESULT_FIELDS, DetectorResult, MotionState, UnknownReason
from zsd_replay.errors import RecordingError
from zsd_replay.replay.session import ReplayReport

__all__ = [
    "COLUMNS",
    "DECIMALS",
    "DEFAULT_TOLERANCES",
    "EXPECTED_SUFFIX",
    "ExpectedOutput",
    "ExpectedRow",
    "FieldDrift",
    "RegressionDiff",
    "StateChange",
    "Tolerances",
    "compare",
    "expected_path",
    "expected_profiles",
    "find_recordings",
    "format_diff",
    "format_expected",
    "parse_expected",
]

EXPECTED_SUFFIX = ".expected.tsv"
FORMAT = "zsd-replay expected output v2"
DECIMALS = 6
"""Decimals of every float in an expected file: far below any tolerance, short in a diff."""
STATES = tuple(s.value for s in MotionState)
FIRST = 10
"""How many first differing frames a diff lists per kind."""


_DIGESTED = tuple(f for f in RESULT_FIELDS if f.digested)
COLUMNS: tuple[str, ...] = tuple(f.name for f in _DIGESTED)
"""The TSV columns, in order: every result field that enters the digest (``RESULT_FIELDS``)."""
_KIND = MappingProxyType({f.name: f.kind for f in _DIGESTED})


class ExpectedRow:
    """One frame of an expected output: every result field that enters the digest.

    Built from ``RESULT_FIELDS``, so a field added to the results is in the digest, the
    expected file and the comparison at once. Values are read as attributes
    (``row.mean_displacement_px``); floats are rounded to ``DECIMALS`` as the file keeps them.
    """

    __slots__ = ("_values",)

    def __init__(self, **values: Any) -> None:
        if set(values) != set(COLUMNS):
            missing = sorted(set(COLUMNS) - set(values))
            extra = sorted(set(values) - set(COLUMNS))
            raise TypeError(f"ExpectedRow: missing {missing!r}, unknown {extra!r}")
        self._values = tuple(values[c] for c in COLUMNS)

    @classmethod
    def of(cls, result: DetectorResult) -> ExpectedRow:
        """The row of a result, floats rounded to ``DECIMALS`` as the file keeps them."""
        values: dict[str, Any] = {}
        for f in _DIGESTED:
            v = f.json(result)
            if f.kind == "float":
                v = _round(v)
            elif f.kind == "roi":
                v = tuple(v)
            values[f.name] = v
        return cls(**values)

    def __getattr__(self, name: str) -> Any:
        try:
            return self._values[COLUMNS.index(name)]
        except ValueError:
            raise AttributeError(name) from None

    def __eq__(self, other: object) -> bool:
        return isinstance(other, ExpectedRow) and self._values == other._values

    def __hash__(self) -> int:
        return hash(self._values)

    def __repr__(self) -> str:
        inner = ", ".join(f"{c}={v!r}" for c, v in zip(COLUMNS, self._values, strict=True))
        return f"ExpectedRow({inner})"


@dataclass(frozen=True, slots=True)
class Tolerances:
    """How far each compared field may move before a check fails: the one place they live.

    ``fields`` maps a column to its absolute tolerance (0: must be equal); a column missing
    from it is compared exactly. ``ignored`` are result fields that are never compared (they
    measure the machine, not the detector) and are not in the expected file at all.
    """

    fields: Mapping[str, float]
    ignored: frozenset[str]

    def of(self, column: str) -> float:
        """The tolerance of ``column``."""
        return self.fields.get(column, 0.0)


DEFAULT_TOLERANCES = Tolerances(
    fields=MappingProxyType({f.name: f.tolerance for f in _DIGESTED if f.tolerance > 0.0}),
    ignored=frozenset(f.name for f in RESULT_FIELDS if not f.digested),
)
"""Each field's ``ResultField.tolerance``: pixel statistics to 1e-4 px, adaptive parameters
to 1e-5; counts, states, reasons, flags, the ROI and times exact."""


def _round(value: float) -> float:
    return float(f"{value:.{DECIMALS}f}") if math.isfinite(value) else value


@dataclass(frozen=True, slots=True)
class ExpectedOutput:
    """The expected (or actual) output of one recording with one profile."""

    recording: str
    profile: str
    config_digest: str
    digest: str
    rows: tuple[ExpectedRow, ...]
    states: Mapping[str, int] = field(default_factory=dict)

    @property
    def frames(self) -> int:
        """How many frames the output holds."""
        return len(self.rows)

    @classmethod
    def from_results(
        cls,
        results: Iterable[DetectorResult],
        *,
        recording: str,
        profile: str,
        config_digest: str,
        digest: str,
    ) -> ExpectedOutput:
        """The output of a run's results (``digest`` is the run's ``ReplayReport.digest``)."""
        rows = tuple(ExpectedRow.of(r) for r in results)
        return cls(recording, profile, config_digest, digest, rows, _count_states(rows))

    @classmethod
    def from_report(cls, report: ReplayReport, *, recording: str) -> ExpectedOutput:
        """The output of a replay run with ``keep_results=True``."""
        if len(report.results) != report.summary.frames:
            raise ValueError("the replay must keep its results (run_replay(keep_results=True))")
        return cls.from_results(
            report.results,
            recording=recording,
            profile=report.profile,
            config_digest=report.config_digest,
            digest=report.digest,
        )


def _count_states(rows: Sequence[ExpectedRow]) -> dict[str, int]:
    counts = dict.fromkeys(STATES, 0)
    for row in rows:
        counts[row.state] = counts.get(row.state, 0) + 1
    return counts


# --- the file format ------------------------------------------------------------------------


def expected_path(recording: Path, profile: str) -> Path:
    """Where the expected output of ``recording`` with ``profile`` lives."""
    return recording.with_name(f"{recording.stem}.{profile}{EXPECTED_SUFFIX}")


def expected_profiles(recording: Path) -> list[str]:
    """The profiles that have an expected output beside ``recording``, sorted."""
    prefix = recording.stem + "."
    found = []
    for p in recording.parent.glob(f"{glob.escape(recording.stem)}.*{EXPECTED_SUFFIX}"):
        middle = p.name[len(prefix) : -len(EXPECTED_SUFFIX)]
        if middle and "." not in middle:
            found.append(middle)
    return sorted(found)


def find_recordings(paths: Iterable[Path]) -> list[Path]:
    """The ``.mcap`` recordings among ``paths``, a directory giving its own (sorted).

    Replay outputs (``*.results.mcap``) in a directory are not recordings and are left out.
    """
    found: list[Path] = []
    for path in paths:
        if path.is_dir():
            found += sorted(
                p
                for p in path.glob("*.mcap")
                if p.is_file() and not p.name.endswith(".results.mcap")
            )
        else:
            found.append(path)
    return found


def _cell(value: Any) -> str:
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, float):
        return f"{value:.{DECIMALS}f}"
    if isinstance(value, tuple):
        return ",".join(str(v) for v in value)
    return str(value)


def format_expected(output: ExpectedOutput) -> str:
    """The text of an expected file."""
    states = " ".join(f"{s}={output.states.get(s, 0)}" for s in STATES)
    lines = [
        f"# {FORMAT}",
        f"# recording: {output.recording}",
        f"# profile: {output.profile}",
        f"# config_digest: {output.config_digest}",
        f"# frames: {output.frames}",
        f"# states: {states}",
        f"# digest: {output.digest}",
        "\t".join(COLUMNS),
    ]
    for row in output.rows:
        lines.append("\t".join(_cell(getattr(row, c)) for c in COLUMNS))
    return "\n".join(lines) + "\n"


_HEADER_KEYS = ("recording", "profile", "config_digest", "frames", "states", "digest")


def _parse_cell(column: str, text: str) -> Any:
    kind = _KIND[column]
    if kind == "int":
        return int(text)
    if kind == "float":
        value = float(text)
        if math.isnan(value) and text.lower() != "nan":
            raise ValueError(text)
        return value
    if kind == "bool":
        if text not in ("0", "1"):
            raise ValueError(f"{text!r} is not 0 or 1")
        return text == "1"
    if column == "state":
        if text not in STATES:
            raise ValueError(f"{text!r} is not one of {', '.join(STATES)}")
        return text
    if column == "reason":
        UnknownReason(text)  # raises on an unknown reason
        return text
    if column == "roi_px":
        parts = tuple(int(v) for v in text.split(","))
        if len(parts) != 4:
            raise ValueError(f"{text!r} is not x0,y0,x1,y1")
        return parts
    return text


def parse_expected(text: str, *, source: str) -> ExpectedOutput:
    """Parse an expected file's text; ``source`` (its path) names it in every error.

    The state counts in the header are for readers and are not checked against the rows, so
    a hand-edited row is a change to compare, not a corrupt file; a row count that differs
    from ``# frames`` is corruption (a truncated file).
    """

    def fail(lineno: int, what: str) -> RecordingError:
        return RecordingError(f"{source}:{lineno}: {what}")

    lines = text.splitlines()
    if not lines or lines[0] != f"# {FORMAT}":
        first = lines[0] if lines else ""
        raise fail(1, f"not an expected output: first line {first!r}, want '# {FORMAT}'")
    header: dict[str, str] = {}
    where: dict[str, int] = {}
    lineno = 1
    for lineno, line in enumerate(lines[1:], start=2):
        if not line.startswith("#"):
            break
        key, sep, value = line[1:].strip().partition(":")
        if not sep or key.strip() not in _HEADER_KEYS:
            keys = ", ".join(_HEADER_KEYS)
            raise fail(lineno, f"header line {line!r}: want '# KEY: VALUE' with KEY in {keys}")
        header[key.strip()] = value.strip()
        where[key.strip()] = lineno
    else:
        raise fail(lineno + 1, "no column line after the header")
    missing = [k for k in _HEADER_KEYS if k not in header]
    if missing:
        raise fail(lineno, f"header lacks {', '.join(missing)}")
    columns = tuple(lines[lineno - 1].split("\t"))
    if columns != COLUMNS:
        raise fail(lineno, f"columns {columns!r}: want {COLUMNS!r}")
    try:
        frames = int(header["frames"])
    except ValueError as err:
        raise fail(where["frames"], f"# frames: {header['frames']!r} is not an integer") from err
    states: dict[str, int] = {}
    for item in header["states"].split():
        name, _, count = item.partition("=")
        if name not in STATES or not count.isdigit():
            raise fail(
                where["states"], f"# states: {item!r}: want STATE=COUNT with STATE in {STATES!r}"
            )
        states[name] = int(count)
    rows: list[ExpectedRow] = []
    for n, line in enumerate(lines[lineno:], start=lineno + 1):
        if not line.strip():
            continue
        cells = line.split("\t")
        if len(cells) != len(COLUMNS):
            raise fail(n, f"{len(cells)} tab-separated cells, want {len(COLUMNS)}")
        values: dict[str, Any] = {}
        for column, cell in zip(COLUMNS, cells, strict=True):
            try:
                values[column] = _parse_cell(column, cell)
            except ValueError as err:
                raise fail(n, f"column {column}: bad value {cell!r} ({err})") from err
        rows.append(ExpectedRow(**values))
    if len(rows) != frames:
        raise fail(len(lines), f"{len(rows)} rows but the header says '# frames: {frames}'")
    return ExpectedOutput(
        recording=header["recording"],
        profile=header["profile"],
        config_digest=header["config_digest"],
        digest=header["digest"],
        rows=tuple(rows),
        states=states,
    )


# --- comparing -------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class StateChange:
    """A frame whose state differs: expected ``old``, got ``new``."""

    frame: int
    log_time: int
    old: str
    new: str


@dataclass(frozen=True, slots=True)
class FieldDrift:
    """A field that moved beyond its tolerance: on how many frames, how far, where first."""

    field: str
    tolerance: float
    frames: int
    max_abs_delta: float | None
    """The largest move (numbers), ``None`` for text and flags."""
    first_frames: tuple[int, ...]


@dataclass(frozen=True, slots=True)
class RegressionDiff:
    """How a recording's actual output differs from its expected output with one profile."""

    recording: str
    profile: str
    expected_frames: int
    actual_frames: int
    compared_frames: int
    missing_frames: tuple[int, ...]
    """Frames in the expected output that the replay did not produce."""
    extra_frames: tuple[int, ...]
    """Frames the replay produced that the expected output lacks."""
    state_changes: int
    first_state_changes: tuple[StateChange, ...]
    transitions: Mapping[tuple[str, str], int]
    """Frames per (expected state, actual state), over the compared frames."""
    drifts: tuple[FieldDrift, ...]
    expected_digest: str
    actual_digest: str
    config_changed: bool

    @property
    def digest_equal(self) -> bool:
        """Whether the results digest is the expected one."""
        return self.expected_digest == self.actual_digest

    @property
    def passed(self) -> bool:
        """Every state equal, no frame missing or extra, nothing beyond its tolerance."""
        return not (self.state_changes or self.drifts or self.missing_frames or self.extra_frames)

    @property
    def edited(self) -> bool:
        """Whether the expected file's rows do not match its own digest: changed by hand.

        The replay gave the very results the file's digest was made from, and the same
        results always give the same rows: rows that differ were changed after writing.
        """
        return self.digest_equal and not self.passed

    @property
    def note(self) -> str | None:
        """Why a check's digest and its verdict disagree, or ``None``."""
        if self.passed and not self.digest_equal:
            return (
                "digest differs but every value is within tolerance "
                "(float noise, e.g. another platform or library build)"
            )
        if self.edited:
            return (
                "the expected file's rows do not match its own digest (edited by hand?): "
                "this replay gives the very results that digest was made from, so what "
                "differs below is the file; restore it or rewrite it with --update"
            )
        return None

    def to_json(self) -> dict[str, Any]:
        """The JSON form."""
        return {
            "recording": self.recording,
            "profile": self.profile,
            "passed": self.passed,
            "note": self.note,
            "expected_frames": self.expected_frames,
            "actual_frames": self.actual_frames,
            "compared_frames": self.compared_frames,
            "missing_frames": list(self.missing_frames),
            "extra_frames": list(self.extra_frames),
            "state_changes": self.state_changes,
            "first_state_changes": [
                {"frame": c.frame, "log_time": c.log_time, "old": c.old, "new": c.new}
                for c in self.first_state_changes
            ],
            "transitions": {
                old: {new: self.transitions.get((old, new), 0) for new in STATES} for old in STATES
            },
            "drifts": [
                {
                    "field": d.field,
                    "tolerance": d.tolerance,
                    "frames": d.frames,
                    "max_abs_delta": d.max_abs_delta,
                    "first_frames": list(d.first_frames),
                }
                for d in self.drifts
            ],
            "digest_equal": self.digest_equal,
            "edited": self.edited,
            "expected_digest": self.expected_digest,
            "actual_digest": self.actual_digest,
            "config_changed": self.config_changed,
        }


_COMPARED = tuple(c for c in COLUMNS if c not in ("frame", "state"))


def _moved(a: Any, b: Any, tolerance: float) -> tuple[bool, float | None]:
    if isinstance(a, bool) or not isinstance(a, (int, float)):
        return a != b, None
    if isinstance(a, int) and isinstance(b, int):
        # Exact in integers: a log time near 1.8e18 ns has no 1 ns step left as a float.
        return abs(a - b) > tolerance, float(abs(a - b))
    delta = abs(float(a) - float(b))
    if math.isnan(delta):
        moved = not (math.isnan(float(a)) and math.isnan(float(b)))
        return moved, math.inf if moved else 0.0
    return delta > tolerance, delta


def compare(
    expected: ExpectedOutput,
    actual: ExpectedOutput,
    tolerances: Tolerances = DEFAULT_TOLERANCES,
) -> RegressionDiff:
    """How ``actual`` differs from ``expected``; frames are matched by their frame number."""
    old = {r.frame: r for r in expected.rows}
    new = {r.frame: r for r in actual.rows}
    common = sorted(old.keys() & new.keys())
    transitions: dict[tuple[str, str], int] = {(a, b): 0 for a in STATES for b in STATES}
    changes: list[StateChange] = []
    counts = dict.fromkeys(_COMPARED, 0)
    max_delta: dict[str, float | None] = dict.fromkeys(_COMPARED, None)
    firsts: dict[str, list[int]] = {c: [] for c in _COMPARED}
    for frame in common:
        a, b = old[frame], new[frame]
        transitions[(a.state, b.state)] = transitions.get((a.state, b.state), 0) + 1
        if a.state != b.state:
            changes.append(StateChange(frame, b.log_time, a.state, b.state))
        for column in _COMPARED:
            if column in tolerances.ignored:
                continue
            moved, delta = _moved(getattr(a, column), getattr(b, column), tolerances.of(column))
            if not moved:
                continue
            counts[column] += 1
            if delta is not None:
                max_delta[column] = max(delta, max_delta[column] or 0.0)
            if len(firsts[column]) < FIRST:
                firsts[column].append(frame)
    drifts = tuple(
        FieldDrift(c, tolerances.of(c), counts[c], max_delta[c], tuple(firsts[c]))
        for c in _COMPARED
        if counts[c]
    )
    return RegressionDiff(
        recording=expected.recording,
        profile=expected.profile,
        expected_frames=expected.frames,
        actual_frames=actual.frames,
        compared_frames=len(common),
        missing_frames=tuple(sorted(old.keys() - new.keys())),
        extra_frames=tuple(sorted(new.keys() - old.keys())),
        state_changes=len(changes),
        first_state_changes=tuple(changes[:FIRST]),
        transitions=MappingProxyType(transitions),
        drifts=drifts,
        expected_digest=expected.digest,
        actual_digest=actual.digest,
        config_changed=expected.config_digest != actual.config_digest,
    )


def _frames(frames: Sequence[int], total: int) -> str:
    shown = ", ".join(str(f) for f in frames[:FIRST])
    return shown + (", ..." if total > len(frames[:FIRST]) else "")


def format_diff(diff: RegressionDiff, *, origin: int = 0) -> str:
    """The report of one check for a terminal; times are seconds after ``origin`` (ns)."""
    verdict = "ok" if diff.passed else "DIFFERS"
    lines = [f"{diff.recording} [{diff.profile}]: {verdict}"]
    if diff.note:
        lines.append(f"  note: {diff.note}")
    if diff.config_changed:
        lines.append("  config digest differs from the one the expected output was made with")
    frames = f"  frames: expected {diff.expected_frames}, actual {diff.actual_frames}"
    if diff.missing_frames:
        frames += f"; missing {_frames(diff.missing_frames, len(diff.missing_frames))}"
    if diff.extra_frames:
        frames += f"; extra {_frames(diff.extra_frames, len(diff.extra_frames))}"
    lines.append(frames)
    if not diff.digest_equal:
        digest = "differs"
    elif diff.edited:
        digest = "equal to the expected file's header, which its rows do not match"
    else:
        digest = "equal"
    lines.append(
        f"  digest: {digest} "
        f"(expected {diff.expected_digest[:16]}, actual {diff.actual_digest[:16]})"
    )
    if diff.passed:
        return "\n".join(lines)
    lines.append(f"  state changed on {diff.state_changes} of {diff.compared_frames} frames")
    for c in diff.first_state_changes:
        lines.append(
            f"    frame {c.frame} at {(c.log_time - origin) / 1e9:.3f} s: {c.old} -> {c.new}"
        )
    if diff.state_changes:
        width = max(len(s) for s in STATES) + 1
        lines.append("  transitions (rows expected, columns actual):")
        lines.append("    " + " " * width + "".join(f"{s:>{width}}" for s in STATES))
        for a in STATES:
            cells = "".join(f"{diff.transitions.get((a, b), 0):>{width}}" for b in STATES)
            lines.append(f"    {a:<{width}}{cells}")
    for d in diff.drifts:
        delta = "" if d.max_abs_delta is None else f", max |delta| {d.max_abs_delta:.6g}"
        tol = f" (tolerance {d.tolerance:g})" if d.tolerance else " (exact)"
        lines.append(
            f"  {d.field}{tol}: {d.frames} frames{delta}; first {_frames(d.first_frames, d.frames)}"
        )
    return "\n".join(lines)
