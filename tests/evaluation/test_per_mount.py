"""``eval --vehicle-for MOUNT=FILE``: each recording runs the vehicle file of its mount."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.desk_data import invoke
from zsd_replay.config import load_profile
from zsd_replay.errors import ConfigError
from zsd_replay.evaluation.per_mount import PerMount, parse_vehicle_for
from zsd_replay.synth import ClipSpec
from zsd_replay.synth.mounts import Mount
from zsd_replay.synth.record import write_synth_file


def test_vehicle_for_items_are_parsed_and_bad_ones_refused() -> None:
    assert parse_vehicle_for(("side=a.toml", "forward = b.toml")) == {
        "side": Path("a.toml"), "forward": Path("b.toml")}  # fmt: skip
    for bad in (("side",), ("roof=a.toml",), ("side=",), ("side=a.toml", "side=b.toml")):
        with pytest.raises(ConfigError, match="--vehicle-for"):
            parse_vehicle_for(bad)


def test_a_per_mount_column_picks_the_file_of_each_mount() -> None:
    default = load_profile("default")
    paper = load_profile("paper")
    column = PerMount("vehicles", default, {"side": paper})
    assert column.for_mount("side") is paper and column.for_mount("forward") is default


def test_eval_scores_each_mount_with_its_own_vehicle_file(tmp_path: Path) -> None:
    """A standing side-camera clip: its vehicle says standing cannot be resolved, so in the
    vehicles column its decided frames are unknown; the blind-spot clip runs the profile."""
    for mount in (Mount.SIDE, Mount.BLIND_SPOT):
        spec = ClipSpec("static", seed=7, seconds=0.6, size=(176, 144), mount=mount)
        write_synth_file(spec, tmp_path / f"static-{mount.value}.mcap")
    vehicle = tmp_path / "side.toml"
    vehicle.write_text(
        '[vehicle]\nname = "side"\nprofile = "default"\n\n'
        "[detector.decision]\nstanding_resolvable = false\n",
        encoding="utf-8",
    )
    result = invoke("eval", str(tmp_path), "--profile", "default",
                    "--vehicle-for", f"side={vehicle}", "--json")  # fmt: skip
    assert result.exit_code == 0, result.output
    run = json.loads(result.output)
    assert set(run["groups"]) == {"default", "vehicles"}

    def standing(column: str, mount: str) -> int:
        """Frames the column called standing (static or vibration) on that mount."""
        counts = run["groups"][column][f"mount {mount}"]["confusion2"]["counts"]
        return sum(row[0] for row in counts)

    assert standing("vehicles", "side") == 0 < standing("default", "side")
    assert standing("vehicles", "blind_spot") == standing("default", "blind_spot") > 0
    bad = invoke("eval", str(tmp_path), "--vehicle-for", "roof=x.toml")
    assert bad.exit_code != 0 and "unknown mount" in bad.output


def test_the_vehicles_column_runs_each_vehicle_file_s_gate_too(tmp_path: Path) -> None:
    """An idling blind-spot clip with a false brake demand: the default gate holds it
    back; a vehicle whose [gate] asks a 5 s confirm span (longer than the clip) holds none."""
    spec = ClipSpec("idle", seed=7, seconds=2.0, size=(176, 144), mount=Mount.BLIND_SPOT)
    write_synth_file(spec, tmp_path / "idle.mcap")
    vehicle = tmp_path / "bs.toml"
    vehicle.write_text(
        '[vehicle]\nname = "bs"\nprofile = "default"\n\n[gate]\nconfirm_ms = 5000\n',
        encoding="utf-8",
    )
    result = invoke("eval", str(tmp_path / "idle.mcap"), "--profile", "default",
                    "--vehicle-for", f"blind_spot={vehicle}", "--json")  # fmt: skip
    assert result.exit_code == 0, result.output
    gate = json.loads(result.output)["gate"]
    assert gate["default"]["standing"]["held"] > 0
    assert gate["vehicles"]["standing"]["messages"] == gate["default"]["standing"]["messages"]
    assert gate["vehicles"]["standing"]["held"] == 0
