"""`check --junit` read back by a JUnit XML parser, and `check --report` before and after."""

from __future__ import annotations

import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from tests.desk_data import invoke
from tests.framegen import clip
from tests.recgen import write_recording
from tests.report.pages import parse
from zsd_replay.replay.check import check_recordings
from zsd_replay.replay.regression import expected_path

FRAMES = 12
CHANGED = (8, 9, 11)


@pytest.fixture(scope="module")
def checked(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Two recordings with expected outputs (one edited on three frames) and a torn one."""
    folder = tmp_path_factory.mktemp("ci")
    motion = lambda i: (0.5 * i if i > 6 else 0.0, 0.0)  # noqa: E731
    write_recording(folder / "stop.mcap", clip(motion, frames=FRAMES), speed=lambda i: 0.0)
    write_recording(
        folder / "parked.mcap",
        clip(lambda i: (0.0, 0.0), frames=FRAMES, seed=1),
        speed=lambda i: 0.0,
    )
    assert (
        check_recordings(
            [folder / "stop.mcap", folder / "parked.mcap"], profiles=("default",), update=True
        ).exit_code
        == 0
    )
    target = expected_path(folder / "stop.mcap", "default")
    lines = target.read_text(encoding="utf-8").split("\n")
    columns = lines[7].split("\t")
    state = columns.index("state")
    for frame in CHANGED:  # as if the detector had read these frames otherwise before
        cells = lines[8 + frame].split("\t")
        cells[state] = "static" if cells[state] != "static" else "vibration"
        lines[8 + frame] = "\t".join(cells)
    target.write_text("\n".join(lines), encoding="utf-8")
    whole = (folder / "parked.mcap").read_bytes()
    (folder / "torn.mcap").write_bytes(whole[: len(whole) // 3])
    shutil.copy(
        expected_path(folder / "parked.mcap", "default"),
        expected_path(folder / "torn.mcap", "default"),
    )
    junit, report = folder / "out" / "check.xml", folder / "out" / "report"
    (folder / "out").mkdir()
    result = invoke(
        "check", str(folder), "--profile", "default", "--junit", str(junit), "--report", str(report)
    )
    assert result.exit_code == 1, result.output
    assert "torn.mcap [default]: ERROR" in result.output
    return {"folder": folder, "junit": junit, "report": report}


def test_junit_has_a_case_per_recording_a_failure_and_an_error(checked: dict[str, Path]) -> None:
    root = ET.parse(checked["junit"]).getroot()
    assert root.tag == "testsuites"
    [suite] = root.findall("testsuite")
    cases = {c.get("classname"): c for c in suite.findall("testcase")}
    assert set(cases) == {"recordings.parked", "recordings.stop", "recordings.torn"}
    assert (suite.get("tests"), suite.get("failures"), suite.get("errors")) == ("3", "1", "1")
    assert all(c.get("name") == "default" for c in cases.values())
    assert list(cases["recordings.parked"]) == []  # passed
    [failure] = cases["recordings.stop"].findall("failure")
    message = failure.get("message") or ""
    assert f"state changed on {len(CHANGED)} of {FRAMES} frames" in message
    assert "frames " + ", ".join(str(f) for f in CHANGED) in message
    for frame in CHANGED:
        assert f"frame {frame} at" in (failure.text or "")
    [error] = cases["recordings.torn"].findall("error")
    assert "torn.mcap" in (error.get("message") or "")
    assert not cases["recordings.torn"].findall("failure")


def test_the_html_report_shows_the_changed_frames_before_and_after(
    checked: dict[str, Path],
) -> None:
    index = parse(checked["report"] / "index.html")
    rows = {
        tr.attrs["data-recording"]: tr for tr in index.all("tr") if "data-recording" in tr.attrs
    }
    assert {k: v.attrs["data-status"] for k, v in rows.items()} == {
        "parked": "ok",
        "stop": "differs",
        "torn": "error",
    }
    assert "DAMAGED" in rows["torn"].content()
    [link] = rows["stop"].all("a")
    page = parse(checked["report"] / link.attrs["href"])
    changed = page.all("tr", class_="changed")
    assert [int(tr.attrs["data-frame"]) for tr in changed] == list(CHANGED)
    for tr in changed:
        before, after = [td.attrs["data-state"] for td in tr.all("td") if "data-state" in td.attrs]
        assert before != after
        assert tr.all("img", class_="thumb")
    assert page.all("div", id="before") and page.all("div", id="after")


def test_without_keep_going_an_unreadable_recording_still_stops_the_check(
    checked: dict[str, Path],
) -> None:
    from zsd_replay.errors import ZsdError

    with pytest.raises(ZsdError, match=r"torn\.mcap"):
        check_recordings([checked["folder"] / "torn.mcap"], profiles=("default",))
    report = check_recordings(
        [checked["folder"] / "torn.mcap"], profiles=("default",), keep_going=True
    )
    [entry] = report.entries
    assert entry.failed and entry.to_json()["status"] == "error"
    assert "torn.mcap" in entry.to_json()["error"] and report.exit_code == 1


def test_a_junit_file_in_a_missing_folder_is_refused_before_the_check_runs(
    tmp_path: Path,
) -> None:
    target = tmp_path / "nowhere" / "check.xml"
    # No recording exists either: the folder is said first, before any recording is looked at.
    result = invoke("check", str(tmp_path / "absent.mcap"), "--junit", str(target))
    assert result.exit_code == 1
    assert f"{target}: cannot write: no such folder" in result.output
    assert not target.parent.exists()
