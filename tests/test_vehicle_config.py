"""A vehicle's configuration file: its gate, its detector overrides, and bad files refused."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from tests.framegen import clip
from tests.recgen import write_recording
from zsd_replay.cli import main
from zsd_replay.config import config_digest, load_profile
from zsd_replay.errors import ConfigError
from zsd_replay.gate import GateConfig
from zsd_replay.vehicle_config import load_vehicle

MS = 1_000_000


def _file(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "truck.toml"
    path.write_text('[vehicle]\nname = "truck-042"\n' + text, encoding="utf-8")
    return path


def test_an_empty_vehicle_file_is_the_default_profile_and_gate(tmp_path: Path) -> None:
    vehicle = load_vehicle(_file(tmp_path, ""))
    assert vehicle.name == "truck-042"
    assert vehicle.gate == GateConfig()
    assert config_digest(vehicle.detector) == config_digest(load_profile("default"))


def test_gate_times_are_milliseconds_and_overrides_merge_key_by_key(tmp_path: Path) -> None:
    vehicle = load_vehicle(
        _file(
            tmp_path,
            'profile = "paper"\n[gate]\nconfirm_ms = 600\nhas_can_speed = false\n'
            "[detector.roi.profiles.default]\nleft = 0.3\n",
        )
    )
    assert vehicle.gate == GateConfig(confirm_ns=600 * MS, has_can_speed=False)
    paper = load_profile("paper")
    roi = vehicle.detector.roi.profiles["default"]
    assert roi.left == 0.3
    assert roi.right == paper.roi.profiles["default"].right  # the rest of the table kept
    assert vehicle.detector.decision == paper.decision


def test_a_detector_config_file_beside_the_vehicle_file(tmp_path: Path) -> None:
    (tmp_path / "det.toml").write_text(
        (Path(__file__).parents[1] / "configs" / "paper.toml").read_text(encoding="utf-8"),
        encoding="utf-8",
    )
    vehicle = load_vehicle(_file(tmp_path, 'config = "det.toml"\n'))
    assert config_digest(vehicle.detector) == config_digest(load_profile("paper"))


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[gate]\nconfirm_ms = 100\n", r"gate\.confirm_ms = 100: must be in \[200, 5000\] ms"),
        ("[gate]\nstale_ms = 2000\n", r"gate\.stale_ms = 2000: must be in \[40, 500\] ms"),
        ("[gate]\nmax_can_speed_kmh = 40\n", r"gate\.max_can_speed_kmh = 40"),
        ("[gate]\nhas_can_speed = 0\n", r"gate\.has_can_speed = 0: want true or false"),
        ("[gate]\nconfirm_ms = 'soon'\n", r"gate\.confirm_ms = 'soon': want a number"),
        ("[gate]\nconfirm_ms = nan\n", r"gate\.confirm_ms = nan: want a finite number"),
        ("[gate]\nconfirm_ns = 400000000\n", r"gate\.confirm_ns: unknown key"),
        ("[detector.decision]\nmean_threshold_px = 1e308\n", r"decision\.mean_threshold_px"),
        ("[detector.decision]\nmean_treshold_px = 2\n", r"decision\.mean_treshold_px: unknown"),
        ("[detector.roi]\nprofiles = 3\n", r"detector\.roi\.profiles: is a table"),
        ('profile = "fast"\n', r"vehicle\.profile = 'fast': unknown"),
        ('config = "missing.toml"\n', r"missing\.toml: cannot read"),
        ('profile = "paper"\nconfig = "x.toml"\n', r"either profile or config"),
        ("colour = 'red'\n", r"vehicle\.colour: unknown key"),
        ("[brakes]\nx = 1\n", r"brakes: unknown table"),
    ],
)
def test_a_bad_vehicle_file_is_refused_naming_file_and_key(
    tmp_path: Path, text: str, message: str
) -> None:
    path = _file(tmp_path, text)
    with pytest.raises(ConfigError, match=message) as info:
        load_vehicle(path)
    assert str(info.value).startswith(str(path))


def test_a_file_without_a_vehicle_table_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "v.toml"
    path.write_text("[gate]\nconfirm_ms = 400\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"\[vehicle\]: missing"):
        load_vehicle(path)


@pytest.fixture(scope="module")
def standing_without_can(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A still camera, brake demands from frame 20 on, and no CAN speed at all."""
    path = tmp_path_factory.mktemp("veh") / "no_can.mcap"
    return write_recording(path, clip(lambda i: (0.0, 0.0), frames=40), brake_frames=range(20, 40))


def _replay(*args: str) -> dict[str, object]:
    out = CliRunner().invoke(main, ["replay", *args, "--json"], catch_exceptions=False)
    assert out.exit_code == 0, out.output
    report: dict[str, object] = json.loads(out.output)
    return report


def test_no_can_speed_passes_every_brake_unless_the_vehicle_says_it_has_none(
    tmp_path: Path, standing_without_can: Path
) -> None:
    default = _replay(str(standing_without_can))
    with_can = _replay(str(standing_without_can), "--vehicle", str(_file(tmp_path, "")))
    without = _replay(
        str(standing_without_can),
        "--vehicle",
        str(_file(tmp_path, "[gate]\nhas_can_speed = false\n")),
    )
    # No fresh CAN speed is no evidence of a standstill: every demand goes through ...
    assert default["gate"] == with_can["gate"]
    assert default["gate"]["decisions"] == 20  # type: ignore[index]
    assert default["gate"]["suppressions"] == 0  # type: ignore[index]
    # ... unless the vehicle has no CAN speed at all: then the camera decides alone.
    assert without["gate"]["suppressions"] > 0  # type: ignore[index]
    assert without["digest"] == default["digest"]  # the detector is the same


def test_a_vehicle_override_reaches_the_detector(
    tmp_path: Path, standing_without_can: Path
) -> None:
    default = _replay(str(standing_without_can))
    narrowed = _replay(
        str(standing_without_can),
        "--vehicle",
        str(_file(tmp_path, "[detector.roi.profiles.default]\nleft = 0.5\n")),
    )
    assert narrowed["config_digest"] != default["config_digest"]
    assert narrowed["digest"] != default["digest"]


def test_cli_refuses_a_bad_vehicle_file_in_one_line(
    tmp_path: Path, standing_without_can: Path
) -> None:
    bad = _file(tmp_path, "[gate]\nconfirm_ms = 10\n")
    for command in ("replay", "events"):
        out = CliRunner().invoke(main, [command, str(standing_without_can), "--vehicle", str(bad)])
        assert out.exit_code != 0
        assert "Traceback" not in out.output
        assert "gate.confirm_ms = 10" in out.output
        assert out.output.strip().count("\n") == 0


def test_vehicle_and_config_together_are_refused(
    tmp_path: Path, standing_without_can: Path
) -> None:
    vehicle = _file(tmp_path, "")
    config = Path(__file__).parents[1] / "configs" / "paper.toml"
    out = CliRunner().invoke(
        main,
        ["replay", str(standing_without_can), "--vehicle", str(vehicle), "--config", str(config)],
    )
    assert out.exit_code != 0
    assert "--vehicle and --config" in out.output


def test_the_shipped_example_is_the_defaults_written_out() -> None:
    example = Path(__file__).parents[1] / "configs" / "vehicles" / "example.toml"
    vehicle = load_vehicle(example)
    assert vehicle.gate == GateConfig()
    assert config_digest(vehicle.detector) == config_digest(load_profile("default"))


def test_batch_runs_the_vehicles_gate_on_every_recording(
    tmp_path: Path, standing_without_can: Path
) -> None:
    def held_back(*extra: str) -> int:
        outdir = tmp_path / f"batch{len(extra)}"
        out = CliRunner().invoke(
            main,
            ["batch", str(standing_without_can), "-o", str(outdir), "--workers", "1", *extra],
            catch_exceptions=False,
        )
        assert out.exit_code == 0, out.output
        triage = json.loads((outdir / "no_can.triage.json").read_text(encoding="utf-8"))
        return int(triage["held_back"])

    assert held_back() == 0
    no_can = _file(tmp_path, "[gate]\nhas_can_speed = false\n")
    assert held_back("--vehicle", str(no_can)) > 0
