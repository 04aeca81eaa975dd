"""Evaluate profiles on labelled recordings: replay each, join the labels, score."""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from zsd_replay.config import DetectorConfig
from zsd_replay.errors import RecordingError
from zsd_replay.evaluation.gate import GateItem, GateScores, gate_items, score_gate
from zsd_replay.evaluation.groups import RecordingTags, group_scores, held_out_only, read_tags
from zsd_replay.evaluation.labels import join_labels, read_labels
from zsd_replay.evaluation.metrics import EvalScores, LabelledResult, score
from zsd_replay.evaluation.per_mount import PerMount
from zsd_replay.gate import GateConfig
from zsd_replay.recording.recover import require_whole_drive
from zsd_replay.replay import run_replay
from zsd_replay.sources.inputs import open_input

__all__ = ["EvalRun", "evaluate", "evaluate_recording", "recording_tags", "scenario_of"]


@dataclass(slots=True)
class EvalRun:
    """Scores per profile over the same recordings, and what was left out."""

    recordings: list[str] = field(default_factory=list)
    scores: dict[str, EvalScores] = field(default_factory=dict)
    unlabelled: list[str] = field(default_factory=list)
    gate: dict[str, GateScores] = field(default_factory=dict)
    # Per profile: scores per mount, confounder and set (see evaluation.groups).
    groups: dict[str, dict[str, EvalScores]] = field(default_factory=dict)
    tags: dict[str, RecordingTags] = field(default_factory=dict)

    @property
    def held_out(self) -> bool:
        """Whether every labelled recording is from the held-out set."""
        return held_out_only(self.tags.values())

    def to_json(self) -> dict[str, Any]:
        """The JSON form."""
        return {
            "recordings": self.recordings,
            "unlabelled": self.unlabelled,
            "held_out": self.held_out,
            "sets": {p: t.set_name for p, t in self.tags.items()},
            "mounts": {p: t.mount for p, t in self.tags.items()},
            "profiles": {name: s.to_json() for name, s in self.scores.items()},
            "gate": {name: g.to_json() for name, g in self.gate.items()},
            "groups": {
                name: {g: s.to_json() for g, s in groups.items()}
                for name, groups in self.groups.items()
            },
        }


def scenario_of(path: Path) -> str:
    """The scenario a recording shows: its name up to the seed (``stop_and_go-s1-osd``)."""
    return path.name.removesuffix(".mcap").split("-")[0]


def recording_tags(path: Path, *, topic_map: Path | None = None) -> RecordingTags:
    """The mount and set of the recording at ``path`` (``recorded`` when not simulated)."""
    try:
        with open_input(path, topic_map=topic_map) as reader:
            return read_tags(reader)
    except OSError as err:
        raise RecordingError(f"{path}: cannot read: {err.strerror or err}") from err


def evaluate_recording(
    path: Path,
    config: DetectorConfig,
    *,
    topic_map: Path | None = None,
    gate_config: GateConfig | None = None,
) -> tuple[list[LabelledResult], list[GateItem]]:
    """Replay one recording with ``config``: labelled frames and decided brake messages.

    Each labelled frame comes with its result, each brake message the gate decided with
    the truth at its time. ``gate_config``: the vehicle's gate (None: the default one).
    """
    try:
        with open_input(path, topic_map=topic_map) as reader:  # a ROS bag too
            # Scored on what is readable, a damaged recording would flatter the figures.
            require_whole_drive(reader, str(path))
            labels = read_labels(reader)
            if not labels:
                return [], []
            meta = reader.metadata()
            report = run_replay(reader, config, keep_results=True, gate_config=gate_config)
    except RecordingError as err:
        if str(err).startswith(f"{path}: "):
            raise  # open_input named it already
        raise RecordingError(f"{path}: {err}") from err
    except OSError as err:
        raise RecordingError(f"{path}: cannot read: {err.strerror or err}") from err
    size = (meta.width, meta.height) if meta is not None else (0, 0)
    decisions = report.gate.decisions if report.gate is not None else []
    return (
        join_labels(report.results, labels, size=size),
        gate_items(decisions, labels, scenario=scenario_of(path)),
    )


def evaluate(
    paths: Sequence[Path],
    configs: Sequence[DetectorConfig | PerMount],
    *,
    fps: float = 25.0,
    on_progress: Callable[[str, Path], None] | None = None,
    topic_map: Path | None = None,
) -> EvalRun:
    """Every profile over every recording, side by side; recordings without labels are noted.

    ``topic_map`` is the vehicle's ROS topic map, for recordings that are ROS bags. A
    :class:`PerMount` column runs each recording with the configuration of its mount.
    """
    run = EvalRun(recordings=[str(p) for p in paths])
    items: dict[str, list[LabelledResult]] = {c.name: [] for c in configs}
    tagged: dict[str, list[tuple[LabelledResult, RecordingTags]]] = {c.name: [] for c in configs}
    brakes: dict[str, list[GateItem]] = {c.name: [] for c in configs}
    for path in paths:
        for column in configs:
            if on_progress is not None:
                on_progress(column.name, path)
            if isinstance(column, PerMount):
                tags = run.tags.get(str(path))
                if tags is None:
                    tags = run.tags[str(path)] = recording_tags(path, topic_map=topic_map)
                cfg, gate_cfg = column.for_mount(tags.mount), column.gate_for(tags.mount)
            else:
                cfg, gate_cfg = column, None
            got, gated = evaluate_recording(path, cfg, topic_map=topic_map, gate_config=gate_cfg)
            if not got:
                if str(path) not in run.unlabelled:
                    run.unlabelled.append(str(path))
                continue
            tags = run.tags.get(str(path))
            if tags is None:
                tags = run.tags[str(path)] = recording_tags(path, topic_map=topic_map)
            items[column.name].extend(got)  # under the column's name, whichever config ran
            tagged[column.name].extend((item, tags) for item in got)
            brakes[column.name].extend(dataclasses.replace(g, mount=tags.mount) for g in gated)
    cores = os.cpu_count() or 1
    for name, labelled in items.items():
        run.scores[name] = score(labelled, fps=fps, cores=cores)
        run.gate[name] = score_gate(brakes[name])
        run.groups[name] = group_scores(tagged[name], fps=fps, cores=cores)
    return run
