from __future__ import annotations

import pytest

from zsd_replay.errors import ConfigError
from zsd_replay.synth import ClipSpec, Confounder, benchmark_set, generate, generate_clip
from zsd_replay.synth.confounders import CLASSIC_CONFOUNDERS
from zsd_replay.synth.scenarios import CLASSIC_SCENARIOS


def test_benchmark_covers_every_scenario_and_confounder() -> None:
    specs = benchmark_set(seconds=3.0, size=(704, 576))
    assert 24 <= len(specs) <= 60
    # The benchmark set stays as it was: the world's scenarios and confounders have their set.
    assert {s.scenario for s in specs} == set(CLASSIC_SCENARIOS)
    assert {c for s in specs for c in s.confounders} == set(CLASSIC_CONFOUNDERS)
    assert len(benchmark_set()) == 43
    assert all(s.seconds == 3.0 and s.size == (704, 576) for s in specs)
    assert len({s.name for s in specs}) == len(specs)  # ids are unique


def test_generate_clip_matches_generate() -> None:
    spec = ClipSpec("creep", seed=3, seconds=0.4, size=(96, 80), confounders=(Confounder.OSD,))
    a = generate_clip(spec)
    b = generate("creep", seed=3, seconds=0.4, size=(96, 80), confounders=["osd"])
    assert a.spec == b.spec
    assert a.labels == b.labels and a.signals == b.signals
    assert [f.image.tobytes() for f in a.frames()] == [f.image.tobytes() for f in b.frames()]
    assert spec.name == "creep-s3-osd"


@pytest.mark.parametrize(
    ("kwargs", "key"),
    [
        ({"seconds": 0.0}, "seconds"),
        ({"fps": 0.0}, "fps"),
        ({"size": (8, 8)}, "size"),
        ({"seed": -1}, "seed"),
    ],
)
def test_bad_parameters_are_config_errors(kwargs: dict[str, object], key: str) -> None:
    with pytest.raises(ConfigError, match=key):
        generate("idle", **kwargs)  # type: ignore[arg-type]


def test_frame_index_out_of_range_is_a_config_error() -> None:
    rec = generate("idle", seconds=0.4, size=(64, 64))
    with pytest.raises(ConfigError, match="frame index"):
        rec.render(10)


def test_benchmark_idle_shake_spans_the_issue_range() -> None:
    """Idling swings the image 0.2-1.5 px: the default draws the low part, STRONG_SHAKE the top."""
    peaks = {}
    for spec in benchmark_set(seconds=3.0, seeds=(0, 1, 2)):
        if spec.scenario == "idle" and not spec.confounders:
            peaks[spec.name] = max(label.shake_px for label in generate_clip(spec).labels)
    strong = [v for k, v in peaks.items() if "shake" in k]
    default = [v for k, v in peaks.items() if "shake" not in k]
    assert len(strong) == len(default) == 3
    assert min(strong) >= 0.9 and max(strong) <= 1.6
    assert min(default) >= 0.15 and max(default) <= 0.7
