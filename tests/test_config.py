"""Configuration: the shipped profiles, one-line errors for bad values, round trips."""

from __future__ import annotations

import dataclasses

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from zsd_replay.config import (
    PROFILES,
    DetectorConfig,
    config_digest,
    config_to_toml,
    load_config,
    load_profile,
    parse_config,
    profile_path,
)
from zsd_replay.errors import ConfigError


def test_paper_profile_has_the_papers_numbers():
    cfg = load_profile("paper")
    assert cfg.name == "paper"
    assert cfg.enhance.clahe_grid == (8, 8)
    roi = cfg.roi.profiles[cfg.roi.default_profile]
    assert (roi.top, roi.bottom, roi.left, roi.right) == (0.05, 0.90, 0.15, 0.86)
    assert cfg.features.max_features == 1000
    assert cfg.features.contrast_threshold == 0.04
    assert cfg.features.edge_threshold == 15.0
    assert cfg.matching.knn_k == 2
    assert cfg.tracks.window == 5
    assert cfg.tracks.max_missed == 2
    assert cfg.tracks.gate_px == 1.0
    assert cfg.decision.mean_threshold_px == 2.05
    assert cfg.decision.sigma_threshold_px == 0.23
    assert cfg.decision.statistics == "paper"
    assert cfg.decision.shake_threshold_px == 0.0


@pytest.mark.parametrize("name", PROFILES)
def test_every_profile_lists_every_parameter(name):
    """A shipped profile spells out every key, so none silently takes a code default."""
    import tomllib

    table = tomllib.loads(profile_path(name).read_text())
    for section in ("enhance", "features", "matching", "tracks", "decision", "flow"):
        cls = type(getattr(DetectorConfig(), section))
        assert set(table[section]) == {f.name for f in dataclasses.fields(cls)}, section


def test_profiles_differ_and_digest_stably():
    paper, default = load_profile("paper"), load_profile("default")
    assert config_digest(paper) != config_digest(default)
    assert config_digest(paper) == config_digest(load_profile("paper"))


@pytest.mark.parametrize("name", PROFILES)
def test_toml_round_trip(name):
    cfg = load_profile(name)
    assert parse_config(config_to_toml(cfg)) == cfg


BAD = [
    ("[decision]\nmean_threshold_px = -1.0", "decision.mean_threshold_px = -1.0", "[0, 16]"),
    ("[decision]\nsigma_threshold_px = -0.1", "decision.sigma_threshold_px = -0.1", "[0"),
    ("[roi.profiles.default]\ntop = 1.5", "roi.profiles.default.top = 1.5", "[0, 1]"),
    ("[roi.profiles.default]\nleft = -0.2", "roi.profiles.default.left = -0.2", "[0, 1]"),
    ("[roi.profiles.default]\ntop = 0.9\nbottom = 0.1", "top = 0.9 must be less than bottom", ""),
    ("[roi.profiles.default]\nleft = 0.8\nright = 0.2", "left = 0.8 must be less than right", ""),
    ("[tracks]\nwindwo = 5", "tracks.windwo: unknown key", "window"),
    ("colour = 1", "colour: unknown key", "decision"),
    ("[tracks]\nwindow = 'five'", "tracks.window = 'five'", "an integer"),
    ("[tracks]\nwindow = 5.5", "tracks.window = 5.5", "an integer"),
    ("[features]\nadaptive = 1", "features.adaptive = 1", "true or false"),
    ("[matching]\nmodel = 'fundamental'", "matching.model = 'fundamental'", "homography"),
    ("[enhance]\nclahe_grid = [8]", "enhance.clahe_grid = [8]", "2 values"),
    ("[roi]\ndefault_profile = 'nope'", "roi.default_profile = 'nope'", "no such profile"),
    ("[[roi.rules]]\nprofile = 'nope'", "roi.rules[0].profile = 'nope'", "no such profile"),
    ("[[roi.rules]]\nspeed_max_kmh = 3.0", "roi.rules[0].profile: missing", ""),
    (
        "[decision]\nreturn_history = 8\nreturn_recent = 8",
        "decision.return_recent = 8 must be less than decision.return_history = 8",
        "",
    ),
    ("[decision\n", "not valid TOML", ""),
]


@pytest.mark.parametrize(("text", "names", "allowed"), BAD)
def test_bad_values_are_rejected_in_one_line_naming_key_and_value(text, names, allowed):
    with pytest.raises(ConfigError) as info:
        parse_config(text, source="my.toml")
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith("my.toml: ")
    assert names in msg
    assert allowed in msg


def test_missing_file_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match="cannot read"):
        load_config(tmp_path / "none.toml")


def test_unknown_profile_is_a_config_error():
    with pytest.raises(ConfigError, match="unknown"):
        load_profile("fast")


@settings(max_examples=60, deadline=None)
@given(
    mean=st.floats(0.0, 16.0, allow_nan=False),
    sigma=st.floats(0.0, 5.0, allow_nan=False),
    window=st.integers(2, 100),
    top=st.floats(0.0, 0.49),
    bottom=st.floats(0.5, 1.0),
)
def test_any_valid_config_round_trips(mean, sigma, window, top, bottom):
    text = (
        f"[decision]\nmean_threshold_px = {mean!r}\nsigma_threshold_px = {sigma!r}\n"
        f"[tracks]\nwindow = {window}\n[roi.profiles.default]\ntop = {top!r}\n"
        f"bottom = {bottom!r}\n"
    )
    cfg = parse_config(text)
    assert cfg.decision.mean_threshold_px == mean
    assert cfg.tracks.window == window
    assert parse_config(config_to_toml(cfg)) == cfg
