"""Every detector threshold has a physical range: a value outside is refused in one line."""

from __future__ import annotations

import dataclasses
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from zsd_replay.config import DetectorConfig, parse_config
from zsd_replay.errors import ConfigError

SECTIONS = ("enhance", "features", "matching", "tracks", "decision", "health")


def _bounded() -> list[tuple[str, str, type, float, float]]:
    """(section, key, type, lo, hi) of every number with both ends of its range given."""
    out = []
    for section in SECTIONS:
        cls = type(getattr(DetectorConfig(), section))
        for f in dataclasses.fields(cls):
            lo, hi = f.metadata.get("lo"), f.metadata.get("hi")
            if lo is None or hi is None or f.type not in ("int", "float", "int | None"):
                continue
            tp = int if f.type.startswith("int") else float
            out.append((section, f.name, tp, float(lo), float(hi)))
    return out


BOUNDED = _bounded()
# Keys whose every value in range is fine alone (no check across keys touches them).
ALONE = [
    b
    for b in BOUNDED
    if b[0] in ("decision", "health")
    and b[1]
    not in (
        "return_recent",
        "return_history",
        "reference_width",
        "reference_fps",
        "calibrated_window",
    )
]


def _toml(section: str, key: str, value: float) -> str:
    text = repr(value)
    if isinstance(value, float) and math.isinf(value):
        text = "inf" if value > 0 else "-inf"
    return f"[{section}]\n{key} = {text}\n"


def test_the_thresholds_the_gate_relies_on_are_all_bounded():
    keys = {(s, k) for s, k, *_ in BOUNDED}
    for key in (
        "mean_threshold_px",
        "sigma_threshold_px",
        "shake_threshold_px",
        "stuck_px",
        "min_tracks",
        "return_margin",
        "return_recent",
    ):
        assert ("decision", key) in keys
    assert {k for s, k in keys if s == "health"} == {
        f.name for f in dataclasses.fields(type(DetectorConfig().health))
    }


@settings(max_examples=200, deadline=None)
@given(data=st.data())
def test_a_value_beyond_its_range_is_refused_in_one_line_naming_the_key(data):
    section, key, tp, lo, hi = data.draw(st.sampled_from(BOUNDED))
    if tp is int:
        value: float = data.draw(
            st.one_of(st.integers(int(hi) + 1, 10**12), st.integers(-(10**12), int(lo) - 1))
        )
    else:
        value = data.draw(
            st.one_of(
                st.floats(min_value=hi, exclude_min=True, allow_nan=False),
                st.floats(max_value=lo, exclude_max=True, allow_nan=False),
            )
        )
    with pytest.raises(ConfigError) as info:
        parse_config(_toml(section, key, value), source="x.toml")
    msg = str(info.value)
    assert "\n" not in msg
    assert f"{section}.{key} = " in msg


@settings(max_examples=200, deadline=None)
@given(data=st.data())
def test_a_value_inside_its_range_is_accepted(data):
    section, key, tp, lo, hi = data.draw(st.sampled_from(ALONE))
    value = data.draw(st.integers(int(lo), int(hi))) if tp is int else data.draw(st.floats(lo, hi))
    cfg = parse_config(_toml(section, key, value))
    assert getattr(getattr(cfg, section), key) == value


@pytest.mark.parametrize(
    ("text", "names"),
    [
        # The issue's: 1e308 px switched the detector off (22 moving frames of stop_and_go -> 0).
        ("[decision]\nmean_threshold_px = 1e308", "decision.mean_threshold_px = 1e+308"),
        ("[decision]\nmean_threshold_px = inf", "decision.mean_threshold_px = inf"),
        ("[decision]\nmean_threshold_px = nan", "decision.mean_threshold_px = nan"),
        ("[decision]\nreturn_margin = 100.0", "decision.return_margin = 100.0"),
        ("[decision]\nmin_tracks = 1", "decision.min_tracks = 1"),
        ("[decision]\nreference_width = 1", "decision.reference_width = 1: must be 0 (off) or"),
        ("[decision]\nreference_fps = 30000.0", "decision.reference_fps = 30000.0"),
        ("[decision]\nreference_fps = 1.0", "decision.reference_fps = 1.0: must be 0 (off) or"),
        ("[health]\nfrozen_share = 0.5", "health.frozen_share = 0.5"),
        ("[health]\nmax_gap_periods = 1000.0", "health.max_gap_periods = 1000.0"),
    ],
)
def test_values_that_would_switch_the_detector_or_a_health_check_off_are_refused(text, names):
    with pytest.raises(ConfigError) as info:
        parse_config(text, source="x.toml")
    assert names in str(info.value)
    assert "\n" not in str(info.value)
