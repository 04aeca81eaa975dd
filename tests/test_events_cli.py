from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from tests.desk_data import DeskData, desk_data, invoke, truth
from zsd_replay.timespec import parse_time


@pytest.fixture(scope="module")
def data() -> DeskData:
    return desk_data()


def _events(*args: str) -> dict[str, Any]:
    out = invoke("events", *args, "--json")
    assert out.exit_code == 0, out.output
    payload: dict[str, Any] = json.loads(out.output)
    return payload


@pytest.fixture(scope="module")
def replayed(data: DeskData) -> dict[str, Any]:
    return _events(str(data.idle))


def _overlaps(a: tuple[int, int], b: tuple[int, int]) -> bool:
    return a[0] <= b[1] and b[0] <= a[1]


def test_false_braking_at_standstill_is_found(data: DeskData, replayed: dict[str, Any]) -> None:
    false = [b for b in truth(data.idle)["brake_events"] if b["false_braking"]]
    assert false, "the idle clip is meant to carry a false brake demand"
    braking = [e for e in replayed["events"] if e["kind"] == "brake_at_standstill"]
    assert replayed["source"] == "replay"
    for b in false:
        hits = [
            e
            for e in braking
            if _overlaps((e["start_ns"], e["end_ns"]), (b["start_ns"], b["end_ns"]))
        ]
        assert hits, f"false brake demand at {b['start_ns']} not found in {braking}"
        assert hits[0]["evidence"]["max_can_speed_kmh"] == 0.0
        assert "vibration" in hits[0]["evidence"]["states"]
    # Every brake-at-standstill event is a true false braking, nothing invented.
    for e in braking:
        assert any(
            _overlaps((e["start_ns"], e["end_ns"]), (b["start_ns"], b["end_ns"])) for b in false
        )


def test_no_events_where_camera_and_can_agree(data: DeskData) -> None:
    brakes = truth(data.slow)["brake_events"]
    assert brakes and not any(b["false_braking"] for b in brakes)  # a genuine brake only
    payload = _events(str(data.slow))
    assert payload["events"] == []
    assert payload["frames"] == 75


def test_results_file_gives_the_same_events_without_replaying(
    data: DeskData, replayed: dict[str, Any]
) -> None:
    payload = _events(str(data.results))
    assert payload["source"] == "results"
    assert payload["events"] == replayed["events"]
    forced = _events(str(data.results), "--use-results")
    assert forced["events"] == replayed["events"]


def test_events_are_sorted_and_carry_seconds_and_clock_time(replayed: dict[str, Any]) -> None:
    events = replayed["events"]
    assert [e["start_ns"] for e in events] == sorted(e["start_ns"] for e in events)
    origin = replayed["recording_start"]
    assert replayed["recording_start_utc"] == "10:13:20.000"  # the synthetic clock's start
    for e in events:
        assert e["start_s"] == pytest.approx((e["start_ns"] - origin) / 1e9)
        ms = (e["start_ns"] - origin) // 1_000_000  # clock time shows whole milliseconds
        assert e["start_utc"] == f"10:13:{20 + ms // 1000:02d}.{ms % 1000:03d}"


@pytest.fixture(scope="module")
def ntsc(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An idle clip at 29.97 fps: its frames, and so its events, fall between milliseconds."""
    path = tmp_path_factory.mktemp("ntsc") / "idle_ntsc.mcap"
    out = invoke(
        "synth", "idle", "-o", str(path), "--seconds", "2", "--size", "160x128", "--fps", "29.97"
    )
    assert out.exit_code == 0, out.output
    return path


def test_an_events_seconds_and_clock_time_show_the_same_millisecond(ntsc: Path) -> None:
    """It showed 10:13:20.533 UTC (truncated) beside 0.534 s (rounded) for one instant.

    Both truncate: a start shown is at or before the event, so given back as --start (which
    keeps start <= log_time) its window begins at the event's first frame, not after it.
    """
    payload = _events(str(ntsc))
    origin, events = payload["recording_start"], payload["events"]
    late = [e for e in events if (e["start_ns"] - origin) % 1_000_000 >= 500_000]
    assert late, "no event starts in the second half of a millisecond: nothing to round up"
    lines = invoke("events", str(ntsc)).output.splitlines()[1:]
    assert len(lines) == len(events)
    for e, line in zip(events, lines, strict=True):
        clocks, _, rest = line.strip().partition(" UTC  ")
        seconds = rest.split(" s ", 1)[0]
        shown = zip(clocks.split("-"), seconds.split("-"), ("start", "end"), strict=True)
        for clock, secs, end in shown:
            ns = e[f"{end}_ns"]
            assert parse_time(secs, origin) == parse_time(clock, origin), line
            assert ns - 1_000_000 < parse_time(secs, origin) <= ns, line
            assert e[f"{end}_utc"] == clock  # the JSON's clock time is the text's
            assert f"{e[f'{end}_s']:.6f}".startswith(secs)  # and its seconds, to the µs
    first = late[0]
    secs = lines[events.index(first)].split(" UTC  ")[1].split("-")[0]
    out = invoke("replay", str(ntsc), "--start", secs, "--jsonl", "-")
    assert out.exit_code == 0, out.output
    frames = [json.loads(line) for line in out.stdout.splitlines() if line.startswith("{")]
    assert frames[0]["log_time"] <= first["start_ns"]  # the window holds the event's start


def test_text_output_names_clock_time_and_kind(data: DeskData) -> None:
    out = invoke("events", str(data.results))
    assert out.exit_code == 0, out.output
    lines = out.output.splitlines()
    assert "read back from its results" in lines[0]
    assert any("10:13:20.457" in line and "brake_at_standstill" in line for line in lines[1:])


def test_window_by_clock_time_keeps_events_inside(data: DeskData, replayed: dict[str, Any]) -> None:
    inside = _events(str(data.results), "--start", "10:13:20.4", "--end", "10:13:21.3")
    assert inside["frames"] == 23  # frames at 0.40, 0.44, ..., 1.28 s
    assert inside["events"] == [
        e for e in replayed["events"] if e["kind"] in ("brake_at_standstill", "gate_suppression")
    ]
    after = _events(str(data.results), "--start", "1.5", "--end", "3")
    assert after["frames"] == 37  # 1.52 ... 2.96 s
    assert after["events"] == []


def test_use_results_on_a_plain_recording_is_one_error_line(data: DeskData) -> None:
    out = invoke("events", str(data.idle), "--use-results")
    assert out.exit_code == 1
    assert "has no /detector/result topic" in out.output
    assert "Traceback" not in out.output


def test_bad_time_is_one_error_line(data: DeskData) -> None:
    out = invoke("events", str(data.results), "--start", "noon")
    assert out.exit_code == 1
    assert "time 'noon'" in out.output
