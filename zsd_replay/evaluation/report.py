"""Tables laid out like the paper's (tables 3, 4 and 5), confusion matrix pictures, Markdown."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from zsd_replay.atomic import write_bytes, write_text
from zsd_replay.errors import ZsdError
from zsd_replay.evaluation.gate import GateCounts
from zsd_replay.evaluation.metrics import ClassScores, Confusion, EvalScores
from zsd_replay.evaluation.run import EvalRun

__all__ = ["PAPER", "confusion_png", "format_tables", "write_report"]

PAPER = {
    "three_class": {
        "static": (0.652, 0.736, 0.691),
        "vibration": (0.693, 0.697, 0.695),
        "moving": (1.000, 0.965, 0.982),
    },
    "two_class": {"unmoving": (0.941, 0.9997, 0.969), "moving": (None, None, 0.982)},
    "latency": {"704x576": (14.2, 1.3, 9.8), "1280x720": (22.7, 2.1, 14.3)},
}
"""The paper's published figures (its tables 3, 4 and 5), to print beside ours."""


def _f(v: float | None) -> str:
    return "   -  " if v is None else f"{v:6.3f}"


def _class_table(title: str, key: str, run: EvalRun) -> list[str]:
    names = list(run.scores)
    head = (
        f"| {'class':<10} | "
        + " | ".join(f"{n} P | {n} R | {n} F1" for n in [*names, "published"])
        + " |"
    )
    lines = [f"**{title}**", "", head, "|" + "---|" * (1 + 3 * (len(names) + 1))]
    classes = list(next(iter(run.scores.values())).__getattribute__(key)) if run.scores else []
    for c in classes:
        cells = []
        for n in names:
            s = getattr(run.scores[n], key)[c]
            # 0/0 is no score: "-", as the group tables print it, not a 0.000 that reads as
            # the detector failing a class the set does not hold (audit)
            cells += [
                _f(s.precision if s.predicted else None),
                _f(s.recall if s.support else None),
                _f(s.f1 if s.support or s.predicted else None),
            ]
        paper = PAPER.get(key, {}).get(c, (None, None, None))  # type: ignore[attr-defined]
        cells += [_f(v) for v in paper]
        lines.append(f"| {c:<10} | " + " | ".join(cells) + " |")
    return lines


def _confusion_table(name: str, c: Confusion) -> list[str]:
    lines = [
        f"confusion ({name}), true \\ predicted:",
        "",
        "| true | " + " | ".join(c.cols) + " |",
        "|" + "---|" * (len(c.cols) + 1),
    ]
    for row, counts in zip(c.rows, c.counts, strict=True):
        lines.append(f"| {row} | " + " | ".join(str(v) for v in counts) + " |")
    return lines


def _other_table(run: EvalRun) -> list[str]:
    names = list(run.scores)
    lines = [
        "**Unknown and unsafe rates**",
        "",
        "| figure | " + " | ".join(names) + " |",
        "|" + "---|" * (len(names) + 1),
    ]

    def row(label: str, fn: object) -> None:
        vals = [fn(run.scores[n]) for n in names]  # type: ignore[operator]
        lines.append(f"| {label} | " + " | ".join(vals) + " |")

    row("frames scored (warm-up left out)", lambda s: str(s.frames))
    row("unknown, all frames", lambda s: f"{100 * s.unknown_rate:.2f} %")
    row("unknown, textured scenes", lambda s: f"{100 * s.unknown_rate_textured:.2f} %")
    row(
        "unsafe (moving called unmoving), >= 0.3 km/h",
        lambda s: f"{100 * s.unsafe_rate(0.3):.3f} %",
    )
    # Every profile's bands: "speed not labelled" is there only where a frame after the
    # warm-up lacks its speed, and warm-up is the profile's own (a KeyError; review)
    bands = list(dict.fromkeys(b for s in run.scores.values() for b in s.unsafe_by_band))
    for band in bands:
        row(f"unsafe at {band} km/h", lambda s, b=band: _band(s, b))
    return lines


def _band(s: EvalScores, band: str) -> str:
    bad, total = s.unsafe_by_band.get(band, (0, 0))
    return f"{bad}/{total}" + (f" ({100 * bad / total:.2f} %)" if total else "")


def _latency_table(run: EvalRun) -> list[str]:
    lines = [
        "**Latency (total per frame, this machine)**",
        "",
        "| profile | resolution | mean ms | std | p50 | p95 | p99 | CPU % at 25 fps |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, s in run.scores.items():
        for f in s.latency:
            lines.append(
                f"| {name} | {f.width}x{f.height} | {f.mean_ms:.1f} | {f.std_ms:.1f} | "
                f"{f.p50_ms:.1f} | {f.p95_ms:.1f} | {f.p99_ms:.1f} | {f.cpu_percent:.1f} |"
            )
    for res, (mean, std, cpu) in PAPER["latency"].items():  # type: ignore[attr-defined]
        lines.append(f"| paper (Jetson AGX Xavier) | {res} | {mean} | {std} | - | - | - | {cpu} |")
    return lines


def _gate_table(run: EvalRun) -> list[str]:
    """Brake messages held back while truly moving (harm) and at standstill (benefit)."""
    if not run.gate:
        return []
    names = list(run.gate)
    lines = [
        "### The AEB gate: brake messages held back (held / messages)",
        "",
        "| truth | " + " | ".join(names) + " |",
        "|---|" + "---|" * len(names),
    ]

    def cell(held: int, messages: int) -> str:
        return f"{held} / {messages}"

    gate_bands = dict.fromkeys(b for g in run.gate.values() for b in g.moving_by_band)
    for band in gate_bands:
        counts = [g.moving_by_band.get(band, GateCounts()) for g in run.gate.values()]
        cells = [cell(c.held, c.messages) for c in counts]
        lines.append(f"| moving {band} km/h | " + " | ".join(cells) + " |")
    cells = [cell(g.standing.held, g.standing.messages) for g in run.gate.values()]
    lines.append("| standing (benefit) | " + " | ".join(cells) + " |")
    sound = [g.standing_no_fault for g in run.gate.values()]
    cells = [cell(c.held, c.messages) for c in sound]
    lines.append("| standing, no fault on the frame | " + " | ".join(cells) + " |")
    groups = sorted({k for g in run.gate.values() for k in g.by_group})
    for group in groups:
        row = []
        for g in run.gate.values():
            m, st = g.by_group.get(group, (None, None))
            row.append(
                "-"
                if m is None or st is None
                else f"moving {cell(m.held, m.messages)}, standing {cell(st.held, st.messages)}"
            )
        lines.append(f"| {group} | " + " | ".join(row) + " |")
    return lines


def _unsafe_cell(s: EvalScores, *, low: bool) -> str:
    """Moving frames called standing, at or above 0.3 km/h (or below it with ``low``)."""
    bad = total = 0
    for band, (b, n) in s.unsafe_by_band.items():
        if band.startswith("0-") == low:
            bad, total = bad + b, total + n
    return f"{bad}/{total}" + (f" ({100 * bad / total:.2f} %)" if total else "")


def _f1s(scores: dict[str, ClassScores]) -> str:
    """F1 per class, ``-`` for a class with no true frame in the group."""
    return " / ".join(f"{v.f1:.3f}" if v.support else "-" for v in scores.values())


def _group_tables(run: EvalRun) -> list[str]:
    """Per profile, one row per mount, confounder and set: a set's figure cannot hide them."""
    if not any(run.groups.values()):
        return []
    lines = [
        "### By camera mount, confounder and set",
        "",
        "F1 of decided frames, then with unknown counted as a miss (2 classes: unmoving / "
        "moving; 3 classes: static / vibration / moving); unsafe: truly moving frames called "
        "static or vibration.",
    ]
    for name, groups in run.groups.items():
        lines += [
            "",
            f"**{name}**",
            "",
            "| group | frames | 2-class F1 | 2-class F1, unknown a miss | 3-class F1 | "
            "unknown | unsafe >= 0.3 km/h | unsafe < 0.3 km/h |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for group, s in groups.items():
            two = _f1s(s.two_class)
            strict = _f1s(s.two_class_strict)
            three = _f1s(s.three_class)
            lines.append(
                f"| {group} | {s.frames} | {two} | {strict} | {three} | "
                f"{100 * s.unknown_rate:.1f} % | {_unsafe_cell(s, low=False)} | "
                f"{_unsafe_cell(s, low=True)} |"
            )
    return lines


def _set_banner(run: EvalRun) -> list[str]:
    """Say which set the figures are on: held out, development, or both (then per set)."""
    if not run.tags:
        return []
    sets = {t.set_name for t in run.tags.values()}
    if run.held_out:
        return [
            "**HELD OUT**: every recording is from the held-out seeds (1,000,000 and up). "
            "Look at these figures only after a rule change is chosen, never while choosing."
        ]
    if len(sets) > 1:
        return [
            "**Mixed set**: held-out and development recordings together; the figures per "
            "set are in the group table (`set held out`, `set development`)."
        ]
    return ["Development set (seeds under 1,000,000)."]


def format_tables(run: EvalRun) -> str:
    """Every table of an evaluation as Markdown text (readable on a terminal too)."""
    parts = [
        _set_banner(run),
        _class_table("Three classes (paper table 3)", "three_class", run),
        _class_table("Two classes (paper table 4)", "two_class", run),
        _class_table("Three classes, unknown counted as a miss", "three_class_strict", run),
        _class_table("Two classes, unknown counted as a miss", "two_class_strict", run),
        _other_table(run),
        _latency_table(run),
        _gate_table(run),
        _group_tables(run),
    ]
    parts = [p for p in parts if p]
    for name, s in run.scores.items():
        parts.append(_confusion_table(f"{name}, 3 classes", s.confusion3))
    return "\n\n".join("\n".join(p) for p in parts)


def confusion_png(c: Confusion, title: str) -> bytes:
    """A confusion matrix drawn as a PNG: cells shaded by row share, with counts."""
    cell, left, top = 110, 120, 70
    h = top + cell * len(c.rows) + 20
    w = left + cell * len(c.cols) + 20
    img = np.full((h, w, 3), 255, np.uint8)
    font = cv2.FONT_HERSHEY_SIMPLEX
    cv2.putText(img, title, (10, 25), font, 0.6, (0, 0, 0), 1, cv2.LINE_AA)
    for j, col in enumerate(c.cols):
        cv2.putText(
            img, col[:9], (left + j * cell + 8, top - 10), font, 0.5, (0, 0, 0), 1, cv2.LINE_AA
        )
    for i, (row, counts) in enumerate(zip(c.rows, c.counts, strict=True)):
        total = max(sum(counts), 1)
        cv2.putText(
            img, row[:9], (8, top + i * cell + cell // 2), font, 0.5, (0, 0, 0), 1, cv2.LINE_AA
        )
        for j, v in enumerate(counts):
            share = v / total
            shade = int(255 - 200 * share)
            x0, y0 = left + j * cell, top + i * cell
            cv2.rectangle(img, (x0, y0), (x0 + cell - 2, y0 + cell - 2), (255, shade, shade), -1)
            color = (255, 255, 255) if share > 0.6 else (0, 0, 0)
            cv2.putText(img, str(v), (x0 + 10, y0 + cell // 2), font, 0.6, color, 1, cv2.LINE_AA)
            cv2.putText(
                img,
                f"{100 * share:.1f}%",
                (x0 + 10, y0 + cell // 2 + 22),
                font,
                0.45,
                color,
                1,
                cv2.LINE_AA,
            )
    ok, png = cv2.imencode(".png", img)
    if not ok:  # pragma: no cover - OpenCV always encodes PNG
        raise RuntimeError("PNG encoding failed")
    return png.tobytes()


def write_report(run: EvalRun, directory: Path) -> Path:
    """Write ``report.md`` with the tables and a confusion PNG per profile; its path."""
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ZsdError(f"{directory}: cannot create: {err.strerror or err}") from err
    lines = ["# Evaluation", "", f"Recordings: {len(run.recordings)}"]
    if run.unlabelled:
        lines.append(f"Without labels (left out): {', '.join(run.unlabelled)}")
    lines += ["", format_tables(run), ""]
    for name, s in run.scores.items():
        for key, c in (("3class", s.confusion3), ("2class", s.confusion2)):
            png = directory / f"confusion_{name}_{key}.png"
            write_bytes(png, confusion_png(c, f"{name}: {key}, true (rows) x predicted"))
            lines.append(f"![{name} {key}]({png.name})")
    out = directory / "report.md"
    write_text(out, "\n".join(lines) + "\n")
    return out
