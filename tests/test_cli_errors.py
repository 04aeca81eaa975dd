"""What the command line does with a mistake: one line, nothing of the user's lost."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner

from zsd_replay.cli import main

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "recordings" / "static_osd.mcap"


def run(*args: str) -> tuple[int, str, str]:
    result = CliRunner().invoke(main, list(args))
    return result.exit_code, result.stdout, result.stderr


@pytest.fixture
def sample(tmp_path: Path) -> Path:
    path = tmp_path / "rec.mcap"
    shutil.copyfile(SAMPLE, path)
    return path


@pytest.mark.parametrize(
    "args",
    [
        ["replay", "{rec}", "-o", "{rec}"],
        ["replay", "{rec}", "--jsonl", "{rec}"],
        ["view", "{rec}", "--save", "{rec}"],
        ["check", "{rec}", "--junit", "{rec}"],
        ["import", "{rec}", "-o", "{rec}"],
    ],
    ids=["replay-o", "replay-jsonl", "view-save", "check-junit", "import-o"],
)
def test_an_output_that_is_the_input_is_refused_and_the_input_kept(sample: Path, args) -> None:
    before = sample.read_bytes()
    code, _out, err = run(*(a.format(rec=sample) for a in args))
    assert code == 1
    assert err.count("\n") == 1 and "would destroy the input" in err
    assert sample.read_bytes() == before


def test_the_same_input_under_another_name_is_still_the_input(sample: Path) -> None:
    link = sample.with_name("link.mcap")
    link.symlink_to(sample)
    before = sample.read_bytes()
    code, _, err = run("replay", str(sample), "-o", str(link))
    assert code == 1 and "would destroy the input" in err
    assert sample.read_bytes() == before


def test_an_expected_output_given_as_the_junit_file_is_refused(tmp_path: Path) -> None:
    for f in ROOT.joinpath("recordings").glob("static_osd.*"):
        shutil.copyfile(f, tmp_path / f.name)
    expected = tmp_path / "static_osd.default.expected.tsv"
    before = expected.read_bytes()
    code, _, err = run("check", str(tmp_path / "static_osd.mcap"), "--junit", str(expected))
    assert code == 1 and "would destroy the input" in err
    assert expected.read_bytes() == before


def test_one_file_given_as_two_outputs_is_refused(sample: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    code, _, err = run("replay", str(sample), "-o", str(out), "--jsonl", str(out))
    assert code == 1 and "given as two outputs" in err
    assert not out.exists()


@pytest.mark.parametrize("value", ["nan", "inf", "1e400", "-1", "99999999999999999999ns"])
def test_a_time_out_of_range_is_one_line(sample: Path, value: str) -> None:
    code, _, err = run("replay", str(sample), "--start", value)
    assert code == 1
    assert err.startswith(f"zsd-replay: error: time {value!r}") and err.count("\n") == 1


@pytest.mark.parametrize(
    "args",
    [
        ["info"],
        ["synth", "static", "-o", "x.mcap", "--size", "704"],
        ["replay", "x.mcap", "--rate", "nan"],
        ["replay", "x.mcap", "--rate", "1e-9"],  # accepted, it paced one frame a century
        ["record", "--camera", "0", "-o", "o", "--min-free-mb", "nan"],  # was a traceback
        ["record", "--camera", "0", "-o", "o", "--min-free-mb", "inf"],
        ["bench", "--frames", "99999999999999999999"],  # was a traceback
        ["synth-set", "-o", "s", "--seeds", "0,0"],  # said 43 recordings, wrote 34
        ["synth-set", "-o", "s", "--mount", ""],  # exit 0, "0 recordings"
        ["synth", "idle", "-o", "x.mcap", "--mount", "moon"],  # these four exited 1 (audit)
        ["synth-set", "-o", "s", "--mount", "side,moon"],
        ["synth-set", "-o", "s", "--seeds", "-1"],
        ["eval", "recordings", "--vehicle-for", "roof=x.toml"],
        ["bench-recorder", "--fps", "nan"],
        ["import", "v.mp4", "-o", "x.mcap", "--can-offset", "1e12"],
        ["import", "v.mp4", "-o", "x.mcap", "--can-offset", "0.5"],  # no --can: taken, unused
        ["import", "v.mp4", "-o", "x.mcap", "--can-offset", "0"],
        ["no-such-command"],
        ["synth"],  # a missing choice: Click lists the choices over several lines
    ],
)
def test_a_bad_option_or_argument_is_one_line_with_exit_status_2(args) -> None:
    code, out, err = run(*args)
    assert code == 2
    assert out == ""
    assert err.startswith("zsd-replay: error: ") and err.count("\n") == 1
    assert "--help" in err


def test_help_and_version_still_exit_0() -> None:
    assert run("--version")[0] == 0
    code, out, _ = run("replay", "--help")
    assert code == 0 and out.startswith("Usage: ")


def test_the_command_alone_shows_its_help_as_click_does() -> None:
    import subprocess
    import sys

    exe = Path(sys.executable).with_name("zsd-replay")  # the console script itself
    proc = subprocess.run([str(exe)], capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 2
    assert proc.stderr.startswith("Usage: zsd-replay") and "Commands:" in proc.stderr
    assert "error" not in proc.stderr


def test_a_config_name_that_is_no_word_is_refused(tmp_path: Path, sample: Path) -> None:
    # The name goes into the expected output's file name: a path in it escaped the folder.
    text = (ROOT / "configs" / "default.toml").read_text("utf-8")
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace('name = "default"', 'name = "/../../pwned"', 1), "utf-8")
    code, _, err = run("check", str(sample), "--config", str(bad))
    assert code == 1 and "name = '/../../pwned'" in err and err.count("\n") == 1


@pytest.fixture
def torn(tmp_path: Path) -> Path:
    """static_osd cut inside its last chunk, with its expected outputs beside it."""
    for f in ROOT.joinpath("recordings").glob("static_osd.*"):
        shutil.copyfile(f, tmp_path / f.name)
    path = tmp_path / "static_osd.mcap"
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * 0.9)])
    return path


def test_check_update_refuses_a_damaged_recording_and_keeps_its_expected_outputs(
    torn: Path,
) -> None:
    expected = sorted(torn.parent.glob("*.expected.tsv"))
    before = [e.read_bytes() for e in expected]
    code, out, err = run("check", "--update", str(torn))
    assert code == 1 and "the recording is damaged" in out + err
    assert [e.read_bytes() for e in expected] == before


def test_check_update_with_a_damaged_recording_after_a_whole_one_rewrites_nothing(
    torn: Path,
) -> None:
    folder = torn.parent
    for f in ROOT.joinpath("recordings").glob("idle_false_brake.*"):
        shutil.copyfile(f, folder / f.name)
    torn.rename(folder / "zz_torn.mcap")  # after idle_false_brake in the folder's order
    expected = folder / "idle_false_brake.default.expected.tsv"
    edited = expected.read_text().replace("vibration", "static", 1)
    expected.write_text(edited)
    code, out, err = run("check", "--update", str(folder))
    assert code == 1 and "zz_torn.mcap: the recording is damaged" in out + err
    assert expected.read_text() == edited  # before: rewritten, the torn one found after


@pytest.mark.parametrize("command", ["eval", "calibrate"])
def test_eval_and_calibrate_refuse_a_damaged_recording(torn: Path, command: str) -> None:
    extra = ["-o", str(torn.with_name("v.toml"))] if command == "calibrate" else []
    code, _, err = run(command, str(torn), *extra)
    assert code == 1 and "the recording is damaged" in err and err.count("\n") == 1
    assert not torn.with_name("v.toml").exists()


def test_events_says_a_recording_is_damaged_and_shows_what_is_readable(torn: Path) -> None:
    code, out, err = run("events", str(torn))
    assert code == 0
    assert "damaged, showing what is readable" in err
    assert "frames" in out


@pytest.mark.parametrize(
    ("window", "says"),
    [
        (["--start", "100"], "after the recording's end"),
        (["--start", "1", "--end", "0.5"], "is not after --start"),
        (["--end", "0"], "at or before the recording's start"),
    ],
)
@pytest.mark.parametrize("command", ["replay", "events"])
def test_a_window_with_no_frame_in_it_is_an_error_not_an_empty_success(
    sample: Path, command: str, window: list[str], says: str
) -> None:
    code, _out, err = run(command, str(sample), *window)
    assert code == 1 and says in err and err.count("\n") == 1


def test_a_can_log_of_which_not_one_frame_reads_is_said(tmp_path: Path) -> None:
    video = ROOT / "tests" / "data" / "dashcam_highway_1280x720.mp4"
    log = tmp_path / "wrong.asc"
    log.write_text("this is no ASC log at all\n", "utf-8")
    code, out, err = run("import", str(video), "--can", str(log), "-o", str(tmp_path / "o.mcap"))
    assert code == 0 and "0 CAN frames" in out
    assert "not one CAN frame could be read" in err


def test_view_web_on_a_port_in_use_is_refused_before_replaying(sample: Path) -> None:
    import socket

    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        code, out, err = run("view", str(sample), "--web", "--web-port", str(port))
    assert code == 1 and f"127.0.0.1:{port} is in use" in err
    assert out == ""


def test_eval_of_recordings_without_labels_is_an_error_not_a_table_of_zeros(
    tmp_path: Path,
) -> None:
    from tests.framegen import clip
    from tests.recgen import write_recording

    rec = write_recording(tmp_path / "plain.mcap", clip(lambda i: (0.0, 0.0), frames=8))
    code, out, err = run("eval", str(rec), "--profile", "default")
    assert code == 1 and "no labelled recording among the 1 given" in err
    assert out == ""


def test_replay_jsonl_dash_is_stdout_with_the_report_on_stderr(sample: Path, tmp_path) -> None:
    import json

    code, out, err = run("replay", str(sample), "--jsonl", "-")
    assert code == 0
    frames = [json.loads(line) for line in out.splitlines()]
    assert frames and all("state" in f for f in frames)
    assert "digest" in err
    assert not Path("-").exists()


def test_sigterm_unwinds_like_ctrl_c_and_leaves_no_partial_output(sample: Path, tmp_path) -> None:
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "out.mcap"
    exe = Path(sys.executable).with_name("zsd-replay")
    proc = subprocess.Popen(
        [str(exe), "replay", str(sample), "-o", str(out), "--rate", "1"],
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 30
    while not list(tmp_path.glob(".out.mcap.*")) and time.monotonic() < deadline:
        time.sleep(0.05)  # the output is being written under its temporary name
    assert list(tmp_path.glob(".out.mcap.*")), "the replay never started writing"
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 143
    assert err.strip().splitlines()[-1] == "zsd-replay: terminated"
    assert list(tmp_path.iterdir()) == [sample]  # no output, no .out.mcap.*.tmp


@pytest.mark.parametrize(
    ("table", "says"),
    [("garbage,,,\n", "not a batch table"), ("", "not a batch table")],
)
def test_report_of_a_table_batch_did_not_write_is_an_error(tmp_path: Path, table, says) -> None:
    (tmp_path / "batch.csv").write_text(table, "utf-8")
    code, _, err = run("report", str(tmp_path), "-o", str(tmp_path / "r"))
    assert code == 1 and says in err
    assert not (tmp_path / "r").exists()


def test_record_with_a_camera_that_cannot_open_leaves_no_empty_folder(tmp_path: Path) -> None:
    out = tmp_path / "segments"
    code, _, err = run("record", "--camera", str(tmp_path / "nosuch.mp4"), "-o", str(out))
    assert code == 1 and "no such file" in err
    assert not out.exists()
    out.mkdir()  # a folder that was there before is the user's: it stays
    code, _, _ = run("record", "--camera", str(tmp_path / "nosuch.mp4"), "-o", str(out))
    assert code == 1 and out.is_dir()


def test_check_update_with_an_unreadable_recording_exits_1(tmp_path: Path) -> None:
    # --junit keeps going past it; the run still failed, and CI must say so.
    for f in ROOT.joinpath("recordings").glob("static_osd.*"):
        shutil.copyfile(f, tmp_path / f.name)
    (tmp_path / "broken.mcap").write_bytes(b"not a recording at all")
    code, out, _ = run("check", str(tmp_path), "--update", "--junit", str(tmp_path / "j.xml"))
    assert code == 1 and "broken.mcap" in out


def test_a_recording_named_with_glob_characters_finds_its_own_expected_outputs(
    tmp_path: Path,
) -> None:
    for f in ROOT.joinpath("recordings").glob("static_osd.*"):
        shutil.copyfile(f, tmp_path / f.name.replace("static_osd", "osd[1]"))
    code, out, _ = run("check", str(tmp_path / "osd[1].mcap"))
    assert code == 0, out
    assert out.count(": ok") == 2


def test_junit_of_a_recording_named_with_control_characters_parses(tmp_path: Path) -> None:
    import xml.etree.ElementTree as ET

    (tmp_path / "empty\x01.mcap").write_bytes(b"")
    (tmp_path / "esc\x1b.mcap").write_bytes(b"not a recording")
    junit = tmp_path / "j.xml"
    code, _, _ = run("check", str(tmp_path), "--junit", str(junit))
    assert code == 1
    root = ET.parse(junit).getroot()  # raised "not well-formed (invalid token)"
    files = [c.get("file") for c in root.iter("testcase")]
    assert any("empty\\x01.mcap" in (f or "") for f in files)


def test_replay_and_events_say_a_recording_was_recovered(torn: Path) -> None:
    fixed = torn.with_name("fixed.mcap")
    assert run("recover", str(torn), "-o", str(fixed))[0] == 3
    for command in ("replay", "events"):
        code, _, err = run(command, str(fixed))
        assert code == 0 and "recovered after a loss, not the whole drive" in err


@pytest.mark.parametrize("command", ["eval", "calibrate"])
def test_eval_and_calibrate_refuse_a_recovered_drive(torn: Path, command: str) -> None:
    fixed = torn.with_name("fixed.mcap")
    assert run("recover", str(torn), "-o", str(fixed))[0] == 3
    args = [command, str(fixed)]
    if command == "calibrate":
        args += ["-o", str(torn.with_name("v.toml"))]
    code, _, err = run(*args)
    assert code == 1 and err.count("\n") == 1, err
    assert "recovered after a loss, not the whole drive" in err
    assert not torn.with_name("v.toml").exists()


def test_batch_marks_a_recovered_drive_as_replayed_in_part(torn: Path, tmp_path: Path) -> None:
    fixed = torn.with_name("fixed.mcap")
    assert run("recover", str(torn), "-o", str(fixed))[0] == 3
    code, out, _ = run("batch", str(fixed), "-o", str(tmp_path / "b"), "--json")
    row = json.loads(out)["rows"][0]
    assert code == 3 and row["error"] == "" and row["input_complete"] is False


@pytest.mark.parametrize("command", ["eval", "check", "batch"])
def test_a_report_folder_under_a_file_is_one_line_before_any_work(
    sample: Path, tmp_path: Path, command: str
) -> None:
    regular = tmp_path / "regular"
    regular.write_text("a file\n")
    args = [command, str(sample), "--report", str(regular / "r")]
    if command == "batch":
        args += ["-o", str(tmp_path / "out")]
    code, out, err = run(*args)
    assert code == 1 and err.count("\n") == 1, err
    assert f"--report {regular / 'r'}: cannot create: {regular} is not a folder" in err
    assert not (tmp_path / "out").exists()  # before any work
    assert "Traceback" not in out + err


def test_a_junit_file_under_a_file_says_so(sample: Path, tmp_path: Path) -> None:
    regular = tmp_path / "regular"
    regular.write_text("a file\n")
    code, _out, err = run("check", str(sample), "--junit", str(regular / "j.xml"))
    assert code == 1 and "is not a folder" in err and err.count("\n") == 1


@pytest.mark.parametrize(
    "window", [["--start", "1.78"], ["--start", "0.001", "--end", "0.002"]], ids=["tail", "gap"]
)
@pytest.mark.parametrize("command", ["replay", "events", "view"])
def test_a_window_between_frames_or_after_the_last_is_refused_and_outputs_kept(
    tmp_path: Path, command: str, window: list[str]
) -> None:
    # idle_false_brake: frames every 40 ms to 1.76 s, CAN to 1.788 s
    rec = tmp_path / "idle.mcap"
    shutil.copyfile(ROOT / "recordings" / "idle_false_brake.mcap", rec)
    out = tmp_path / ("b.rrd" if command == "view" else "r.mcap")
    out.write_bytes(b"an earlier output\n")
    args = [command, str(rec), *window]
    if command == "replay":
        args += ["-o", str(out)]
    elif command == "view":
        args += ["--save", str(out)]
    code, _, err = run(*args)
    assert code == 1 and "no camera frame lies in the window" in err and err.count("\n") == 1
    assert out.read_bytes() == b"an earlier output\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([rec.name, out.name])


def test_eval_refuses_two_configurations_of_one_name(sample: Path, tmp_path: Path) -> None:
    mine = tmp_path / "mypaper.toml"
    text = (ROOT / "configs" / "paper.toml").read_text()
    mine.write_text(text.replace("mean_threshold_px = ", "mean_threshold_px = 0.2 #", 1))
    code, _, err = run("eval", str(sample), "--profile", "paper", "--config", str(mine))
    assert code == 1 and "2 configurations are named 'paper'" in err and err.count("\n") == 1


@pytest.fixture
def flipped(tmp_path: Path) -> Path:
    """stop_and_go with a byte flipped inside its first chunk: it fails its CRC, the
    summary is whole, so only reading that chunk finds the damage."""
    import io

    from mcap.reader import make_reader

    data = bytearray((ROOT / "recordings" / "stop_and_go.mcap").read_bytes())
    summary = make_reader(io.BytesIO(bytes(data))).get_summary()
    assert summary is not None
    first = summary.chunk_indexes[0]
    data[first.chunk_start_offset + first.chunk_length // 2] ^= 0x55
    path = tmp_path / "flipped.mcap"
    path.write_bytes(bytes(data))
    return path


@pytest.mark.parametrize("command", ["info", "events", "view"])
def test_a_chunk_failing_its_crc_behind_a_whole_summary_is_said_and_the_rest_shown(
    flipped: Path, command: str
) -> None:
    args = [command, str(flipped)]
    if command == "view":
        args += ["--save", str(flipped.with_suffix(".rrd"))]
    code, out, err = run(*args)
    # before: exit 1, "chunk at byte N is corrupt (chunk CRC mismatch)"
    assert code == 0, err
    said = out if command == "info" else err
    assert "CRC" in said and "Traceback" not in out + err


def test_batch_replays_what_is_readable_of_a_chunk_failing_its_crc(
    flipped: Path, tmp_path: Path
) -> None:
    code, out, _ = run("batch", str(flipped), "-o", str(tmp_path / "b"), "--json")
    row = json.loads(out)["rows"][0]
    assert code == 3 and row["error"] == "" and row["input_complete"] is False
    assert row["frames"] > 0


@pytest.mark.parametrize("command", ["replay", "recover", "import", "synth"])
def test_a_fifo_as_a_recordings_output_is_refused_before_anything_is_written(
    sample: Path, tmp_path: Path, command: str
) -> None:
    import os

    fifo = tmp_path / "out.mcap"
    os.mkfifo(fifo)
    source = ROOT / "tests" / "data" / "dashcam_highway_1280x720.mp4"
    first = "idle" if command == "synth" else str(source if command == "import" else sample)
    code, _, err = run(command, first, "-o", str(fifo))  # synth hung on it
    # before: "...idle_false_brake.mcap: cannot write the recording header: Illegal seek"
    assert code == 1 and "needs a file it can seek in" in err and err.count("\n") == 1


def test_one_device_as_two_outputs_is_written_into_not_refused(
    sample: Path, tmp_path: Path
) -> None:
    import os
    import stat

    node = tmp_path / "null"
    try:
        os.mknod(node, 0o666 | stat.S_IFCHR, os.makedev(1, 3))
    except PermissionError:
        pytest.skip("making a device node needs root")
    code, _, err = run("replay", str(sample), "-o", str(node), "--jsonl", str(node))
    assert code == 0, err
    assert stat.S_ISCHR(node.lstat().st_mode)


def test_view_web_with_one_port_for_both_servers_is_one_line(sample: Path) -> None:
    code, _, err = run("view", str(sample), "--web", "--web-port", "19092", "--grpc-port", "19092")
    assert code == 1 and "both 19092" in err and err.count("\n") == 1
