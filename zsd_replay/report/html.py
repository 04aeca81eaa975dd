"""Plain HTML pieces of the reports: a page, sortable tables, state strips and small SVG plots.

Everything is a string template with ``html.escape``; CSS and the table sorter are inline,
so a report opens from disk with no server and no network. Nothing here reads the clock:
the same inputs give the same bytes.
"""

from __future__ import annotations

import html
import urllib.parse
from collections.abc import Iterable, Mapping, Sequence

from zsd_replay import __version__

__all__ = [
    "STATE_COLOURS",
    "bar_chart",
    "esc",
    "heatmap",
    "histogram",
    "href",
    "page",
    "strip_svg",
]

STATE_COLOURS = {
    "static": "#2b6cb0",
    "vibration": "#38a169",
    "moving": "#dd6b20",
    "unknown": "#a0aec0",
}
_CODES = {"s": "static", "v": "vibration", "m": "moving", "u": "unknown"}
GAP_COLOUR = "#ffffff"

_CSS = """
body{font:14px/1.4 system-ui,sans-serif;margin:1.5em;color:#1a202c;background:#fff}
h1{font-size:1.4em;margin:0 0 .3em}h2{font-size:1.15em;margin:1.2em 0 .4em}
table{border-collapse:collapse;margin:.4em 0}
th,td{border:1px solid #cbd5e0;padding:2px 6px;text-align:right;vertical-align:middle}
td{white-space:nowrap}td.damage,td .meta{white-space:normal}td.damage{max-width:26em}
th{background:#edf2f7;cursor:pointer;user-select:none;position:sticky;top:0}
td.l,th.l{text-align:left}tr.damaged td{background:#fed7d7}
tr.changed td{background:#fefcbf}code{font-size:12px;background:#f7fafc;padding:1px 3px}
.plots{display:flex;flex-wrap:wrap;gap:1.2em;align-items:flex-start}
.plot{border:1px solid #e2e8f0;padding:.4em}.plot h3{font-size:.95em;margin:0 0 .3em}
.legend span{display:inline-block;margin-right:1em}.legend i{display:inline-block;width:.9em;
height:.9em;margin-right:.3em;vertical-align:-.1em}.meta{color:#718096;font-size:12px}
.over{color:#c53030;font-weight:600}img.thumb{display:block}
.side{display:flex;gap:2em;flex-wrap:wrap}svg.strip rect{height:100%}
svg.strip{outline:1px solid #cbd5e0}
"""
_CSS += "".join(f"svg.strip .{code}{{fill:{STATE_COLOURS[s]}}}" for code, s in _CODES.items())
_CSS += f"svg.strip .g{{fill:{GAP_COLOUR}}}\n"

# Sorts a table by the clicked column: numbers by data-sort (else the text), again to reverse.
_SORT_JS = """
document.querySelectorAll('table.sortable').forEach(function(t){
 Array.from(t.tHead.rows[0].cells).forEach(function(th,i){th.addEventListener('click',function(){
  var b=t.tBodies[0],rows=Array.from(b.rows),d=th.dataset.dir==='asc'?-1:1;
  th.dataset.dir=d===1?'asc':'desc';
  function key(r){var c=r.cells[i],s=c.dataset.sort;return s!==undefined?parseFloat(s):
   c.textContent.trim().toLowerCase();}
  rows.sort(function(x,y){var a=key(x),c=key(y);return a<c?-d:a>c?d:0;});
  rows.forEach(function(r){b.appendChild(r);});});});});
"""


def esc(value: object) -> str:
    """``value`` as text escaped for HTML (quotes too, for attributes)."""
    return html.escape(str(value), quote=True)


def href(relative: str) -> str:
    """A relative path as a link target: percent-encoded (a name may hold ``#`` or spaces)."""
    return esc(urllib.parse.quote(relative))


def page(title: str, body: str) -> str:
    """A whole HTML document: inline CSS and the table sorter, one generator meta line."""
    return (
        "<!DOCTYPE html>\n"
        '<html lang="en"><head><meta charset="utf-8">'
        f'<meta name="generator" content="zsd-replay {esc(__version__)}">'
        f"<title>{esc(title)}</title><style>{_CSS}</style></head>\n"
        f"<body>\n{body}\n<script>{_SORT_JS}</script>\n</body></html>\n"
    )


def legend() -> str:
    """The state colours, as a one-line legend."""
    items = "".join(
        f'<span><i style="background:{c}"></i>{esc(s)}</span>' for s, c in STATE_COLOURS.items()
    )
    return f'<div class="legend">{items}</div>'


def strip_svg(strip: str, *, width: int = 240, height: int = 14, label: str = "") -> str:
    """A state strip (``replay.triage.state_strip`` letters) as an inline SVG of merged runs.

    Runs are coloured by class (``_CSS``), so a thousand strips stay small.
    """
    if not strip:
        return f'<svg class="strip" width="{width}" height="{height}"></svg>'
    scale = width / len(strip)
    rects = []
    i = 0
    while i < len(strip):
        j = i
        while j < len(strip) and strip[j] == strip[i]:
            j += 1
        code = strip[i] if strip[i] in _CODES else "g"
        rects.append(f'<rect x="{i * scale:.4g}" width="{(j - i) * scale:.4g}" class="{code}"/>')
        i = j
    title = f"<title>{esc(label)}</title>" if label else ""
    return (
        f'<svg class="strip" width="{width}" height="{height}" role="img" '
        f'data-strip="{esc(strip)}">{title}{"".join(rects)}</svg>'
    )


def bar_chart(shares: Mapping[str, float], *, width: int = 360, height: int = 26) -> str:
    """One stacked bar of state shares (fractions summing to 1), labelled in per cent."""
    x = 0.0
    parts = []
    for state, share in shares.items():
        w = share * width
        colour = STATE_COLOURS.get(state, GAP_COLOUR)
        parts.append(
            f'<rect x="{x:.1f}" width="{w:.1f}" height="{height}" fill="{colour}">'
            f"<title>{esc(state)} {share * 100:.1f} %</title></rect>"
        )
        if w > 34:
            parts.append(
                f'<text x="{x + w / 2:.1f}" y="{height / 2 + 4:.0f}" font-size="11" '
                f'text-anchor="middle" fill="#fff">{share * 100:.0f}%</text>'
            )
        x += w
    return f'<svg width="{width}" height="{height}" role="img">{"".join(parts)}</svg>'


def heatmap(
    rows: Sequence[str], columns: Sequence[str], counts: Mapping[tuple[str, str], int]
) -> str:
    """A table of counts (rows x columns) shaded by value: events per vehicle and hour."""
    top = max(counts.values(), default=0) or 1
    head = "".join(f"<th>{esc(c)}</th>" for c in columns)
    body = []
    for r in rows:
        cells = []
        for c in columns:
            n = counts.get((r, c), 0)
            alpha = 0.0 if n == 0 else 0.15 + 0.85 * n / top
            cells.append(
                f'<td data-sort="{n}" style="background:rgba(221,107,32,{alpha:.2f})">'
                f"{n or ''}</td>"
            )
        body.append(f'<tr><td class="l">{esc(r)}</td>{"".join(cells)}</tr>')
    return (
        f'<table class="heat"><thead><tr><th class="l">vehicle \\ hour (UTC)</th>{head}'
        f"</tr></thead><tbody>{''.join(body)}</tbody></table>"
    )


def histogram(
    counts: Mapping[str, Sequence[int]],
    bin_width: float,
    *,
    unit: str = "px",
    width: int = 360,
    height: int = 120,
) -> str:
    """Per-state distributions over the same bins, as outlined steps in the state colours.

    Each state is scaled to its own peak, so a rare state's shape shows beside a common one.
    """
    bins = max((len(v) for v in counts.values()), default=0)
    if bins == 0:
        return f'<svg width="{width}" height="{height}"></svg>'
    pad = 14
    plot_h = height - pad
    step = width / bins
    paths = []
    for state, values in counts.items():
        top = max(values, default=0)
        if top == 0:
            continue
        points = [f"M0,{plot_h}"]
        for i, v in enumerate(values):
            y = plot_h - (v / top) * (plot_h - 2)
            points.append(f"L{i * step:.1f},{y:.1f}L{(i + 1) * step:.1f},{y:.1f}")
        points.append(f"L{width},{plot_h}")
        colour = STATE_COLOURS.get(state, "#000")
        paths.append(
            f'<path d="{"".join(points)}" fill="{colour}" fill-opacity="0.25" '
            f'stroke="{colour}" stroke-width="1.5"><title>{esc(state)}: '
            f"{sum(values)} frames</title></path>"
        )
    ticks = []
    for i in range(0, bins + 1, max(1, bins // 4)):
        ticks.append(
            f'<text x="{min(i * step, width - 12):.1f}" y="{height - 2}" font-size="10">'
            f"{i * bin_width:g}</text>"
        )
    return (
        f'<svg width="{width}" height="{height}" role="img">'
        f'<rect width="{width}" height="{plot_h}" fill="#f7fafc"/>{"".join(paths)}'
        f"{''.join(ticks)}<title>{esc(unit)}</title></svg>"
    )


def table(
    headers: Sequence[tuple[str, bool]],
    rows: Iterable[str],
    *,
    sortable: bool = True,
    css_id: str = "",
) -> str:
    """A table: ``headers`` as (text, left-aligned), ``rows`` as ready ``<tr>`` strings."""
    head = "".join(
        f'<th class="l">{esc(h)}</th>' if left else f"<th>{esc(h)}</th>" for h, left in headers
    )
    ident = f' id="{esc(css_id)}"' if css_id else ""
    cls = ' class="sortable"' if sortable else ""
    return (
        f"<table{ident}{cls}><thead><tr>{head}</tr></thead><tbody>{''.join(rows)}</tbody></table>"
    )
