"""`events --cuts`: one .rrd per event, each holding its event's window of frames only."""

from __future__ import annotations

import json
from pathlib import Path

from tests.desk_data import DeskData, desk_data, invoke
from tests.recording.test_recover import rerun_env  # noqa: F401  (fixture)
from zsd_replay import viewer
from zsd_replay.report.cuts import cut_window

FPS = 25


def _image_rows(path: Path) -> int:
    from rerun.chunk import RrdReader

    return sum(
        chunk.num_rows
        for chunk in RrdReader(path).stream()
        if not chunk.is_static and chunk.entity_path.lstrip("/") == viewer.IMAGE
    )


def test_events_cuts_writes_one_rrd_per_event_with_its_window(
    tmp_path: Path,
    rerun_env: dict[str, str],  # noqa: F811
) -> None:
    data: DeskData = desk_data()
    out = invoke("events", str(data.idle), "--cuts", str(tmp_path / "cuts"), "--json")
    assert out.exit_code == 0, out.output
    payload = json.loads(out.output)
    events, cuts = payload["events"], [Path(p) for p in payload["cuts"]]
    assert events and len(cuts) == len(events)
    assert [c.name for c in cuts] == [
        f"idle.event{i:02d}.{e['kind']}.rrd" for i, e in enumerate(events, start=1)
    ]
    for event, cut in zip(events, cuts, strict=True):
        start, end = cut_window(event["start_ns"], event["end_ns"], payload["recording_start"])
        frames = _image_rows(cut)
        assert 0 < frames <= round((end - start) / 1e9 * FPS) + 1


def test_a_cut_holds_only_its_window(
    tmp_path: Path,
    rerun_env: dict[str, str],  # noqa: F811
) -> None:
    from zsd_replay.config import load_profile
    from zsd_replay.recording import RecordingReader
    from zsd_replay.replay.review import review_recording
    from zsd_replay.report.cuts import write_event_cuts

    data: DeskData = desk_data()
    cfg = load_profile("default")
    with data.idle.open("rb") as f:
        reader = RecordingReader(f)
        review = review_recording(reader, cfg, overlay=False)
        cuts = write_event_cuts(reader, cfg, review.events, tmp_path, stem="idle", pad_s=0.2)
    assert len(cuts) == len(review.events) > 0
    for cut, event in zip(cuts, review.events, strict=True):
        assert cut.start_ns <= event.start_ns and cut.end_ns >= event.end_ns
        frames = _image_rows(cut.path)
        inside = sum(1 for r in review.results if cut.start_ns <= r.log_time < cut.end_ns)
        assert frames == inside < review.frames


def test_events_cuts_on_a_missing_recording_is_one_line(tmp_path: Path) -> None:
    out = invoke("events", str(tmp_path / "nope.mcap"), "--cuts", str(tmp_path / "cuts"))
    assert out.exit_code == 1
    assert out.output.count("\n") == 1 and "nope.mcap" in out.output
    assert not (tmp_path / "cuts").exists()


def test_batch_cuts_need_a_report(tmp_path: Path) -> None:
    data: DeskData = desk_data()
    out = invoke("batch", str(data.idle), "-o", str(tmp_path / "out"), "--cuts")
    assert out.exit_code == 1 and "--report" in out.output
    assert not (tmp_path / "out").exists()
