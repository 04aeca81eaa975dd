"""The fleet report from a real batch: its numbers are those of the batch table and `events`."""

from __future__ import annotations

import csv
import json
import shlex
import shutil
from pathlib import Path
from typing import Any

import pytest

from tests.desk_data import invoke
from tests.report.pages import Element, parse
from zsd_replay.replay.triage import read_triage, state_strip, triage_path
from zsd_replay.report.fleet import INDEX_NAME, write_fleet_report
from zsd_replay.timespec import format_seconds

STATES = ("static", "vibration", "moving", "unknown")


def _table(path: Path) -> dict[str, dict[str, str]]:
    with path.open(encoding="utf-8", newline="") as f:
        return {r["name"]: r for r in csv.DictReader(f)}


def _rows(index: Element) -> dict[str, Element]:
    [table] = index.all("table", id="fleet")
    return {tr.attrs["data-name"]: tr for tr in table.all("tr") if "data-name" in tr.attrs}


def _cells(tr: Element) -> list[Element]:
    return [c for c in tr.children if c.tag == "td"]


def test_every_recording_has_a_row_and_the_torn_one_is_damaged(fleet: dict[str, Path]) -> None:
    rows = _rows(parse(fleet["report"] / INDEX_NAME))
    assert set(rows) == {"idle", "slow", "torn"}
    torn = rows["torn"]
    assert torn.attrs["data-damaged"] == "1" and torn.attrs["data-rank"] == "1"  # worst first
    assert "DAMAGED" in torn.content() and "torn.mcap" in torn.content()
    assert rows["idle"].attrs["data-damaged"] == "0"
    page = parse(fleet["report"] / "rec" / "torn.html")
    assert "DAMAGED" in page.content()
    # The batch keeps no triage of what it could not replay: the row comes from its table.
    assert not triage_path(fleet["out"], "torn").exists()
    assert triage_path(fleet["out"], "idle").exists()


def test_the_table_shows_the_batch_tables_counts(fleet: dict[str, Path]) -> None:
    table = _table(fleet["out"] / "batch.csv")
    rows = _rows(parse(fleet["report"] / INDEX_NAME))
    for name in ("idle", "slow"):
        cells = _cells(rows[name])
        frames = int(table[name]["frames"])
        assert int(cells[4].content()) == frames
        for i, state in enumerate(STATES):
            share = float(cells[5 + i].attrs["data-sort"])
            assert share == pytest.approx(int(table[name][state]) / frames, abs=1e-6)
        strip = rows[name].all("svg")[0].attrs["data-strip"]
        assert len(strip) == 240 and "-" not in strip  # a 25 fps clip has no gap


def _events_json(path: Path) -> dict[str, Any]:
    out = invoke("events", str(path), "--json")
    assert out.exit_code == 0, out.output
    payload: dict[str, Any] = json.loads(out.output)
    return payload


def test_each_page_lists_the_events_of_events_json(fleet: dict[str, Path]) -> None:
    rows = _rows(parse(fleet["report"] / INDEX_NAME))
    total = 0
    for name in ("idle", "slow"):
        payload = _events_json(fleet["recs"] / f"{name}.mcap")
        expected, origin = payload["events"], payload["recording_start"]
        page = parse(fleet["report"] / "rec" / f"{name}.html")
        shown = page.all("tr", class_="event")
        assert [(e["kind"], e["start_ns"], e["end_ns"]) for e in expected] == [
            (tr.attrs["data-kind"], int(tr.attrs["data-start-ns"]), int(tr.attrs["data-end-ns"]))
            for tr in shown
        ]
        for e, tr in zip(expected, shown, strict=True):
            text = tr.content()
            assert e["start_utc"] in text and format_seconds(e["start_ns"] - origin) in text
            assert f"zsd-replay view {fleet['recs'] / name}.mcap --start" in text
            assert tr.all("img", class_="thumb"), "every event has its frame"
            assert tr.all("td", **{"data-key": "mean_displacement_px"})
        kinds = [e["kind"] for e in expected]
        cells = _cells(rows[name])
        assert int(cells[9 + 3].content()) == kinds.count("gate_suppression")
        assert int(cells[9 + 2].content()) == kinds.count("brake_at_standstill")
        total += len(expected)
    [totals] = parse(fleet["report"] / INDEX_NAME).all("p", id="totals")
    assert int(totals.attrs["data-events"]) == total > 0
    assert int(totals.attrs["data-damaged"]) == 1


def test_the_idle_false_brake_is_held_back_and_has_a_cut(fleet: dict[str, Path]) -> None:
    triage = read_triage(triage_path(fleet["out"], "idle"))
    assert triage.held_back > 0 and triage.held_back <= triage.brake_messages
    page = parse(fleet["report"] / "rec" / "idle.html")
    links = [a.attrs["href"] for a in page.all("a", class_="cut")]
    assert len(links) == len(triage.events)
    for href in links:
        cut = (fleet["report"] / "rec" / href).resolve()
        assert cut.is_file() and cut.read_bytes()[:3] == b"RRF"


def test_the_report_is_the_same_bytes_from_the_same_batch(
    fleet: dict[str, Path], tmp_path: Path
) -> None:
    again = write_fleet_report(fleet["out"], tmp_path / "again")
    assert again.damaged == 1
    before = (fleet["report"] / INDEX_NAME).read_bytes()
    assert again.index.read_bytes() == before
    compared = 0
    for page in again.pages:
        first = (fleet["report"] / "rec" / page.name).read_bytes()
        if b'class="cut"' not in first:  # a page with cuts links them; this report has none
            assert page.read_bytes() == first
            compared += 1
    assert compared >= 1


def test_a_strip_shows_a_gap_in_the_frames_and_fills_a_short_clip() -> None:
    from tests.factories import make_result
    from zsd_replay.detector.result import MotionState

    ns = 1_000_000_000
    results = [make_result(MotionState.MOVING, i * ns // 25) for i in range(25)]
    results += [make_result(MotionState.STATIC, 3 * ns + i * ns // 25) for i in range(25)]
    strip = state_strip(results, 0, 4 * ns)
    assert strip.startswith("m" * 60) and "-" * 60 in strip


def test_a_damaged_triage_file_is_a_damaged_row_not_a_missing_one(
    fleet: dict[str, Path], tmp_path: Path
) -> None:
    batch = tmp_path / "batch"
    shutil.copytree(fleet["out"], batch)
    triage = triage_path(batch, "slow")
    triage.write_bytes(triage.read_bytes()[:100])
    report = write_fleet_report(batch, tmp_path / "report")
    rows = _rows(parse(report.index))
    assert set(rows) == {"idle", "slow", "torn"} and report.damaged == 2
    assert rows["slow"].attrs["data-damaged"] == "1"
    assert "slow.triage.json" in rows["slow"].content()


@pytest.mark.parametrize(
    "events", ['"x"', "[1]", '{"a": 1}', '[{"kind": "held_back"}]', "figure_as_text"]
)
def test_a_triage_file_whose_events_are_not_events_is_a_damaged_row(
    fleet: dict[str, Path], tmp_path: Path, events: str
) -> None:
    import json

    batch = tmp_path / "batch"
    shutil.copytree(fleet["out"], batch)
    name = "idle" if events == "figure_as_text" else "slow"  # idle's triage has events
    triage = triage_path(batch, name)
    data = json.loads(triage.read_text())
    if events == "figure_as_text":  # a TypeError comparing "0.5" with a threshold
        data["events"][0]["figures"]["mean_displacement_px"] = "0.5"
    else:
        data["events"] = json.loads(events)
    triage.write_text(json.dumps(data))
    report = write_fleet_report(batch, tmp_path / "report")  # before: AttributeError
    rows = _rows(parse(report.index))
    assert rows[name].attrs["data-damaged"] == "1"
    assert "damaged triage file" in rows[name].content()


def test_a_row_edited_out_of_the_table_is_said_and_a_row_cut_short_is_damaged(
    fleet: dict[str, Path], tmp_path: Path
) -> None:
    # before: both recordings vanished from the report, "2 recordings (0 damaged)" (audit)
    batch = tmp_path / "batch"
    shutil.copytree(fleet["out"], batch)
    table = batch / "batch.csv"
    lines = table.read_text().splitlines(keepends=True)
    header, rows = lines[0], {line.split(",")[0]: line for line in lines[1:]}
    assert {"idle", "slow", "torn"} <= set(rows)
    cut = rows["idle"][: rows["idle"].index(",", rows["idle"].index(",") + 1)] + "\n"
    table.write_text(header + rows["torn"] + cut)  # slow edited out; idle's row cut short
    out = invoke("report", str(batch), "-o", str(tmp_path / "r"))
    assert out.exit_code == 0, out.output
    assert (
        f"zsd-replay: warning: {batch}: 1 triage files that batch.csv does not name are left "
        "out of the report" in out.stderr
    )
    assert out.stderr.rstrip().endswith(": slow.triage.json")
    shown = _rows(parse(tmp_path / "r" / INDEX_NAME))
    assert set(shown) == {"idle", "torn"}
    assert shown["idle"].attrs["data-damaged"] == "1"
    assert "cut short" in shown["idle"].content()


def test_a_folder_without_a_batch_table_is_one_error(tmp_path: Path) -> None:
    from zsd_replay.errors import ZsdError

    with pytest.raises(ZsdError, match="no batch table"):
        write_fleet_report(tmp_path, tmp_path / "report")


def test_the_report_command_rebuilds_it_from_the_batch_folder(
    fleet: dict[str, Path], tmp_path: Path
) -> None:
    out = invoke("report", str(fleet["out"]), "-o", str(tmp_path / "r"))
    assert out.exit_code == 0, out.output
    assert "3 recordings (1 damaged), 0 cuts" in out.output
    index = tmp_path / "r" / INDEX_NAME
    assert index.read_bytes() == (fleet["report"] / INDEX_NAME).read_bytes()
    missing = invoke("report", str(tmp_path / "nothing"), "-o", str(tmp_path / "r2"))
    assert missing.exit_code == 1 and missing.output.count("\n") == 1
    assert "no batch table" in missing.output


def test_the_view_commands_carry_the_vehicle_file_the_report_is_given(
    fleet: dict[str, Path], tmp_path: Path
) -> None:
    """A batch run with --vehicle (its detector overrides, its gate) is looked at with the
    same file: each command the report shows says it, instead of the profile's name."""
    vehicle = Path(__file__).parents[2] / "configs" / "vehicles" / "example.toml"
    out = invoke("report", str(fleet["out"]), "-o", str(tmp_path / "r"), "--vehicle", str(vehicle))
    assert out.exit_code == 0, out.output
    index = parse(tmp_path / "r" / INDEX_NAME)
    commands = [c.content() for c in index.all("code")]
    page = parse(tmp_path / "r" / "rec" / "idle.html")
    commands += [c.content() for c in page.all("code") if "zsd-replay view" in c.content()]
    assert len(commands) > 2
    assert all(f"--vehicle {vehicle}" in c and "--profile" not in c for c in commands)
    # without it, the commands are as the batch's own report wrote them
    plain = [c.content() for c in parse(fleet["report"] / INDEX_NAME).all("code")]
    assert plain and not any("--vehicle" in c for c in plain)


def test_a_vehicle_file_given_relative_is_written_absolute_in_the_view_commands(
    fleet: dict[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # the commands are run from anywhere; "--vehicle example.toml" worked only from its folder
    folder = Path(__file__).parents[2] / "configs" / "vehicles"
    monkeypatch.chdir(folder)
    out = invoke(
        "report", str(fleet["out"]), "-o", str(tmp_path / "r"), "--vehicle", "example.toml"
    )
    assert out.exit_code == 0, out.output
    commands = [c.content() for c in parse(tmp_path / "r" / INDEX_NAME).all("code")]
    assert commands
    assert all(shlex.split(c)[-1] == str(folder / "example.toml") for c in commands)


def test_the_moments_worth_a_look_link_every_event_held_back_first(
    fleet: dict[str, Path],
) -> None:
    index = parse(fleet["report"] / INDEX_NAME)
    moments = index.all("tr", class_="moment")
    [totals] = index.all("p", id="totals")
    assert len(moments) == int(totals.attrs["data-events"])
    kinds = [tr.attrs["data-kind"] for tr in moments]
    assert kinds[0] == "gate_suppression"
    held = [i for i, k in enumerate(kinds) if k == "gate_suppression"]
    assert held == list(range(len(held)))  # every held-back brake before anything else
    for tr in moments:
        [link] = tr.all("a")
        page, anchor = link.attrs["href"].split("#")
        rows = parse(fleet["report"] / page).all("tr", id=anchor)
        assert len(rows) == 1 and rows[0].attrs["data-kind"] == tr.attrs["data-kind"]


def test_a_recording_without_a_camera_frame_is_a_damaged_row(
    fleet: dict[str, Path], tmp_path: Path
) -> None:
    # It replayed "fine" to 0 frames and sorted last, as the healthiest row of all.
    batch = tmp_path / "batch"
    shutil.copytree(fleet["out"], batch)
    triage = triage_path(batch, "slow")
    data = json.loads(triage.read_text("utf-8"))
    data["frames"] = 0
    triage.write_text(json.dumps(data), "utf-8")
    report = write_fleet_report(batch, tmp_path / "report")
    rows = _rows(parse(report.index))
    assert rows["slow"].attrs["data-damaged"] == "1"
    assert "no camera frame" in rows["slow"].content()


def test_a_batch_run_on_relative_paths_is_reported_from_anywhere_and_a_lost_cut_is_exit_3(
    fleet: dict[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "day" / "fleet").mkdir(parents=True)
    shutil.copy(fleet["recs"] / "idle.mcap", tmp_path / "day" / "fleet" / "idle.mcap")
    monkeypatch.chdir(tmp_path / "day")
    one = invoke("batch", "fleet/idle.mcap", "-o", "out")
    assert one.exit_code == 0
    assert "1 recording, 1 replayed, 0 failed" in one.output and " on 1 pool worker," in one.output
    assert Path(_table(Path("out") / "batch.csv")["idle"]["path"]).is_absolute()
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)  # the paths the batch was given mean nothing from here
    done = invoke("report", str(tmp_path / "day" / "out"), "-o", "rep", "--cuts")
    assert done.exit_code == 0, done.output
    assert "cut failed" not in done.output and list((elsewhere / "rep" / "cuts").glob("*.rrd"))
    (tmp_path / "day" / "fleet" / "idle.mcap").unlink()
    lost = invoke("report", str(tmp_path / "day" / "out"), "-o", "rep2", "--cuts")
    assert lost.exit_code == 3 and "cut failed" in lost.output
    recording = str(tmp_path / "day" / "fleet" / "idle.mcap")
    assert lost.output.count(recording) == lost.output.count("cut failed")  # named once each
    assert (elsewhere / "rep2" / INDEX_NAME).exists()  # the report itself is written


def test_report_cuts_say_whose_events_they_cut_on_a_terminal(
    fleet: dict[str, Path], tmp_path: Path
) -> None:
    # each cut is a replay of its window: minutes on a fleet, and nothing was shown
    from tests.terminal import on_terminal

    code, said = on_terminal("report", str(fleet["out"]), "-o", str(tmp_path / "r"), "--cuts")
    assert code == 0, said
    assert b"cutting the events of idle..." in said


def test_a_start_counted_from_0_is_shown_as_no_clock_not_1970() -> None:
    # an import's log times count from its first frame: it showed 1970-01-01 00:00:00
    from zsd_replay.report.fleet import _utc

    assert _utc(0) == "-" and _utc(400_000_000) == "-"
    assert _utc(1_781_000_000_000_000_000) == "2026-06-09 10:13:20"
