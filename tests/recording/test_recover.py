from __future__ import annotations

import io
import os
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from tests.recording.conftest import Written, can_and_camera, write_recording
from zsd_replay.cli import main
from zsd_replay.recording import RecordingReader, recover, topics
from zsd_replay.recording.recover import RecoverOutcome

RERUN = Path(sys.executable).parent / "rerun"


@pytest.fixture(scope="session")
def rerun_env(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    """An environment with its own HOME where rerun's analytics are off (no first-run notice)."""
    if not RERUN.exists():
        pytest.skip(f"rerun CLI not found at {RERUN}")
    home = tmp_path_factory.mktemp("rerun_home")
    env = {**os.environ, "HOME": str(home), "XDG_CONFIG_HOME": str(home / ".config")}
    subprocess.run([str(RERUN), "analytics", "disable"], env=env, check=True, capture_output=True)
    return env


def _rerun(env: dict[str, str], *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(RERUN), *args], env=env, capture_output=True, text=True, timeout=120, check=False
    )


def _torn_mid_chunk(data: bytes) -> bytes:
    from mcap.reader import make_reader

    summary = make_reader(io.BytesIO(data)).get_summary()
    assert summary is not None
    chunk = summary.chunk_indexes[len(summary.chunk_indexes) // 2]
    return data[: chunk.chunk_start_offset + chunk.chunk_length // 2]


def test_recover_library_copies_everything_readable(small_chunks_file) -> None:
    data, items = small_chunks_file
    torn = _torn_mid_chunk(data)
    dst = io.BytesIO()
    report = recover(io.BytesIO(torn), dst)
    assert report.outcome is RecoverOutcome.SOME_LOST
    fixed = RecordingReader(io.BytesIO(dst.getvalue()))
    assert fixed.report.complete
    assert fixed.metadata() == RecordingReader(io.BytesIO(data)).metadata()
    assert fixed.config_text() == RecordingReader(io.BytesIO(data)).config_text()
    got = list(fixed.messages())
    assert len(got) == report.messages_written == report.read.messages_recovered
    want = {(w.topic, w.log_time): w.message for w in items}
    assert all(want[(m.topic, m.log_time)] == m.message for m in got)


def test_a_lost_first_chunk_keeps_the_messages_of_the_others_through_the_summary(
    small_chunks_file,
) -> None:
    # The first chunk defines every channel; a flipped byte in it loses its messages, and
    # the later chunks' messages were lost with it for want of their channels, though the
    # summary (its CRC intact) defines them all.
    from mcap.reader import make_reader

    data, items = small_chunks_file
    summary = make_reader(io.BytesIO(data)).get_summary()
    assert summary is not None and len(summary.chunk_indexes) > 2
    first = summary.chunk_indexes[0]
    flipped = bytearray(data)
    at = first.chunk_start_offset + first.chunk_length // 2
    flipped[at : at + 16] = bytes(b ^ 0xFF for b in flipped[at : at + 16])
    dst = io.BytesIO()
    report = recover(io.BytesIO(bytes(flipped)), dst)
    assert report.outcome is RecoverOutcome.SOME_LOST
    got = list(RecordingReader(io.BytesIO(dst.getvalue())).messages())
    in_first = first.message_end_time
    want = {(w.topic, w.log_time): w.message for w in items if w.log_time > in_first}
    assert {(m.topic, m.log_time) for m in got} >= set(want)
    assert all(want[(m.topic, m.log_time)] == m.message for m in got if m.log_time > in_first)
    assert any("taken from the summary" in n for n in report.read.notes)


def test_a_recovered_file_says_what_it_lost_and_commands_say_so(
    tmp_path: Path, small_chunks_file
) -> None:
    # Rewritten whole, it read as complete everywhere: the recorder's restart recovery of
    # a killed segment left no trace of the loss but one status message (an audit).
    from zsd_replay.recording.recover import recovered_loss

    data, _ = small_chunks_file
    torn = tmp_path / "torn.mcap"
    torn.write_bytes(_torn_mid_chunk(data))
    fixed = tmp_path / "fixed.mcap"
    runner = CliRunner()
    assert runner.invoke(main, ["recover", str(torn), "-o", str(fixed)]).exit_code == 3
    reader = RecordingReader(fixed.open("rb"))
    assert reader.report.complete
    lost = recovered_loss(reader)
    assert lost is not None and "torn" in lost
    info = runner.invoke(main, ["info", str(fixed)])
    assert "recovered: rewritten after a loss" in info.output
    whole = tmp_path / "whole.mcap"
    whole.write_bytes(data)
    again = tmp_path / "again.mcap"
    assert runner.invoke(main, ["recover", str(whole), "-o", str(again)]).exit_code == 0
    assert recovered_loss(RecordingReader(again.open("rb"))) is None  # nothing lost: no mark


def test_recover_cli_exit_codes(tmp_path: Path, small_chunks_file) -> None:
    data, _ = small_chunks_file
    whole = tmp_path / "whole.mcap"
    whole.write_bytes(data)
    torn = tmp_path / "torn.mcap"
    torn.write_bytes(_torn_mid_chunk(data))
    header_only = tmp_path / "header_only.mcap"
    header_only.write_bytes(data[:400])  # magic, header, metadata, torn config attachment
    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(b"not an mcap file at all")
    runner = CliRunner()

    ok = runner.invoke(main, ["recover", str(whole), "-o", str(tmp_path / "a.mcap")])
    assert ok.exit_code == 0, ok.output
    assert "nothing lost" in ok.output and "unreadable" not in ok.output
    some = runner.invoke(main, ["recover", str(torn), "-o", str(tmp_path / "b.mcap")])
    assert some.exit_code == 3, some.output
    assert "CHUNK at byte" in some.output and "torn:" in some.output
    assert "lost: 1 CHUNK; messages (how many is unreadable) over" in some.output
    none = runner.invoke(main, ["recover", str(header_only), "-o", str(tmp_path / "c.mcap")])
    assert none.exit_code == 1, none.output
    assert not (tmp_path / "c.mcap").exists()
    bad = runner.invoke(main, ["recover", str(garbage), "-o", str(tmp_path / "d.mcap")])
    assert bad.exit_code == 1
    assert str(garbage) in bad.output and "not an MCAP file" in bad.output
    assert RecordingReader((tmp_path / "b.mcap").open("rb")).report.complete


def test_recovered_file_passes_rerun_mcap_check(
    tmp_path: Path, small_chunks_file, rerun_env: dict[str, str]
) -> None:
    data, _ = small_chunks_file
    src = tmp_path / "torn.mcap"
    src.write_bytes(_torn_mid_chunk(data))
    fixed = tmp_path / "fixed.mcap"
    assert CliRunner().invoke(main, ["recover", str(src), "-o", str(fixed)]).exit_code == 3
    result = _rerun(rerun_env, "mcap", "check", str(fixed))
    assert result.returncode == 0, result.stdout + result.stderr
    rows = [line.split() for line in result.stdout.splitlines() if topics.CAN_RAW in line
            or topics.CAMERA_IMAGE in line]  # fmt: skip
    assert len(rows) == 2 and all(row[0] == "ok" for row in rows), result.stdout


def test_rerun_converts_the_camera_topic_to_images(
    tmp_path: Path, rerun_env: dict[str, str]
) -> None:
    items: list[Written] = can_and_camera(60, every=20)
    n_images = sum(1 for w in items if w.topic == topics.CAMERA_IMAGE)
    assert n_images == 3
    mcap = tmp_path / "rec.mcap"
    mcap.write_bytes(write_recording(items))
    rrd = tmp_path / "rec.rrd"
    converted = _rerun(rerun_env, "mcap", "convert", str(mcap), "-o", str(rrd))
    assert converted.returncode == 0, converted.stderr
    printed = _rerun(rerun_env, "rrd", "print", str(rrd))
    assert printed.returncode == 0, printed.stderr
    image_chunks = [
        line
        for line in printed.stdout.splitlines()
        if f"- {topics.CAMERA_IMAGE} -" in line and "EncodedImage:blob" in line
    ]
    assert image_chunks, printed.stdout
    assert sum(int(line.split(" with ")[1].split()[0]) for line in image_chunks) == n_images
