"""The regression check as HTML: the recordings whose results changed, before and after.

:func:`write_check_report` writes ``index.html`` (every recording and profile checked, its
status and how many frames changed state; a recording that could not be read is marked
damaged) and, per changed or unreadable entry, ``rec/NAME.PROFILE.html``: the expected and
the actual state strips side by side, the state counts, and each frame whose state changed
with its figures before and after and a thumbnail of the frame. It reads the check's
outputs (``CheckEntry.expected`` and ``.actual``) and the recordings' camera frames only;
it never replays. Nothing here prints.
"""

from __future__ import annotations

from pathlib import Path

from zsd_replay.atomic import write_text
from zsd_replay.errors import ZsdError
from zsd_replay.replay.check import CheckEntry, CheckReport, CheckStatus
from zsd_replay.replay.regression import ExpectedOutput, ExpectedRow, format_diff
from zsd_replay.replay.triage import strip_of, thumbnail
from zsd_replay.report.html import esc, href, legend, page, strip_svg, table

__all__ = ["MAX_THUMBNAILS", "entry_page_name", "write_check_report"]

MAX_THUMBNAILS = 60
"""Changed frames shown with their image, per entry (the rest are listed without)."""
STATES = ("static", "vibration", "moving", "unknown")
_NS = 1_000_000_000


def entry_page_name(entry: CheckEntry) -> str:
    """The page of one entry, relative to the report's folder."""
    return f"rec/{entry.recording.stem}.{entry.profile or 'none'}.html"


def _strip(output: ExpectedOutput, start: int, end: int) -> str:
    return strip_of([(r.log_time, r.state) for r in output.rows], start, end)


def _counts(output: ExpectedOutput) -> str:
    counts = {s: 0 for s in STATES}
    for r in output.rows:
        counts[r.state] = counts.get(r.state, 0) + 1
    return ", ".join(f"{s} {counts[s]}" for s in STATES)


def _figures(row: ExpectedRow | None) -> str:
    if row is None:
        return "<td class='l'>(no frame)</td><td></td><td></td>"
    reason = f" ({row.reason})" if row.reason else ""
    return (
        f"<td class='l' data-state='{esc(row.state)}'>{esc(row.state)}{esc(reason)}</td>"
        f"<td>{row.mean_displacement_px:.3f}</td><td>{row.sigma_px:.3f}</td>"
    )


def _thumbnails(recording: Path, times: list[int]) -> dict[int, str]:
    """Thumbnails of the frames at ``times``; none when the recording cannot be read."""
    from zsd_replay.replay.engine import resolve_camera_topic
    from zsd_replay.sources.inputs import open_input

    out: dict[int, str] = {}
    try:
        with open_input(recording) as reader:
            camera = resolve_camera_topic(reader, None)
            for t in times:
                jpeg = thumbnail(reader, camera, t)
                if jpeg is not None:
                    out[t] = jpeg
    except (ZsdError, OSError):
        return {}  # the page still lists the frames; their images are a convenience
    return out


def _entry_page(entry: CheckEntry) -> str:
    title = f"{entry.recording.name} [{entry.profile}]"
    back = '<p><a href="../index.html">&larr; check</a></p>'
    if entry.status is CheckStatus.ERROR or entry.expected is None or entry.actual is None:
        reason = entry.error or "no expected output"
        return page(title, f"{back}<h1>{esc(title)}</h1><p class='damage'>{esc(reason)}</p>")
    before, after = entry.expected, entry.actual
    times = [r.log_time for r in (*before.rows, *after.rows)]
    start, end = (min(times), max(times)) if times else (0, 1)
    old = {r.frame: r for r in before.rows}
    new = {r.frame: r for r in after.rows}
    changed = [
        f
        for f in sorted(old.keys() | new.keys())
        if f not in old or f not in new or old[f].state != new[f].state
    ]
    log_times = {f: (new.get(f) or old[f]).log_time for f in changed}
    thumbs = _thumbnails(entry.recording, [log_times[f] for f in changed[:MAX_THUMBNAILS]])
    rows = []
    for f in changed:
        t = log_times[f]
        img = thumbs.get(t)
        pic = (
            f'<img class="thumb" alt="frame {f}" src="data:image/jpeg;base64,{img}">' if img else ""
        )
        rows.append(
            f'<tr class="changed" data-frame="{f}"><td>{f}</td>'
            f'<td data-sort="{t}">{(t - entry.recording_start) / _NS:.3f}</td>'
            f"{_figures(old.get(f))}{_figures(new.get(f))}<td>{pic}</td></tr>"
        )
    headers = [
        ("frame", False),
        ("seconds into", False),
        ("before: state", True),
        ("mean px", False),
        ("sigma px", False),
        ("after: state", True),
        ("mean px", False),
        ("sigma px", False),
        ("frame image", False),
    ]
    diff_text = format_diff(entry.diff, origin=entry.recording_start) if entry.diff else ""
    side = (
        '<div class="side">'
        f'<div id="before"><h2>before (expected, {esc(before.digest[:16])})</h2>'
        f"{strip_svg(_strip(before, start, end), width=480, height=20, label='before')}"
        f"<p>{esc(_counts(before))}</p></div>"
        f'<div id="after"><h2>after (this run, {esc(after.digest[:16])})</h2>'
        f"{strip_svg(_strip(after, start, end), width=480, height=20, label='after')}"
        f"<p>{esc(_counts(after))}</p></div></div>"
    )
    body = (
        f"{back}<h1>{esc(title)}</h1>{legend()}{side}"
        f"<h2>{len(changed)} frames changed state</h2>"
        f"{table(headers, rows, css_id='changes') if rows else '<p>no state changed</p>'}"
        f"<h2>the check's report</h2><pre>{esc(diff_text)}</pre>"
    )
    return page(title, body)


def write_check_report(report: CheckReport, report_dir: Path) -> Path:
    """Write the check's HTML report to ``report_dir``; returns the ``index.html`` written."""
    try:
        (report_dir / "rec").mkdir(parents=True, exist_ok=True)
        rows = []
        for entry in report.entries:
            shown = entry.status in (CheckStatus.DIFFERS, CheckStatus.ERROR) and entry.profile
            name = esc(entry.recording.name)
            if shown:
                target = report_dir / entry_page_name(entry)
                target.write_text(_entry_page(entry), encoding="utf-8")
                name = f'<a href="{href(entry_page_name(entry))}">{name}</a>'
            diff = entry.diff
            changes = diff.state_changes if diff is not None else 0
            frames = diff.actual_frames if diff is not None else 0
            damaged = entry.status is CheckStatus.ERROR
            cls = "damaged" if damaged else ("changed" if entry.failed else "")
            status = "DAMAGED" if damaged else entry.status.value
            detail = entry.error or ("" if diff is None or diff.passed else f"{changes} changed")
            rows.append(
                f'<tr class="{cls}" data-status="{esc(entry.status.value)}" '
                f'data-recording="{esc(entry.recording.stem)}">'
                f'<td class="l">{name}</td><td class="l">{esc(entry.profile or "")}</td>'
                f'<td class="l">{esc(status)}</td><td>{changes}</td><td>{frames}</td>'
                f'<td class="l">{esc(detail)}</td></tr>'
            )
        failed = sum(1 for e in report.entries if e.failed)
        headers = [
            ("recording", True),
            ("profile", True),
            ("status", True),
            ("frames changed state", False),
            ("frames", False),
            ("detail", True),
        ]
        body = (
            f"<h1>Regression check: {'passed' if report.passed else 'FAILED'}</h1>"
            f'<p id="totals" data-checks="{len(report.entries)}" data-failed="{failed}">'
            f"{len(report.entries)} checks, {failed} failed. The changed ones open with "
            "before and after side by side.</p>"
            f"{table(headers, rows, css_id='checks')}"
        )
        index = report_dir / "index.html"
        write_text(index, page("Regression check", body))
    except OSError as err:
        raise ZsdError(f"{report_dir}: cannot write the report: {err.strerror or err}") from err
    return index
