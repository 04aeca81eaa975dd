"""Bad input to ``record`` and ``info``: one line on stderr, a non-zero exit, no hang."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _cli(*args: str, timeout: float = 30) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run(
        [sys.executable, "-m", "zsd_replay", *args],
        env=env, capture_output=True, text=True, timeout=timeout, check=False,
    )  # fmt: skip


def _one_error_line(result: subprocess.CompletedProcess[str], *needles: str) -> None:
    assert result.returncode != 0
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("zsd-replay: error:"), result.stderr
    for needle in needles:
        assert needle in lines[0]


@pytest.mark.parametrize(
    "camera",
    ["/no/such/camera.mp4", "rtsp://127.0.0.1:9/none", "http://127.0.0.1:9/none.mjpg"],
)
def test_unknown_camera_fails_fast(tmp_path: Path, camera: str) -> None:
    result = _cli("record", "--camera", camera, "-o", str(tmp_path / "o"), "--duration", "5")
    _one_error_line(result, camera)


def test_a_camera_still_missing_after_the_wait_is_one_line_and_the_can_is_kept(
    tmp_path: Path,
) -> None:
    result = _cli(
        "record", "--camera", "/no/such/camera.mp4", "--camera-wait", "1",
        "--can-interface", "virtual", "--can-channel", "cli-wait", "--simulate-ecu-kmh", "5",
        "-o", str(tmp_path / "o"),
    )  # fmt: skip
    _one_error_line(result, "/no/such/camera.mp4", "for 1 s since the start")
    assert list((tmp_path / "o").glob("*.mcap"))


def test_a_can_interface_that_never_comes_is_one_line_and_the_camera_is_kept(
    tmp_path: Path, clip: Path
) -> None:
    result = _cli(
        "record", "--camera", str(clip), "--can-wait", "1",
        "--can-interface", "socketcan", "--can-channel", "zsd-absent0",
        "-o", str(tmp_path / "o"),
    )  # fmt: skip
    _one_error_line(result, "zsd-absent0", "for 1 s since the start")
    assert list((tmp_path / "o").glob("*.mcap"))


def test_not_a_video_as_camera(tmp_path: Path) -> None:
    text = tmp_path / "notes.txt"
    text.write_text("not a video\n")
    result = _cli("record", "--camera", str(text), "-o", str(tmp_path / "o"), "--duration", "5")
    _one_error_line(result, str(text))


def test_unknown_can_interface(tmp_path: Path, clip: Path) -> None:
    result = _cli(
        "record", "--camera", str(clip), "--can-interface", "nosuchbus", "--can-channel", "0",
        "-o", str(tmp_path / "o"), "--duration", "5",
    )  # fmt: skip
    _one_error_line(result, "nosuchbus")


def test_info_on_a_file_that_is_not_mcap(tmp_path: Path) -> None:
    bogus = tmp_path / "bogus.mcap"
    bogus.write_bytes(b"GIF89a" + bytes(100))
    _one_error_line(_cli("info", str(bogus)), str(bogus))


def test_record_cli_runs_and_reports(tmp_path: Path, clip: Path) -> None:
    result = _cli(
        "record", "--camera", str(clip), "--can-interface", "virtual", "--can-channel", "cli",
        "--simulate-ecu-kmh", "12", "--obd-poll-hz", "5", "-o", str(tmp_path / "o"),
        "--duration", "1", "--json",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    import json

    payload = json.loads(result.stdout)
    [segment] = payload["segments"]
    assert Path(segment).is_file() and payload["stats"]["frames_recorded"] > 0
    assert payload["stats"]["can_recorded"] > 0


def test_record_takes_the_vehicle_files_name_as_its_id(tmp_path: Path, clip: Path) -> None:
    import json

    vehicle = tmp_path / "truck.toml"
    vehicle.write_text('[vehicle]\nname = "truck-042"\n', encoding="utf-8")
    result = _cli(
        "record", "--camera", str(clip), "--can-interface", "virtual", "--can-channel", "veh",
        "--vehicle", str(vehicle), "-o", str(tmp_path / "o"), "--duration", "1", "--json",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    [segment] = json.loads(result.stdout)["segments"]
    info = _cli("info", segment, "--json")
    assert info.returncode == 0, info.stderr
    assert json.loads(info.stdout)["metadata"]["vehicle_id"] == "truck-042"


def test_record_refuses_a_bad_vehicle_file_in_one_line(tmp_path: Path, clip: Path) -> None:
    vehicle = tmp_path / "truck.toml"
    vehicle.write_text('[vehicle]\nname = "t"\n[gate]\nstale_ms = 5000\n', encoding="utf-8")
    result = _cli(
        "record", "--camera", str(clip), "--can-interface", "virtual", "--can-channel", "veh2",
        "--vehicle", str(vehicle), "-o", str(tmp_path / "o"), "--duration", "1",
    )  # fmt: skip
    _one_error_line(result, "gate.stale_ms = 5000")
