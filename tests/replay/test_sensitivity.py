"""``calibrate``: the camera's motion sensitivity learned from a drive, on simulated mounts.

Drives are the simulator's ``slow`` scenario at 5-8 km/h (seed 501, distinct from every
eval seed), 3 s at 352 x 288 with objects at depth; the creep is its ``creep`` at
0.6-0.9 km/h with a false brake demand, where CAN reads 0 and ``default`` says vibration.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
import tomllib

from tests.desk_data import invoke
from tests.framegen import clip
from tests.recgen import write_recording
from zsd_replay.config import load_profile
from zsd_replay.detector import MotionState
from zsd_replay.detector.decision import Evidence, decide, frame_thresholds
from zsd_replay.detector.result import UnknownReason
from zsd_replay.errors import ConfigError
from zsd_replay.replay.sensitivity import (
    RESOLVE_PX,
    THRESHOLD_KMH,
    Sensitivity,
    SpeedRatios,
    resolves,
    set_decision_keys,
)
from zsd_replay.synth import ClipSpec
from zsd_replay.synth.confounders import Confounder
from zsd_replay.synth.mounts import Mount
from zsd_replay.synth.record import write_synth_file
from zsd_replay.vehicle_config import load_vehicle

SIZE = (352, 288)


def _synth(folder: Path, scenario: str, mount: Mount, seconds: float, seed: int = 501) -> Path:
    spec = ClipSpec(
        scenario, seed, seconds, SIZE, 25.0, (Confounder.DEPTH,), mount=mount
    )  # fmt: skip
    path = folder / f"{scenario}-{mount.value}.mcap"
    write_synth_file(spec, path)
    return path


@pytest.fixture(scope="module")
def clips(tmp_path_factory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("sensitivity")
    out = {m.value: _synth(folder, "slow", m, 3.0) for m in (Mount.FORWARD, Mount.SIDE)}
    out["blind_spot"] = _synth(folder, "slow", Mount.BLIND_SPOT, 3.0)
    out["creep"] = _synth(folder, "creep", Mount.FORWARD, 2.0)
    return out


def _calibrate(rec: Path, out: Path, *extra: str) -> dict:
    result = invoke("calibrate", str(rec), "-o", str(out), "--min-pairs", "40", "--json", *extra)
    assert result.exit_code == 0, result.output
    return json.loads(result.output)


def _refused(rec: Path, out: Path) -> list[str]:
    """``calibrate`` run as a user runs it, which must exit 1: the lines of its stderr."""
    proc = subprocess.run(
        [sys.executable, "-m", "zsd_replay", "calibrate", str(rec), "-o", str(out),
         "--min-pairs", "40"],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert proc.returncode == 1
    return proc.stderr.strip().splitlines()


def _decision(path: Path) -> dict:
    return tomllib.loads(path.read_text(encoding="utf-8")).get("detector", {}).get("decision", {})


def test_a_side_camera_gets_a_threshold_well_under_the_profile_s_and_keeps_its_keys(
    clips: dict[str, Path], tmp_path: Path
) -> None:
    vehicle = tmp_path / "truck.toml"
    vehicle.write_text(
        "# truck 7, mirror-arm camera\n"
        '[vehicle]\nname = "truck-7"\nprofile = "default"\n\n'
        "[gate]\nconfirm_ms = 600  # our fleet's choice\n\n"
        "[detector.decision]\nmin_tracks = 12\nmean_threshold_px = 1.5\n",
        encoding="utf-8",
    )
    found = _calibrate(clips["side"], vehicle, "--vehicle", str(vehicle))
    sens = found["sensitivity"]
    assert sens["resolvable"] and sens["frames"] >= 50
    assert sens["band_kmh"] == [3.0, 8.0] and sens["speed_range_kmh"][0] >= 5.0
    # 0.22 km/h (the profile's margin under 0.3) times the low quantile of px per km/h, far
    # under the blind-spot's 2.05 px
    assert RESOLVE_PX < sens["threshold_px"] < 1.2
    assert sens["threshold_kmh"] == THRESHOLD_KMH == 0.22 and sens["standing_below_kmh"] == 0.3
    assert math.isclose(sens["threshold_px"], 0.22 * sens["px_per_kmh"], rel_tol=1e-9)
    text = vehicle.read_text(encoding="utf-8")
    assert "# truck 7, mirror-arm camera" in text and "# our fleet's choice" in text
    loaded = load_vehicle(vehicle)
    assert loaded.name == "truck-7" and loaded.gate.confirm_ns == 600_000_000
    assert loaded.detector.decision.min_tracks == 12
    # the earlier 1.5 px is replaced, not the ceiling: the profile's 2.05 px is
    assert loaded.detector.decision.mean_threshold_px == pytest.approx(sens["threshold_px"], 1e-3)
    assert loaded.detector.decision.standing_resolvable
    assert sens["profile_px"] == 2.05


def test_a_second_calibration_never_raises_the_threshold_nor_undoes_unresolvable(
    clips: dict[str, Path], tmp_path: Path
) -> None:
    """A file already stricter than the drive teaches (set by hand, or by an earlier
    drive) stays as strict: the blind-spot drive alone would write nothing at all."""
    vehicle = tmp_path / "strict.toml"
    vehicle.write_text(
        '[vehicle]\nname = "t"\nprofile = "default"\n\n'
        "[detector.decision]\n# set by the safety team after a creep incident\n"
        "mean_threshold_px = 0.5\nstanding_resolvable = false\n",
        encoding="utf-8",
    )
    sens = _calibrate(clips["blind_spot"], vehicle, "--vehicle", str(vehicle))["sensitivity"]
    assert sens["resolvable"] and sens["learned_px"] > 2.05  # the drive alone: profile's
    assert sens["kept_unresolved"] and not sens["standing_resolvable"]
    assert _decision(vehicle) == {"mean_threshold_px": 0.5, "standing_resolvable": False,
                                 "calibrated_window": 5}  # fmt: skip
    assert "# set by the safety team" in vehicle.read_text(encoding="utf-8")
    lower = tmp_path / "lower.toml"
    lower.write_text(
        '[vehicle]\nname = "t"\n\n[detector.decision]\nmean_threshold_px = 0.3\n',
        encoding="utf-8",
    )
    sens = _calibrate(clips["side"], lower, "--vehicle", str(lower))["sensitivity"]
    assert sens["learned_px"] > 0.3 and sens["threshold_px"] == 0.3
    assert _decision(lower) == {"mean_threshold_px": 0.3, "calibrated_window": 5}


def test_sensitivity_keys_take_the_strictest_of_profile_learned_and_kept() -> None:
    def sens(learned: float, resolvable: bool = True, **kept: object) -> Sensitivity:
        return Sensitivity(1.0, 1.0, 0.05, 60, (3.0, 8.0), (4.0, 7.0), learned, 2.05,
                           resolvable, **kept)  # type: ignore[arg-type]  # fmt: skip

    assert sens(3.0).keys() == {"mean_threshold_px": None, "standing_resolvable": None,
                                "calibrated_window": None}  # fmt: skip
    assert sens(0.7).keys() == {"mean_threshold_px": 0.7, "standing_resolvable": None,
                                "calibrated_window": 5}  # fmt: skip
    assert sens(0.7, kept_px=0.41234567).keys()["mean_threshold_px"] == 0.41234567
    assert sens(0.7, kept_px=1.5).keys()["mean_threshold_px"] == 0.7
    assert sens(0.1, False).keys() == {"mean_threshold_px": None, "standing_resolvable": False,
                                       "calibrated_window": None}  # fmt: skip
    assert sens(0.1, False, kept_px=0.5).keys()["mean_threshold_px"] == 0.5
    assert sens(0.7, kept_unresolved=True).keys()["standing_resolvable"] is False


def test_the_resolution_floor_holds_at_the_camera_s_own_size_too() -> None:
    assert resolves(0.3, 1.0) and resolves(0.3, 1.8)  # wider frames: the same work image
    assert not resolves(0.3, 0.5)  # 352 px wide: 0.15 px in its own pixels
    assert resolves(0.45, 0.5) and not resolves(0.19, 2.0)
    assert not resolves(float("nan"), 1.0)


def test_a_blind_spot_camera_keeps_the_profile_s_threshold(
    clips: dict[str, Path], tmp_path: Path
) -> None:
    out = tmp_path / "bs.toml"
    sens = _calibrate(clips["blind_spot"], out)["sensitivity"]
    # several px per km/h: 0.22 km/h is over 2.05 px, so nothing is lowered or written
    assert sens["learned_px"] > 2.05 and sens["threshold_px"] == 2.05
    assert _decision(out) == {}
    assert load_vehicle(out).detector.decision == load_profile("default").decision


def test_a_forward_camera_cannot_resolve_standing_and_its_creep_is_no_longer_standing(
    clips: dict[str, Path], tmp_path: Path
) -> None:
    """The forward camera's image moves about 0.5 px over the window per km/h: 0.3 km/h is
    under what the tracker resolves beside an idling cab's shake, so the file says standing
    cannot be resolved; the creep that default reads as vibration is then never standing,
    and the false brake demand in it is not held back."""
    out = tmp_path / "fwd.toml"
    sens = _calibrate(clips["forward"], out)["sensitivity"]
    assert not sens["resolvable"] and sens["learned_px"] < RESOLVE_PX
    assert _decision(out) == {"standing_resolvable": False}
    assert load_vehicle(out).detector.decision.mean_threshold_px == 2.05

    def states(*vehicle: str) -> tuple[list[str], dict]:
        jsonl = tmp_path / "states.jsonl"
        result = invoke("replay", str(clips["creep"]), "--json", "--jsonl", str(jsonl), *vehicle)
        assert result.exit_code == 0, result.output
        rows = [json.loads(line) for line in jsonl.read_text().splitlines()]
        return [r["state"] for r in rows[4:]], json.loads(result.output)

    before, _ = states()
    after, report = states("--vehicle", str(out))
    assert sum(s in ("static", "vibration") for s in before) >= len(before) // 2
    assert not any(s in ("static", "vibration") for s in after)
    assert set(after) <= {"moving", "unknown"}
    assert _held(report) == 0 and report["gate"]["decisions"] > 0


def test_a_vehicle_that_cannot_resolve_standing_holds_no_brake(tmp_path: Path) -> None:
    """A standing camera with a false brake demand: default holds it back; the same
    vehicle with standing_resolvable = false says unknown and lets every message through."""
    frames = list(clip(lambda i: (0.0, 0.0), frames=60, size=SIZE, noise=1.5))
    rec = write_recording(tmp_path / "stand.mcap", frames, speed=lambda i: 0.0,
                          brake_frames=range(20, 60))  # fmt: skip
    vehicle = tmp_path / "v.toml"
    vehicle.write_text(
        '[vehicle]\nname = "v"\nprofile = "default"\n\n'
        "[detector.decision]\nstanding_resolvable = false\n",
        encoding="utf-8",
    )

    def gate(*extra: str) -> dict:
        result = invoke("replay", str(rec), "--json", *extra)
        assert result.exit_code == 0, result.output
        return json.loads(result.output)

    base, calibrated = gate(), gate("--vehicle", str(vehicle))
    assert _held(base) > 0  # the test can fail: default does hold this demand back
    assert _held(calibrated) == 0


def _held(report: dict) -> int:
    """Brake messages the gate held back (``replay --json``)."""
    return int(report["gate"]["suppressions"])


def test_decide_turns_standing_into_unknown_when_standing_is_not_resolvable() -> None:
    cfg = load_profile("default")
    import dataclasses

    off = dataclasses.replace(cfg.decision, standing_resolvable=False)
    times = [i * 40_000_000 for i in range(5)]
    th_on = frame_thresholds(cfg.decision, 5, 704, times)
    th_off = frame_thresholds(off, 5, 704, times)
    still = Evidence(mean=0.1, sigma=0.05)
    moving = Evidence(mean=5.0, sigma=0.5)
    assert decide(still, th_on).state is MotionState.STATIC
    d = decide(still, th_off)
    assert d.state is MotionState.UNKNOWN and d.reason is UnknownReason.UNRESOLVED
    assert decide(moving, th_off).state is MotionState.MOVING


def test_calibrate_refuses_a_recording_without_can_speed(tmp_path: Path) -> None:
    frames = list(clip(lambda i: (3.0 * i, 0.7 * i), frames=60, size=SIZE))
    rec = write_recording(tmp_path / "nospeed.mcap", frames)
    out = tmp_path / "v.toml"
    lines = _refused(rec, out)
    assert len(lines) == 1 and "no CAN speed" in lines[0] and "--mask-only" in lines[0]
    assert not out.exists()
    # the mask alone can still be learned, from the detector's moving frames
    result = invoke("calibrate", str(rec), "-o", str(out), "--min-pairs", "40", "--mask-only")
    assert result.exit_code == 0, result.output
    assert "detector" in result.output and "not learned" in result.output
    assert _decision(out) == {}


def test_calibrate_refuses_a_drive_with_too_little_speed_in_the_band(tmp_path: Path) -> None:
    """20 km/h throughout: the mask is learned, but no frame is at 3-8 km/h."""
    frames = list(clip(lambda i: (3.0 * i, 0.7 * i), frames=60, size=SIZE))
    rec = write_recording(tmp_path / "fast.mcap", frames, speed=lambda i: 20.0)
    out = tmp_path / "v.toml"
    lines = _refused(rec, out)
    assert len(lines) == 1 and "only 0 frames with a valid CAN speed at 3-8 km/h" in lines[0]
    assert not out.exists()


def test_speed_ratios_keep_only_windows_wholly_in_the_band() -> None:
    ratios = SpeedRatios(3, (3.0, 8.0))
    for speed, mean in [(5.0, None), (5.0, 1.0), (5.0, 1.0), (2.0, 1.0), (5.0, 1.0),
                        (5.0, 1.0), (6.0, 1.1), (None, 1.0), (7.0, 1.4)]:  # fmt: skip
        ratios.add(speed, mean)
    # the 3rd frame's window is whole; a speed under the band or not valid breaks it
    assert ratios.speeds == [5.0, pytest.approx(16 / 3)]
    assert ratios.ratios == [pytest.approx(0.2), pytest.approx(1.1 / (16 / 3))]


def test_set_decision_keys_sets_removes_and_refuses_what_it_cannot_edit() -> None:
    text = '[vehicle]\nname = "t"\n\n[detector.decision]\n# ours\nmin_tracks = 12\n'
    before = tomllib.loads(text)
    edited = set_decision_keys(text, {"mean_threshold_px": 0.7, "standing_resolvable": None},
                               "calibrated", before=before)  # fmt: skip
    assert "# ours" in edited and "# calibrated" in edited
    assert tomllib.loads(edited)["detector"]["decision"] == {
        "min_tracks": 12, "mean_threshold_px": 0.7}  # fmt: skip
    again = set_decision_keys(edited, {"mean_threshold_px": None, "standing_resolvable": False},
                              "x", before=tomllib.loads(edited))  # fmt: skip
    assert tomllib.loads(again)["detector"]["decision"] == {
        "min_tracks": 12, "standing_resolvable": False}  # fmt: skip
    dotted = '[vehicle]\nname = "t"\n[detector]\ndecision.mean_threshold_px = 0.5\n'
    with pytest.raises(ConfigError, match=r"cannot edit"):
        set_decision_keys(dotted, {"mean_threshold_px": None, "standing_resolvable": None},
                          "x", before=tomllib.loads(dotted))  # fmt: skip
    inline = '[vehicle]\nname = "t"\n[detector]\ndecision = { min_tracks = 12 }\n'
    with pytest.raises(ConfigError, match=r"cannot edit|not TOML"):
        set_decision_keys(inline, {"mean_threshold_px": 0.7}, "x", before=tomllib.loads(inline))


def test_a_threshold_calibrated_over_one_window_is_refused_with_another(tmp_path: Path) -> None:
    """The threshold is px over the window: a shorter window would read as standing a creep
    the calibration saw; the vehicle file is refused in one line naming the key."""
    vehicle = tmp_path / "v.toml"
    body = '[vehicle]\nname = "v"\n\n[detector.decision]\nmean_threshold_px = 0.7\n'
    vehicle.write_text(body + "calibrated_window = 5\n", encoding="utf-8")
    assert load_vehicle(vehicle).detector.decision.calibrated_window == 5
    vehicle.write_text(body + "calibrated_window = 5\n\n[detector.tracks]\nwindow = 4\n",
                       encoding="utf-8")  # fmt: skip
    with pytest.raises(ConfigError, match=r"calibrated_window = 5.*tracks.window = 4"):
        load_vehicle(vehicle)
    result = invoke("replay", str(tmp_path / "none.mcap"), "--vehicle", str(vehicle))
    assert result.exit_code != 0 and "calibrate the vehicle again" in result.output
    assert "Traceback" not in result.output
