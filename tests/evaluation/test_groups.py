"""Figures per mount, confounder and set; the held-out set named as such."""

from __future__ import annotations

from pathlib import Path

from tests.factories import make_result
from zsd_replay.detector.result import MotionState
from zsd_replay.evaluation.groups import RecordingTags, group_scores, read_tags
from zsd_replay.evaluation.metrics import LabelledResult, score
from zsd_replay.evaluation.report import format_tables
from zsd_replay.evaluation.run import EvalRun
from zsd_replay.recording import RecordingReader
from zsd_replay.synth import ClipSpec
from zsd_replay.synth.clip import select_seeds
from zsd_replay.synth.confounders import Confounder
from zsd_replay.synth.mounts import Mount
from zsd_replay.synth.record import write_synth_file

S, M = MotionState.STATIC, MotionState.MOVING


def item(truth: MotionState, pred: MotionState, speed: float, *conf: str) -> LabelledResult:
    return LabelledResult(truth, speed, make_result(pred), size=(704, 576), confounders=conf)


def test_groups_score_each_mount_confounder_and_set_on_its_own() -> None:
    side = RecordingTags("side", held_out=True)
    blind = RecordingTags("blind_spot")
    items = [
        (item(S, S, 0.0, "traffic"), side),
        (item(S, M, 0.0, "traffic"), side),  # traffic read as the truck moving
        (item(M, S, 0.2, "traffic"), side),  # unsafe, below 0.3 km/h
        (item(M, M, 5.0), blind),
        (item(M, S, 1.0, "depth"), blind),  # unsafe at 1 km/h
    ]
    groups = group_scores(items)
    assert set(groups) == {
        "mount side",
        "mount blind_spot",
        "set held out",
        "set development",
        "confounder traffic",
        "confounder depth",
        "confounder none",
    }
    assert groups["mount side"].frames == 3
    assert groups["confounder traffic"].unsafe_by_band["0-0.3"] == (1, 1)
    assert groups["mount blind_spot"].unsafe_rate(0.3) == 0.5
    assert groups["set held out"].two_class["unmoving"].recall == 0.5
    assert groups["confounder none"].frames == 1


def test_tags_come_from_the_simulator_truth(tmp_path: Path) -> None:
    seed = select_seeds((3,), held_out=True)[0]
    spec = ClipSpec(
        "static",
        seed=seed,
        seconds=0.2,
        size=(64, 48),
        confounders=(Confounder.TRAFFIC,),
        mount=Mount.SIDE,
    )
    held = tmp_path / "held.mcap"
    write_synth_file(spec, held)
    dev = tmp_path / "dev.mcap"
    write_synth_file(ClipSpec("idle", seed=3, seconds=0.2, size=(64, 48)), dev)
    with held.open("rb") as f:
        assert read_tags(RecordingReader(f)) == RecordingTags("side", held_out=True)
    with dev.open("rb") as f:
        assert read_tags(RecordingReader(f)) == RecordingTags("blind_spot", held_out=False)


def test_a_held_out_evaluation_says_so_and_shows_the_groups() -> None:
    tags = RecordingTags("forward", held_out=True)
    items = [(item(M, M, 50.0, "traffic"), tags), (item(S, S, 0.0), tags)]
    run = EvalRun(recordings=["a.mcap"])
    run.tags = {"a.mcap": tags}
    run.scores = {"default": score(i for i, _ in items)}
    run.groups = {"default": group_scores(items)}
    text = format_tables(run)
    assert text.startswith("**HELD OUT**")
    assert "| mount forward | 2 |" in text
    assert run.to_json()["held_out"] is True
    run.tags["b.mcap"] = RecordingTags("forward")
    assert format_tables(run).startswith("**Mixed set**")
