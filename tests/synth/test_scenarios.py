from __future__ import annotations

import itertools

import numpy as np
import pytest

from zsd_replay.detector.result import MotionState
from zsd_replay.errors import ConfigError
from zsd_replay.synth import SCENARIOS, generate
from zsd_replay.synth.scenarios import BRAKE_MS2, GRID_HZ, KMH, LAUNCH_MS2, launch_reach_kmh

SIZE = (320, 256)


def states(name: str, seed: int = 0, seconds: float = 2.0) -> list[MotionState]:
    return [lab.state for lab in generate(name, seed=seed, seconds=seconds, size=SIZE).labels]


def test_every_scenario_is_registered() -> None:
    assert set(SCENARIOS) == {
        "static",
        "idle",
        "creep",
        "slow",
        "fast",
        "stop_and_go",
        "mixed",
        "highway",
    }


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_static_is_all_static_with_engine_off(seed: int) -> None:
    rec = generate("static", seed=seed, seconds=2.0, size=SIZE)
    assert {lab.state for lab in rec.labels} == {MotionState.STATIC}
    assert all(not lab.engine_on and lab.speed_kmh == 0.0 for lab in rec.labels)
    assert all(lab.shake_px == 0.0 and lab.ground_disp_5f_px == 0.0 for lab in rec.labels)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_idle_is_all_vibration(seed: int) -> None:
    rec = generate("idle", seed=seed, seconds=2.0, size=SIZE)
    assert {lab.state for lab in rec.labels} == {MotionState.VIBRATION}
    assert all(lab.engine_on and lab.speed_kmh == 0.0 for lab in rec.labels)
    assert max(lab.shake_px for lab in rec.labels) > 0.1


@pytest.mark.parametrize(("name", "lo", "hi"), [("creep", 0.1, 3.0), ("slow", 3.0, 15.0)])
@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_moving_scenarios_stay_in_their_speed_band(
    name: str, lo: float, hi: float, seed: int
) -> None:
    rec = generate(name, seed=seed, seconds=2.0, size=SIZE)
    assert {lab.state for lab in rec.labels} == {MotionState.MOVING}
    speeds = np.array([lab.speed_kmh for lab in rec.labels])
    assert speeds.min() >= lo and speeds.max() <= hi
    # The full-window displacement grows with speed: monotone in the travelled distance.
    full = [lab for lab in rec.labels if lab.frame_index >= 4]
    assert all(lab.ground_disp_5f_px > 0.0 for lab in full)


def test_creep_at_lowest_speed_moves_less_than_the_detector_threshold() -> None:
    # 0.1 km/h at 25 fps: the ground moves ~0.9 px over a 5-frame window at the ROI centre,
    # under the 2.05 px threshold: the label exposes this so evaluation can bin by it.
    rec = generate("creep", seed=0, seconds=1.0, size=(704, 576))
    travel_m = 0.1 / 3.6 * 4 / 25.0
    disp = rec.scene.ground_displacement_px(rec.scene.roi_center, travel_m)
    assert 0.3 < disp < 2.05


@pytest.mark.parametrize("seconds", [4.0, 10.0])
@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_no_scenario_speeds_up_or_slows_down_faster_than_a_truck(name: str, seconds: float) -> None:
    """Launches within 1.5 m/s^2 and stops within 2.5 m/s^2, short clips included (their
    phases are squeezed, not their physics)."""
    for seed in range(6):
        profile = SCENARIOS[name].profile(seconds, np.random.default_rng(seed))
        accel = np.diff(profile.speed_kmh) * KMH * GRID_HZ
        assert accel.max(initial=0.0) <= LAUNCH_MS2 * 1.001, (name, seed)
        assert -accel.min(initial=0.0) <= BRAKE_MS2 * 1.001, (name, seed)


def test_launch_reach_is_the_speed_a_raised_cosine_ramp_gets_to():
    # dv = 2 / pi x a x T: 1.5 m/s^2 for 1 s is 0.955 m/s, 3.44 km/h
    assert launch_reach_kmh(1.0) == pytest.approx(2 / np.pi * 1.5 * 3.6)
    assert launch_reach_kmh(0.0) == 0.0


@pytest.mark.parametrize(("seed", "seconds"), [(0, 6.0), (1, 6.0), (2, 6.0), (0, 4.0), (1, 4.0)])
def test_stop_and_go_has_transitions(seed: int, seconds: float) -> None:
    s = states("stop_and_go", seed=seed, seconds=seconds)
    assert s[0] is MotionState.STATIC
    assert {MotionState.STATIC, MotionState.MOVING, MotionState.VIBRATION} <= set(s)
    changes = sum(1 for a, b in itertools.pairwise(s) if a is not b)
    assert changes >= 3


@pytest.mark.parametrize("seed", [0, 1])
def test_mixed_covers_every_state(seed: int) -> None:
    s = states("mixed", seed=seed, seconds=10.0)
    assert set(s) == {MotionState.STATIC, MotionState.MOVING, MotionState.VIBRATION}


def test_labels_carry_scenario_and_times() -> None:
    rec = generate("slow", seed=0, seconds=1.0, size=SIZE, fps=20.0)
    assert len(rec) == 20
    assert [lab.log_time for lab in rec.labels] == [i * 50_000_000 for i in range(20)]
    assert all(lab.scenario == "slow" and lab.confounders == () for lab in rec.labels)


def test_unknown_scenario_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match="'parking'"):
        generate("parking", seconds=1.0, size=SIZE)
