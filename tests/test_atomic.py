"""Outputs are whole or absent: a failed, or killed, run leaves the previous file as it was."""

from __future__ import annotations

import os
import shutil
import signal
import stat
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

from tests.recgen import last_chunk
from tests.replay.test_batch import full_disk  # noqa: F401  (fixture)
from zsd_replay.atomic import (
    TMP_SUFFIX,
    atomic_binary,
    atomic_path,
    atomic_text,
    write_bytes,
    write_text,
)
from zsd_replay.cli import main
from zsd_replay.errors import OutputError, ZsdError
from zsd_replay.recording import RecordingReader

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "recordings" / "idle_false_brake.mcap"


def test_a_write_that_fails_leaves_the_previous_file_and_no_temporary(tmp_path: Path) -> None:
    target = tmp_path / "out.txt"
    target.write_text("previous\n")
    with pytest.raises(RuntimeError), atomic_text(target) as stream:
        stream.write("half of the new content")
        raise RuntimeError("the run failed")
    assert target.read_text() == "previous\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]


def test_a_write_that_succeeds_replaces_the_file_with_the_usual_mode(tmp_path: Path) -> None:
    target = tmp_path / "out.bin"
    target.write_bytes(b"old")
    with atomic_binary(target) as stream:
        stream.write(b"new")
    assert target.read_bytes() == b"new"
    umask = os.umask(0)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.bin"]


def test_a_folder_that_does_not_exist_is_one_line(tmp_path: Path) -> None:
    with pytest.raises(ZsdError, match="no such folder"):
        write_text(tmp_path / "nope" / "out.txt", "x")


def test_replay_killed_midway_leaves_the_previous_results_whole(tmp_path: Path) -> None:
    out = tmp_path / "results.mcap"
    lines = tmp_path / "results.jsonl"
    runner = CliRunner()
    first = runner.invoke(main, ["replay", str(SAMPLE), "-o", str(out), "--jsonl", str(lines)])
    assert first.exit_code == 0, first.output
    before = (out.read_bytes(), lines.read_bytes())
    proc = subprocess.Popen(
        [sys.executable, "-m", "zsd_replay", "replay", str(SAMPLE), "-o", str(out),
         "--jsonl", str(lines)],
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 60
        # Kill once the new results are being written (a temporary with content exists).
        while not any(p.stat().st_size > 0 for p in tmp_path.glob(f".*{TMP_SUFFIX}")):
            assert proc.poll() is None, "replay finished before it could be killed"
            assert time.monotonic() < deadline
            time.sleep(0.01)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(30)
    finally:
        proc.kill()
        proc.wait(30)
    assert (out.read_bytes(), lines.read_bytes()) == before
    assert RecordingReader(out.open("rb")).report.complete


def test_replay_of_a_damaged_recording_fails_unless_allowed_and_writes_nothing(
    tmp_path: Path,
) -> None:
    data = SAMPLE.read_bytes()
    start, length = last_chunk(data)
    torn = tmp_path / "torn.mcap"
    torn.write_bytes(data[: start + length // 2])
    out = tmp_path / "results.mcap"
    lines = tmp_path / "results.jsonl"
    runner = CliRunner()
    args = ["replay", str(torn), "-o", str(out), "--jsonl", str(lines)]
    refused = runner.invoke(main, args)
    assert refused.exit_code == 1
    assert "the recording is damaged" in refused.output and "--allow-damaged" in refused.output
    assert not out.exists() and not lines.exists()
    assert not list(tmp_path.glob(f".*{TMP_SUFFIX}"))
    allowed = runner.invoke(main, [*args, "--allow-damaged"])
    assert allowed.exit_code == 0, allowed.output
    assert "zsd-replay: warning:" in allowed.stderr
    assert "warning" not in allowed.stdout
    assert RecordingReader(out.open("rb")).report.complete


def test_check_update_and_import_write_through_the_same_helper(tmp_path: Path) -> None:
    # A recording copied with its expected outputs; --update rewrites them whole.
    for path in ROOT.glob("recordings/static_osd*"):
        shutil.copy(path, tmp_path / path.name)
    expected = tmp_path / "static_osd.default.expected.tsv"
    expected.write_text(expected.read_text().replace("static", "moving", 3))
    result = CliRunner().invoke(
        main, ["check", str(tmp_path / "static_osd.mcap"), "--profile", "default", "--update"]
    )
    assert result.exit_code == 0, result.output
    assert expected.read_text() == (ROOT / "recordings" / expected.name).read_text()
    assert not list(tmp_path.glob(f".*{TMP_SUFFIX}"))


def test_replay_allowed_past_a_corrupt_chunk_of_a_whole_file_leaves_it_out(tmp_path: Path) -> None:
    data = bytearray(SAMPLE.read_bytes())
    start, length = last_chunk(bytes(data))
    data[start + length - 20] ^= 0xFF  # inside the compressed data
    broken = tmp_path / "flipped.mcap"
    broken.write_bytes(bytes(data))
    runner = CliRunner()
    refused = runner.invoke(main, ["replay", str(broken)])
    assert refused.exit_code == 1 and "corrupt" in refused.output
    allowed = runner.invoke(main, ["replay", str(broken), "--allow-damaged"])
    assert allowed.exit_code == 0, allowed.output
    assert "CHUNK at byte" in allowed.stderr and "does not decompress" in allowed.stderr


def _null_device(folder: Path) -> Path:
    """A character device like /dev/null in ``folder`` (the real one is the machine's)."""
    node = folder / "null"
    try:
        os.mknod(node, 0o666 | stat.S_IFCHR, os.makedev(1, 3))
    except PermissionError:
        pytest.skip("making a device node needs root")
    return node


def test_a_device_is_written_into_and_stays_a_device(tmp_path: Path) -> None:
    node = _null_device(tmp_path)
    result = CliRunner().invoke(main, ["replay", str(SAMPLE), "--jsonl", str(node)])
    assert result.exit_code == 0, result.output
    assert stat.S_ISCHR(node.lstat().st_mode)  # before, a regular file named "null"
    write_text(node, "x")
    assert stat.S_ISCHR(node.lstat().st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["null"]


def test_a_fifo_is_written_into_and_its_reader_gets_every_line(tmp_path: Path) -> None:
    fifo = tmp_path / "results.fifo"
    os.mkfifo(fifo)
    got: list[bytes] = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_bytes()), daemon=True)
    reader.start()
    result = CliRunner().invoke(main, ["replay", str(SAMPLE), "--jsonl", str(fifo)])
    reader.join(timeout=60)
    if reader.is_alive():  # nothing was written into the FIFO: let its reader go
        os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
    assert result.exit_code == 0, result.output
    assert stat.S_ISFIFO(fifo.lstat().st_mode)
    lines = got[0].decode().splitlines()
    assert len(lines) > 10 and all(line.startswith("{") for line in lines)


def test_our_own_stdout_is_written_where_it_is_redirected_and_appended_to(
    tmp_path: Path,
) -> None:
    log = tmp_path / "log.txt"
    log.write_text("an earlier line of the log\n")
    stdout_link = tmp_path / "stdout"  # what /dev/stdout is: a link to /proc/self/fd/1
    stdout_link.symlink_to("/proc/self/fd/1")
    exe = Path(sys.executable).with_name("zsd-replay")
    with log.open("a") as appended:  # >> log.txt
        done = subprocess.run(
            [str(exe), "replay", str(SAMPLE), "--jsonl", str(stdout_link)],
            stdout=appended, stderr=subprocess.PIPE, text=True, timeout=120, check=False,
        )  # fmt: skip
    assert done.returncode == 0, done.stderr
    text = log.read_text()
    # before: the log was replaced by the JSON lines, the summary lost with the old file
    assert text.startswith("an earlier line of the log\n")
    assert text.count('{"frame"') > 10 and "digest:" in text
    assert stdout_link.is_symlink()


def test_a_link_to_a_file_not_there_yet_makes_that_file(tmp_path: Path) -> None:
    (tmp_path / "real").mkdir()
    link = tmp_path / "link.txt"
    link.symlink_to(tmp_path / "real" / "new.txt")
    write_text(link, "new\n")
    assert link.is_symlink() and (tmp_path / "real" / "new.txt").read_text() == "new\n"


def _through_atomic_path(path: Path) -> None:
    with atomic_path(path) as tmp:
        tmp.write_bytes(b"rrd")


@pytest.mark.parametrize(
    "write",
    [
        lambda p: write_text(p, "new\n"),
        lambda p: write_bytes(p, b"new"),
        _through_atomic_path,
    ],
    ids=["text", "binary", "path"],
)
@pytest.mark.parametrize("folder", ["missing", "a file"])
def test_a_link_whose_target_folder_is_not_there_is_refused_and_left_a_link(
    tmp_path: Path, write, folder: str
) -> None:
    """It was replaced by a regular file: the temporary file renamed over the link."""
    if folder == "a file":
        (tmp_path / "notes").write_text("a file, not a folder\n")
        target, says = tmp_path / "notes" / "new.txt", "is not a folder"
    else:
        target, says = tmp_path / "missing" / "new.txt", "does not exist"
    link = tmp_path / "link.txt"
    link.symlink_to(target)
    before = sorted(p.name for p in tmp_path.iterdir())
    with pytest.raises(OutputError) as caught:
        write(link)
    message = str(caught.value)
    assert "\n" not in message and message.startswith(f"{link}: cannot write: a link to ")
    assert f"whose folder {str(target.parent)!r} {says}" in message
    assert link.is_symlink() and os.readlink(link) == str(target)  # the link, as it was
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # no temporary, no folder
    assert not (tmp_path / "missing").exists()


def test_a_loop_of_links_is_refused_and_left_as_it_is(tmp_path: Path) -> None:
    a, b = tmp_path / "a.txt", tmp_path / "b.txt"
    a.symlink_to(b)
    b.symlink_to(a)
    with pytest.raises(OutputError, match="a loop of symbolic links"):
        write_text(a, "new\n")
    assert os.readlink(a) == str(b) and os.readlink(b) == str(a)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "b.txt"]


def test_replay_to_a_link_into_a_missing_folder_is_one_line_and_keeps_the_link(
    tmp_path: Path,
) -> None:
    link = tmp_path / "out.mcap"
    link.symlink_to(tmp_path / "gone" / "out.mcap")
    result = CliRunner().invoke(main, ["replay", str(SAMPLE), "-o", str(link)])
    assert result.exit_code == 1
    assert result.stderr.count("\n") == 1
    assert f"whose folder {str(tmp_path / 'gone')!r} does not exist" in result.stderr
    assert link.is_symlink() and not (tmp_path / "gone").exists()


def test_a_symlink_is_followed_and_stays_a_link(tmp_path: Path) -> None:
    (tmp_path / "real").mkdir()
    target = tmp_path / "real" / "target.txt"
    target.write_text("old\n")
    link = tmp_path / "link.txt"
    link.symlink_to(target)
    write_text(link, "new\n")
    assert link.is_symlink() and link.resolve() == target
    assert target.read_text() == "new\n"
    with pytest.raises(RuntimeError), atomic_text(link) as stream:
        stream.write("half")
        raise RuntimeError("the run failed")
    assert target.read_text() == "new\n"  # still whole through the link
    assert sorted(p.name for p in (tmp_path / "real").iterdir()) == ["target.txt"]


def test_a_recover_that_reads_nothing_keeps_the_file_at_its_output(tmp_path: Path) -> None:
    keep = tmp_path / "keep.mcap"
    shutil.copy(SAMPLE, keep)
    torn = tmp_path / "torn.mcap"
    torn.write_bytes(SAMPLE.read_bytes()[:100])
    result = CliRunner().invoke(main, ["recover", str(torn), "-o", str(keep)])
    assert result.exit_code == 1
    assert keep.read_bytes() == SAMPLE.read_bytes()  # before, it was gone
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.mcap", "torn.mcap"]


@pytest.mark.parametrize("command", ["synth", "replay", "check"])
def test_a_full_disk_is_one_line_and_the_earlier_output_stays(
    full_disk: Path,  # noqa: F811  (the fixture)
    tmp_path: Path,
    command: str,
) -> None:
    out = full_disk / "out.mcap"
    out.write_bytes(b"an earlier output\n")
    if command == "synth":
        args = ["synth", "idle", "-o", str(out), "--seconds", "3"]
    elif command == "replay":
        args = ["replay", str(SAMPLE), "--jsonl", str(out)]
    else:  # the expected outputs of a recording on the full disk
        (full_disk / "filler").write_bytes(bytes(0))  # room for the recording
        rec = full_disk / "r.mcap"
        shutil.copyfile(SAMPLE, rec)
        args = ["check", str(rec), "--update"]
    room = shutil.disk_usage(full_disk).free - 2_000
    (full_disk / "filler2").write_bytes(bytes(max(room, 0)))  # a few kB left
    result = CliRunner().invoke(main, args)
    # before: a chained traceback of some 80 lines ending in OSError: [Errno 28]
    assert result.exit_code == 1, result.output
    assert "No space left on device" in result.stderr and result.stderr.count("\n") == 1
    assert out.read_bytes() == b"an earlier output\n"
    assert not list(full_disk.glob(".*.tmp"))
