from __future__ import annotations

import numpy as np
import pytest

from zsd_replay.errors import ConfigError
from zsd_replay.synth import (
    AebsMessage,
    BrakeDemand,
    CanModelSpec,
    Dropout,
    SpeedMessage,
    SpeedSource,
    XbrSample,
    generate,
    simulate_can,
)
from zsd_replay.synth.scenarios import GRID_HZ, MotionProfile

NS = 1_000_000_000


def ramp_profile(seconds: float = 6.0, top_kmh: float = 8.0) -> MotionProfile:
    """0 km/h for 1 s, a linear ramp to ``top_kmh`` over 4 s, then hold."""
    t = np.arange(int(seconds * GRID_HZ) + 1) / GRID_HZ
    v = np.clip((t - 1.0) / 4.0, 0.0, 1.0) * top_kmh
    return MotionProfile.from_samples(seconds, v, np.ones(len(t), np.bool_))


def speeds(signals: tuple[object, ...], source: SpeedSource) -> list[SpeedMessage]:
    return [s for s in signals if isinstance(s, SpeedMessage) and s.source is source]


def test_signals_are_time_ordered_with_integer_ns() -> None:
    trace = simulate_can(ramp_profile(), CanModelSpec(), seed=0)
    times = [s.log_time for s in trace.signals]
    assert all(isinstance(t, int) for t in times)
    assert times == sorted(times)


def test_native_rates() -> None:
    trace = simulate_can(ramp_profile(), CanModelSpec(brake_demands=()), seed=0)
    ccvs = speeds(trace.signals, SpeedSource.CCVS1)
    obd = speeds(trace.signals, SpeedSource.OBD2)
    aebs = [s for s in trace.signals if isinstance(s, AebsMessage)]
    assert np.allclose(np.diff([s.log_time for s in ccvs]), 20_000_000, atol=2)
    assert np.allclose(np.diff([s.log_time for s in aebs]), 50_000_000, atol=2)
    assert 55 <= len(obd) <= 60  # 10 Hz polling over 6 s
    assert {s.system_state for s in aebs} == {3}


def test_ccvs1_reads_zero_below_threshold_while_truck_creeps() -> None:
    profile = ramp_profile()
    trace = simulate_can(profile, CanModelSpec(ccvs1_zero_below_kmh=3.0), seed=1)
    ccvs = speeds(trace.signals, SpeedSource.CCVS1)
    true = profile.speed_kmh_at(np.array([s.log_time / NS for s in ccvs]))
    creeping = (true > 0.0) & (true < 3.0)
    assert creeping.sum() > 50
    assert all(s.speed_kmh == 0.0 for s, c in zip(ccvs, creeping, strict=True) if c)
    above = true > 3.5
    readings = np.array([s.speed_kmh for s in ccvs])
    assert np.all(readings[above] > 3.0)
    assert np.allclose(readings * 256, np.round(readings * 256))  # 1/256 km/h per bit


def test_ccvs1_threshold_is_configurable() -> None:
    profile = ramp_profile()
    trace = simulate_can(
        profile, CanModelSpec(ccvs1_zero_below_kmh=1.0, ccvs1_noise_kmh=0.0), seed=1
    )
    ccvs = speeds(trace.signals, SpeedSource.CCVS1)
    true = profile.speed_kmh_at(np.array([s.log_time / NS for s in ccvs]))
    mid = (true > 1.2) & (true < 3.0)
    assert all(
        abs(s.speed_kmh - v) <= 1 / 256 for s, v, m in zip(ccvs, true, mid, strict=True) if m
    )


def test_obd2_speed_is_floored_to_whole_km_h() -> None:
    profile = ramp_profile()
    obd = speeds(simulate_can(profile, CanModelSpec(), seed=2).signals, SpeedSource.OBD2)
    values = [s.speed_kmh for s in obd]
    assert all(v == int(v) for v in values)
    assert set(values) >= {0.0, 1.0, 2.0, 5.0, 7.0}
    # Polled at t, answered a few ms later: the value is the floor of the speed at the poll.
    for s in obd:
        poll = np.floor(s.log_time / NS * 10) / 10
        assert s.speed_kmh == np.floor(profile.speed_kmh_at(poll))


def test_dropouts_leave_gaps_for_the_chosen_sources_only() -> None:
    spec = CanModelSpec(dropouts=(Dropout(2.0, 3.0, (SpeedSource.CCVS1,)),), brake_demands=())
    trace = simulate_can(ramp_profile(), spec, seed=0)
    ccvs = [s.log_time for s in speeds(trace.signals, SpeedSource.CCVS1)]
    obd = [s.log_time for s in speeds(trace.signals, SpeedSource.OBD2)]
    assert not any(2 * NS <= t < 3 * NS for t in ccvs)
    assert max(np.diff(ccvs)) >= 1 * NS - 20_000_000
    assert sum(1 for t in obd if 2 * NS <= t < 3 * NS) >= 9


def test_explicit_brake_demands_are_flagged_false_only_at_low_speed() -> None:
    demands = (BrakeDemand(0.3, 0.5, 7), BrakeDemand(5.2, 0.5, 6))
    trace = simulate_can(ramp_profile(), CanModelSpec(brake_demands=demands), seed=0)
    first, second = trace.brake_events
    assert first.false_braking and first.max_true_speed_kmh == 0.0
    assert not second.false_braking and second.max_true_speed_kmh > 7.0
    aebs = [s for s in trace.signals if isinstance(s, AebsMessage)]
    during = {s.system_state for s in aebs if first.start_ns <= s.log_time < first.end_ns}
    assert during == {7}
    assert {s.system_state for s in aebs if second.start_ns <= s.log_time < second.end_ns} == {6}
    assert any(s.system_state == 5 for s in aebs if s.log_time < first.start_ns)  # warning lead
    xbr = [s for s in trace.signals if isinstance(s, XbrSample)]
    assert xbr and all(
        any(e.start_ns <= s.log_time < e.end_ns for e in trace.brake_events) for s in xbr
    )
    assert min(s.accel_mps2 for s in xbr) < -4.0 and max(s.accel_mps2 for s in xbr) < 0.0


@pytest.mark.parametrize("name", ["static", "idle", "creep", "stop_and_go", "mixed"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_auto_false_brake_events_happen_only_at_standstill_or_creep(name: str, seed: int) -> None:
    rec = generate(name, seed=seed, seconds=8.0, size=(64, 64), fps=5.0)
    assert rec.brake_events
    assert any(e.false_braking for e in rec.brake_events)
    for e in rec.brake_events:
        t = np.linspace(e.start_ns / NS, e.end_ns / NS, 50)
        vmax = float(rec.profile.speed_kmh_at(t).max())
        assert e.false_braking == (vmax < 3.0)


def test_slow_driving_has_only_genuine_brake_events() -> None:
    rec = generate("slow", seed=0, seconds=6.0, size=(64, 64), fps=5.0)
    assert rec.brake_events and not any(e.false_braking for e in rec.brake_events)


def test_same_seed_same_signals() -> None:
    a = simulate_can(ramp_profile(), CanModelSpec(), seed=7)
    b = simulate_can(ramp_profile(), CanModelSpec(), seed=7)
    c = simulate_can(ramp_profile(), CanModelSpec(), seed=8)
    assert a == b and a != c


@pytest.mark.parametrize(
    "spec",
    [
        CanModelSpec(ccvs1_period_ms=0.0),
        CanModelSpec(obd2_latency_ms=(5.0, 150.0)),
        CanModelSpec(dropouts=(Dropout(3.0, 2.0),)),
        CanModelSpec(brake_demands=(BrakeDemand(1.0, 0.5, 4),)),
    ],
)
def test_bad_specs_are_config_errors(spec: CanModelSpec) -> None:
    with pytest.raises(ConfigError):
        simulate_can(ramp_profile(), spec)
