"""Figures per camera mount, per confounder and per set (development or held out).

A figure over a whole set can hide a mount or a confounder that fails: each group is scored
on its own, with the same conventions as the whole (warm-up left out, F1 of decided frames
beside F1 with ``unknown`` as a miss, the unsafe rate by speed band, below 0.3 km/h too).

A recording's mount and set come from its simulator truth attachment (``synth_truth.json``):
a clip without one (a real drive, an import) is ``recorded``; a held-out clip says so
(``synth-set --held-out``, seeds 1,000,000 and up).
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from zsd_replay.evaluation.metrics import EvalScores, LabelledResult, score
from zsd_replay.recording.reader import RecordingReader

__all__ = [
    "DEVELOPMENT",
    "HELD_OUT",
    "RecordingTags",
    "group_scores",
    "held_out_only",
    "read_tags",
]

HELD_OUT = "held out"
DEVELOPMENT = "development"
_TRUTH = "synth_truth.json"  # zsd_replay.synth.record.TRUTH_ATTACHMENT (no import upward)


@dataclass(frozen=True, slots=True)
class RecordingTags:
    """What a recording is, for grouping: its camera mount and whether it is held out."""

    mount: str = "recorded"
    held_out: bool = False

    @property
    def set_name(self) -> str:
        """``held out`` or ``development``."""
        return HELD_OUT if self.held_out else DEVELOPMENT


def read_tags(reader: RecordingReader) -> RecordingTags:
    """The mount and set of a recording, from its simulator truth (``recorded`` without)."""
    names = {a.name for a in reader.attachments()}
    if _TRUTH not in names:
        return RecordingTags()
    try:
        body = json.loads(reader.attachment_data(_TRUTH))
    except (ValueError, UnicodeDecodeError):
        return RecordingTags()
    if not isinstance(body, dict):
        return RecordingTags()
    # Blind-spot clips were written before mounts existed and carry no "mount" key.
    mount = body.get("mount", "blind_spot")
    return RecordingTags(mount=str(mount), held_out=bool(body.get("held_out", False)))


def group_scores(
    items: Sequence[tuple[LabelledResult, RecordingTags]], *, fps: float = 25.0, cores: int = 1
) -> dict[str, EvalScores]:
    """Scores per group: ``mount M``, ``confounder C`` (frames it acts on), ``set S``.

    ``confounder none`` is the frames with no confounder at all.
    """
    groups: dict[str, list[LabelledResult]] = {}

    def add(name: str, item: LabelledResult) -> None:
        groups.setdefault(name, []).append(item)

    for item, tags in items:
        add(f"mount {tags.mount}", item)
        add(f"set {tags.set_name}", item)
        for c in item.confounders or ("none",):
            add(f"confounder {c}", item)
    return {name: score(members, fps=fps, cores=cores) for name, members in sorted(groups.items())}


def held_out_only(tags: Iterable[RecordingTags]) -> bool:
    """Whether every recording scored is held out (the figures are then the held-out ones)."""
    seen = list(tags)
    return bool(seen) and all(t.held_out for t in seen)
