"""The fleet triage report: a batch's recordings as one static HTML page, worst first.

:func:`write_fleet_report` reads what a batch wrote (``batch.csv`` and each recording's
``NAME.triage.json``, see ``replay.triage``) and never replays, so a thousand recordings
take seconds whatever their length. It writes ``index.html`` (the sortable table with a
state strip per recording, and the fleet's plots) and ``rec/NAME.html`` per recording (each
event with its times, a thumbnail, the detector's figures against its thresholds, the
``view`` command that opens it and, with ``cuts``, a ready ``.rrd`` beside the report). A
recording the batch could not replay is a row marked damaged with its reason, never left
out. Nothing here prints.
"""

from __future__ import annotations

import base64
import csv
import datetime as dt
import shlex
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from zsd_replay.atomic import write_text
from zsd_replay.config import PROFILES, DetectorConfig
from zsd_replay.errors import RecordingError, ZsdError
from zsd_replay.gate.events import EventKind
from zsd_replay.gate.rule import GateConfig
from zsd_replay.replay.batch import CSV_NAME
from zsd_replay.replay.triage import (
    HISTOGRAMS,
    TRIAGE_SUFFIX,
    Triage,
    read_triage,
    triage_path,
)
from zsd_replay.report.cuts import CUT_PAD_S, cut_name, cut_window
from zsd_replay.report.html import (
    bar_chart,
    esc,
    heatmap,
    histogram,
    href,
    legend,
    page,
    strip_svg,
    table,
)
from zsd_replay.timespec import format_seconds

__all__ = [
    "INDEX_NAME",
    "FleetReport",
    "FleetRow",
    "read_batch",
    "view_command",
    "write_fleet_report",
]

INDEX_NAME = "index.html"
MOMENTS = 100
"""Events listed on the index, the most telling kinds first (every one is on its page)."""
_PRIORITY = (
    EventKind.GATE_SUPPRESSION.value,
    EventKind.BRAKE_AT_STANDSTILL.value,
    EventKind.CAN_ZERO_CAMERA_MOVING.value,
    EventKind.CAN_MOVING_CAMERA_STANDING.value,
    EventKind.LONG_UNKNOWN.value,
)
STATES = ("static", "vibration", "moving", "unknown")
KINDS = tuple(k.value for k in EventKind)
_SHORT = {
    "can_zero_camera_moving": "CAN 0, camera moving",
    "can_moving_camera_standing": "CAN moving, camera standing",
    "brake_at_standstill": "brake at standstill",
    "gate_suppression": "gate held back",
    "long_unknown": "long unknown",
}
_NS = 1_000_000_000


@dataclass(frozen=True, slots=True)
class FleetRow:
    """One recording of a batch: its triage, or why there is none (it is damaged)."""

    name: str
    path: str
    triage: Triage | None
    damage: str = ""
    """What is wrong with the recording: the batch's error, or the damage the read found."""

    @property
    def replayed(self) -> bool:
        """Whether the batch replayed it (a triage is there)."""
        return self.triage is not None

    def severity(self) -> tuple[int, ...]:
        """Larger is worse: damaged, then brakes held back, disagreements, brakes met."""
        t = self.triage
        if t is None:
            return (1, 0, 0, 0, 0)
        unknown = t.states.get("unknown", 0) * 1000 // max(t.frames, 1)
        return (
            int(bool(self.damage)),
            t.held_back,
            t.disagreements,
            t.events_by_kind.get(EventKind.BRAKE_AT_STANDSTILL.value, 0),
            unknown,
        )


@dataclass(frozen=True, slots=True)
class FleetReport:
    """What :func:`write_fleet_report` wrote."""

    index: Path
    pages: tuple[Path, ...]
    rows: tuple[FleetRow, ...]
    cuts: tuple[Path, ...] = ()
    cut_errors: tuple[str, ...] = ()
    unlisted: tuple[Path, ...] = ()
    """Triage files in the batch folder that no row of the table names (left out)."""

    @property
    def damaged(self) -> int:
        """Recordings shown as damaged."""
        return sum(1 for r in self.rows if r.damage)


def read_batch(batch_dir: Path) -> list[FleetRow]:
    """The rows of the batch in ``batch_dir``: ``batch.csv`` joined with each triage file."""
    table = batch_dir / CSV_NAME
    try:
        with table.open(encoding="utf-8", newline="") as f:
            reader = csv.DictReader(f)
            records = list(reader)
            header = reader.fieldnames or []
    except FileNotFoundError as err:
        raise ZsdError(f"{table}: no batch table (run zsd-replay batch -o {batch_dir})") from err
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise ZsdError(f"{table}: cannot read the batch table: {err}") from err
    missing = [c for c in ("name", "path", "error") if c not in header]
    if missing:
        # Not a table `batch` wrote: an empty report would read as an empty fleet.
        raise ZsdError(f"{table}: not a batch table: no column {', '.join(missing)}")
    if not records:
        raise ZsdError(f"{table}: the batch table has no recordings")
    rows = []
    for rec in records:
        name, path, error = rec.get("name") or "", rec.get("path") or "", rec.get("error") or ""
        if None in rec.values():  # fewer cells than the header: a table cut in this row
            error = error or "its row of the batch table is cut short (the table is torn)"
        if error:
            rows.append(FleetRow(name, path, None, damage=error))
            continue
        try:
            triage = read_triage(triage_path(batch_dir, name))
        except RecordingError as err:
            rows.append(FleetRow(name, path, None, damage=f"replayed, but {err}"))
            continue
        damage = "" if triage.input_complete else "; ".join(triage.input_problems) or "damaged"
        if not damage and triage.frames == 0:
            # Nothing seen reads as nothing wrong (and sorts last): it is the worst case.
            damage = "no camera frame in the recording (CAN only: every brake message passed)"
        rows.append(FleetRow(name, path, triage, damage=damage))
    return rows


def unlisted_triage(batch_dir: Path, rows: Sequence[FleetRow]) -> list[Path]:
    """The triage files in ``batch_dir`` whose recording is not among ``rows``.

    Left out of the report: from an earlier batch into the same folder, or a recording of
    this one whose row was edited out or cut off the table; a caller says so (they vanished
    from the report without a word; audit).
    """
    named = {r.name for r in rows}
    return [
        f
        for f in sorted(batch_dir.glob(f"*{TRIAGE_SUFFIX}"))
        if f.name.removesuffix(TRIAGE_SUFFIX) not in named
    ]


_NO_CLOCK_NS = 366 * 86_400 * _NS
"""Log times before this are counted from 0, not from a clock (an import's video frames)."""


def _utc(log_time: int) -> str:
    """The UTC date and time of a log time; ``-`` for one counted from 0 (no clock)."""
    if 0 <= log_time < _NO_CLOCK_NS:
        return "-"  # it read 1970-01-01 00:00:00, a date the recording never had (audit)
    moment = dt.datetime.fromtimestamp(log_time // _NS, tz=dt.timezone.utc)
    return f"{moment:%Y-%m-%d %H:%M:%S}"


def _shown_s(event: Mapping[str, Any], key: str, triage: Triage) -> str:
    """An event's time as seconds into its recording, as ``events`` shows it beside UTC."""
    return format_seconds(int(event[key]) - triage.start_ns)


def view_command(
    path: str,
    start_s: float,
    end_s: float,
    profile: str,
    pad_s: float = CUT_PAD_S,
    setup: Sequence[str] = (),
) -> str:
    """The command that opens an event: ``zsd-replay view REC --start S --end E``.

    ``setup``: the options the batch was configured with (``--vehicle FILE`` or ``--config
    FILE``), which the command then carries instead of the profile's name, so that the
    viewer runs the detector and the gate the batch ran.
    """
    parts = ["zsd-replay", "view", path, "--start", f"{max(0.0, start_s - pad_s):.3f}"]
    parts += ["--end", f"{end_s + pad_s:.3f}"]
    if setup:
        parts += list(setup)
    elif profile in PROFILES and profile != "default":
        parts += ["--profile", profile]
    return shlex.join(parts)


def _pct(n: int, total: int) -> str:
    share = n / total if total else 0.0
    return f'<td data-sort="{share:.6f}">{share * 100:.1f}</td>'


def _num(n: int | float, text: str | None = None) -> str:
    return f'<td data-sort="{n}">{esc(text if text is not None else n)}</td>'


def _table_row(row: FleetRow, rank: int) -> str:
    link = f'<a href="{href(f"rec/{row.name}.html")}">{esc(row.name)}</a>'
    t = row.triage
    attrs = f' data-name="{esc(row.name)}" data-rank="{rank}"'
    if t is None:
        cells = [f'<td class="l">{link}</td>', '<td class="l">?</td>', '<td class="l"></td>']
        cells += ['<td data-sort="-1"></td>'] * (3 + len(STATES) + len(KINDS) + 1)
        cells.append(f'<td class="l damage">DAMAGED: {esc(row.damage)}</td><td></td>')
        return f'<tr class="damaged"{attrs} data-damaged="1">{"".join(cells)}</tr>'
    cells = [
        f'<td class="l">{link}</td>',
        f'<td class="l">{esc(t.vehicle or "?")}</td>',
        f'<td class="l" data-sort="{t.start_ns}">{_utc(t.start_ns)}</td>',
        _num(round(t.duration_s, 3), f"{t.duration_s:.1f}"),
        _num(t.frames),
    ]
    cells += [_pct(t.states.get(s, 0), t.frames) for s in STATES]
    cells += [_num(t.events_by_kind.get(k, 0)) for k in KINDS]
    cells.append(_num(t.held_back, f"{t.held_back} / {t.brake_messages}"))
    cells.append(_num(t.disagreements))
    damage = f"DAMAGED: {row.damage}" if row.damage else ""
    cells.append(f'<td class="l damage">{esc(damage)}</td>')
    cells.append(f'<td class="l">{strip_svg(t.strip, width=240, label=row.name)}</td>')
    cls = ' class="damaged"' if row.damage else ""
    flag = ' data-damaged="1"' if row.damage else ' data-damaged="0"'
    return f"<tr{cls}{attrs}{flag}>{''.join(cells)}</tr>"


_HEADERS: list[tuple[str, bool]] = [
    ("recording", True),
    ("vehicle", True),
    ("start (UTC)", True),
    ("duration s", False),
    ("frames", False),
    *[(f"{s} %", False) for s in STATES],
    *[(_SHORT[k], False) for k in KINDS],
    ("brakes held back", False),
    ("CAN/camera disagreements", False),
    ("damage", True),
    ("states over time", True),
]


def _plots(rows: Sequence[FleetRow]) -> str:
    triages = [r.triage for r in rows if r.triage is not None]
    frames = sum(t.frames for t in triages)
    shares = {
        s: (sum(t.states.get(s, 0) for t in triages) / frames if frames else 0.0) for s in STATES
    }
    by_vehicle: dict[str, dict[str, int]] = {}
    for t in triages:
        counts = by_vehicle.setdefault(t.vehicle or "?", dict.fromkeys(STATES, 0))
        for s in STATES:
            counts[s] += t.states.get(s, 0)
    vehicle_bars = "".join(
        f'<tr><td class="l">{esc(v)}</td><td class="l">'
        f"{bar_chart({s: c[s] / max(sum(c.values()), 1) for s in STATES}, width=260, height=16)}"
        "</td></tr>"
        for v, c in sorted(by_vehicle.items())
    )
    events: dict[tuple[str, str], int] = {}
    hours: set[str] = set()
    for t in triages:
        for e in t.events:
            hour = str(e.get("start_utc", "??"))[:2]
            hours.add(hour)
            key = (t.vehicle or "?", hour)
            events[key] = events.get(key, 0) + 1
    hists = []
    for name, (width, bins) in HISTOGRAMS.items():
        summed: dict[str, list[int]] = {}
        for t in triages:
            for state, values in t.histograms.get(name, {}).items():
                acc = summed.setdefault(state, [0] * len(values))
                for i, c in enumerate(values):
                    acc[i] += c
        label = name.removesuffix("_px").replace("_", " ")
        hists.append(
            f'<div class="plot" id="plot-{esc(name)}"><h3>{esc(label)} (px) by state</h3>'
            f"{histogram(summed, width, width=300)}<div class='meta'>valid frames; each state "
            f"scaled to its peak;<br>the last bin holds {width * (bins - 1):g} px and over</div>"
            "</div>"
        )
    return (
        '<div class="plots">'
        f'<div class="plot" id="plot-shares"><h3>state shares across the fleet ({frames} frames)'
        f"</h3>{bar_chart(shares)}<table>{vehicle_bars}</table></div>"
        f'<div class="plot" id="plot-events"><h3>events per vehicle and hour</h3>'
        f"{heatmap(sorted(by_vehicle) or ['?'], sorted(hours), events)}</div>"
        f"{''.join(hists)}</div>"
    )


def _moments(ordered: Sequence[FleetRow], setup: Sequence[str] = ()) -> str:
    """The ``MOMENTS`` events to look at first: by kind, then by recording, worst first."""
    found = []
    for rank, row in enumerate(ordered):
        if row.triage is None:
            continue
        for i, e in enumerate(row.triage.events, start=1):
            kind = str(e["kind"])
            order = _PRIORITY.index(kind) if kind in _PRIORITY else len(_PRIORITY)
            found.append((order, rank, i, row.triage, e))
    found.sort(key=lambda f: f[:3])
    rows = []
    for _order, _rank, i, t, e in found[:MOMENTS]:
        kind = str(e["kind"])
        start_s, end_s = float(e["start_s"]), float(e["end_s"])
        cmd = view_command(t.path, start_s, end_s, t.profile, setup=setup)
        rows.append(
            f'<tr class="moment" data-name="{esc(t.name)}" data-kind="{esc(kind)}">'
            f'<td class="l"><a href="{href(f"rec/{t.name}.html")}#e{i}">{esc(t.name)} #{i}</a></td>'
            f'<td class="l">{esc(t.vehicle or "?")}</td>'
            f'<td class="l">{esc(_SHORT.get(kind, kind))}</td>'
            f'<td class="l">{esc(e["start_utc"])}</td>'
            f'<td data-sort="{start_s}">{_shown_s(e, "start_ns", t)}</td>'
            f'<td data-sort="{end_s - start_s}">{end_s - start_s:.2f}</td>'
            f'<td class="l"><code>{esc(cmd)}</code></td></tr>'
        )
    if not rows:
        return "<p>no events</p>"
    shown = f"the first {MOMENTS} of {len(found)}" if len(found) > MOMENTS else "all"
    headers = [
        ("event", True),
        ("vehicle", True),
        ("kind", True),
        ("time of day (UTC)", True),
        ("seconds into", False),
        ("lasting s", False),
        ("open it", True),
    ]
    note = (
        f"<p>{esc(shown)} events: the gate's held-back brakes first, then brakes at a "
        "standstill, disagreements, long unknown.</p>"
    )
    return note + table(headers, rows, css_id="moments")


def _figure_rows(event: Mapping[str, Any]) -> str:
    figures = event.get("figures") or {}
    th = event.get("thresholds") or {}
    pairs = [
        ("mean displacement", "mean_displacement_px", "mean"),
        ("spread (sigma)", "sigma_px", "sigma"),
        ("shake", "shake_px", "shake"),
        ("latest motion", "last_motion_px", "onset"),
        ("return gap", "return_gap_px", "return_margin"),
        ("full trajectories", "full_tracks", "min_tracks"),
    ]
    out = [
        f"<tr><td class='l'>state</td><td class='l' colspan='2'>{esc(figures.get('state', ''))}"
        f"{' (' + esc(figures['reason']) + ')' if figures.get('reason') else ''}</td></tr>"
    ]
    for label, key, bar in pairs:
        value = figures.get(key)
        limit = th.get(bar)
        if value is None:
            continue
        # Full trajectories are a floor (fewer is the flag); every other bar is a ceiling.
        over = bool(limit) and (value < limit if bar == "min_tracks" else value > limit)
        shown = f"{value:.3f}" if isinstance(value, float) else str(value)
        cls = ' class="over"' if over else ""
        limit_text = (
            "off" if not limit else (f"{limit:.3f}" if isinstance(limit, float) else str(limit))
        )
        out.append(
            f"<tr><td class='l'>{esc(label)}</td><td{cls} data-key='{esc(key)}'>{esc(shown)}</td>"
            f"<td>{esc(limit_text)}</td></tr>"
        )
    return (
        "<table class='figures'><tr><th class='l'>figure</th><th>value</th><th>threshold</th></tr>"
        + "".join(out)
        + "</table>"
    )


def _recording_page(
    row: FleetRow,
    cut_links: Mapping[int, str],
    cut_failures: Mapping[int, str],
    thumbs: Mapping[int, str],
    setup: Sequence[str] = (),
) -> str:
    t = row.triage
    back = '<p><a href="../index.html">&larr; fleet</a></p>'
    if t is None:
        body = (
            f"{back}<h1>{esc(row.name)}</h1><p class='damage'>DAMAGED: {esc(row.damage)}</p>"
            f"<p>{esc(row.path)}</p>"
        )
        return page(row.name, body)
    start = _utc(t.start_ns)
    when = f"starts {start} UTC" if start != "-" else "log times from 0 (no clock)"
    facts = (
        f"<p>{esc(t.path)}: vehicle {esc(t.vehicle or '?')}, camera {esc(t.camera or '?')}, "
        f"{when}, {t.duration_s:.1f} s, {t.frames} frames, profile "
        f"{esc(t.profile)}; {t.held_back} of {t.brake_messages} brake messages held back; "
        f"results digest <code>{esc(t.digest[:16])}</code></p>"
    )
    if row.damage:
        facts += f"<p class='damage'>DAMAGED: {esc(row.damage)}</p>"
    rows = []
    for i, e in enumerate(t.events, start=1):
        thumb = thumbs.get(i)
        img = (
            f'<img class="thumb" alt="frame {esc(e.get("frame", ""))}" src="{href("../" + thumb)}">'
            if thumb
            else "no image"
        )
        cmd = view_command(t.path, float(e["start_s"]), float(e["end_s"]), t.profile, setup=setup)
        cut = cut_links.get(i)
        cut_html = (
            f'<br><a class="cut" href="{href(cut)}">{esc(Path(cut).name)}</a>'
            if cut
            else (f"<br>cut failed: {esc(cut_failures[i])}" if i in cut_failures else "")
        )
        kind = str(e["kind"])
        start_s = float(e["start_s"])
        rows.append(
            f'<tr class="event" id="e{i}" data-kind="{esc(kind)}" data-start-ns="{e["start_ns"]}" '
            f'data-end-ns="{e["end_ns"]}"><td>{i}</td>'
            f'<td class="l">{esc(_SHORT.get(kind, kind))}</td>'
            f'<td class="l">{esc(e["start_utc"])} - {esc(e["end_utc"])}</td>'
            f'<td data-sort="{start_s}">{_shown_s(e, "start_ns", t)} - {_shown_s(e, "end_ns", t)}'
            "</td>"
            f"<td>{img}</td><td>{_figure_rows(e)}</td>"
            f'<td class="l"><code>{esc(cmd)}</code>{cut_html}<br>'
            f'<span class="meta">{esc(e.get("summary", ""))}</span></td></tr>'
        )
    events = (
        table(
            [
                ("#", False),
                ("event", True),
                ("time of day (UTC)", True),
                ("seconds into", False),
                ("frame", False),
                ("detector figures at the event", False),
                ("open it", True),
            ],
            rows,
            css_id="events",
        )
        if rows
        else "<p>no events</p>"
    )
    body = (
        f"{back}<h1>{esc(t.name)}</h1>{facts}{legend()}"
        f"{strip_svg(t.strip, width=720, height=22, label=t.name)}"
        f"<h2>{len(t.events)} events</h2>{events}"
    )
    return page(t.name, body)


def write_fleet_report(
    batch_dir: Path,
    report_dir: Path,
    *,
    cuts: bool = False,
    config: DetectorConfig | None = None,
    pad_s: float = CUT_PAD_S,
    on_cut: Callable[[str], None] | None = None,
    gate_config: GateConfig | None = None,
    setup: Sequence[str] = (),
) -> FleetReport:
    """Write the report of the batch in ``batch_dir`` to ``report_dir`` (see the module).

    ``cuts`` writes each event's ``.rrd`` (``pad_s`` either side) to ``report_dir/cuts``
    with ``config`` (the batch's; that costs a replay of each cut's window); a cut that
    fails is said on the page and in ``cut_errors``, and the report is still written.
    ``on_cut`` sees each recording's name before its cuts are written. ``setup``: the
    options the batch was configured with, carried by every ``view`` command shown.
    """
    rows = read_batch(batch_dir)
    ordered = sorted(rows, key=lambda r: (tuple(-v for v in r.severity()), r.name))
    try:
        (report_dir / "rec").mkdir(parents=True, exist_ok=True)
        (report_dir / "thumbs").mkdir(exist_ok=True)
    except OSError as err:
        raise ZsdError(f"{report_dir}: cannot create: {err.strerror or err}") from err
    written_cuts: list[Path] = []
    cut_errors: list[str] = []
    pages = []
    for row in ordered:
        links: dict[int, str] = {}
        failures: dict[int, str] = {}
        if cuts and row.triage is not None and row.triage.events:
            if on_cut is not None:
                on_cut(row.name)
            made, failed = _write_cuts(row.triage, report_dir / "cuts", config, pad_s, gate_config)
            for i, path in made.items():
                links[i] = f"../cuts/{path.name}"
                written_cuts.append(path)
            failures.update(failed)
            cut_errors += list(failed.values())
        target = report_dir / "rec" / f"{row.name}.html"
        # Pages and images are plain writes: the index, written last and atomically, is
        # what makes the report whole (a thousand fsyncs would cost more than the report).
        try:
            thumbs = _write_thumbnails(row, report_dir)
            target.write_text(
                _recording_page(row, links, failures, thumbs, setup), encoding="utf-8"
            )
        except OSError as err:
            raise ZsdError(f"{target}: cannot write: {err.strerror or err}") from err
        pages.append(target)
    damaged = sum(1 for r in ordered if r.damage)
    events = sum(len(r.triage.events) for r in ordered if r.triage is not None)
    held = sum(r.triage.held_back for r in ordered if r.triage is not None)
    profiles = sorted({r.triage.profile for r in ordered if r.triage is not None})
    body = (
        f"<h1>Fleet triage: {len(ordered)} recordings</h1>"
        f'<p id="totals" data-recordings="{len(ordered)}" data-damaged="{damaged}" '
        f'data-events="{events}" data-held-back="{held}">{len(ordered)} recordings '
        f"({damaged} damaged), {events} events, {held} brake messages held back; profile "
        f"{esc(', '.join(profiles) or '?')}; from {esc(batch_dir)}. Worst first: damaged, "
        "then brakes held back, disagreements, brakes at standstill, unknown share. Click a "
        "column to sort.</p>"
        f"{legend()}{_plots(ordered)}<h2>Moments worth a look</h2>{_moments(ordered, setup)}"
        "<h2>Recordings</h2>"
        f"{table(_HEADERS, [_table_row(r, i) for i, r in enumerate(ordered, 1)], css_id='fleet')}"
    )
    index = report_dir / INDEX_NAME
    try:
        write_text(index, page("Fleet triage", body))
    except OSError as err:
        raise ZsdError(f"{index}: cannot write: {err.strerror or err}") from err
    return FleetReport(
        index,
        tuple(pages),
        tuple(ordered),
        tuple(written_cuts),
        tuple(cut_errors),
        tuple(unlisted_triage(batch_dir, rows)),
    )


def _write_thumbnails(row: FleetRow, report_dir: Path) -> dict[int, str]:
    """Each event's thumbnail as ``thumbs/NAME.eventNN.jpg``: event number -> relative path.

    Files, not data URIs: base64 would add a third to the largest part of the report.
    """
    out: dict[int, str] = {}
    if row.triage is None:
        return out
    for i, e in enumerate(row.triage.events, start=1):
        data = e.get("thumbnail_jpeg")
        if not data:
            continue
        try:
            jpeg = base64.b64decode(str(data), validate=True)
        except ValueError:  # binascii.Error too
            continue  # a damaged thumbnail is left out, the event is still listed
        rel = f"thumbs/{row.name}.event{i:02d}.jpg"
        (report_dir / rel).write_bytes(jpeg)
        out[i] = rel
    return out


def _write_cuts(
    triage: Triage,
    outdir: Path,
    config: DetectorConfig | None,
    pad_s: float,
    gate_config: GateConfig | None,
) -> tuple[dict[int, Path], dict[int, str]]:
    from zsd_replay.config import load_profile
    from zsd_replay.report.cuts import write_cut
    from zsd_replay.sources.inputs import open_input

    cfg = config or load_profile(triage.profile if triage.profile in PROFILES else "default")
    made: dict[int, Path] = {}
    failed: dict[int, str] = {}
    try:
        with open_input(Path(triage.path)) as reader:
            for i, e in enumerate(triage.events, start=1):
                start, end = cut_window(
                    int(e["start_ns"]), int(e["end_ns"]), triage.start_ns, pad_s
                )
                path = outdir / cut_name(triage.name, i, str(e["kind"]))
                try:
                    made[i] = write_cut(reader, cfg, start, end, path, gate_config=gate_config)
                except ZsdError as err:
                    failed[i] = str(err)
    except (ZsdError, OSError) as err:
        # The reader's errors name the file already ("P: P: no such file" before)
        said = str(err) if str(err).startswith(triage.path) else f"{triage.path}: {err}"
        for i in range(1, len(triage.events) + 1):
            failed.setdefault(i, said)
    return made, failed
