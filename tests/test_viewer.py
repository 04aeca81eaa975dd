from __future__ import annotations

import contextlib
import os
from collections import Counter
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.desk_data import DeskData, desk_data, invoke
from tests.recording.test_recover import _rerun, rerun_env  # noqa: F401  (fixture)
from zsd_replay import viewer

FRAMES = 75


@contextlib.contextmanager
def _rerun_home(env: dict[str, str]) -> Iterator[None]:
    """rerun's SDK reads its config (analytics) from HOME too: point it at the test's."""
    old = {k: os.environ.get(k) for k in ("HOME", "XDG_CONFIG_HOME")}
    os.environ.update({k: env[k] for k in old})
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


@pytest.fixture(scope="module")
def data() -> DeskData:
    return desk_data()


@pytest.fixture(scope="module")
def saved(data: DeskData, rerun_env: dict[str, str]) -> tuple[Path, Path]:  # noqa: F811
    with _rerun_home(rerun_env):
        replayed = data.root / "replayed.rrd"
        out = invoke("view", str(data.idle), "--save", str(replayed))
        assert out.exit_code == 0, out.output
        assert f"rerun: {replayed}" in out.output
        assert "brake_at_standstill" in out.output
        from_results = data.root / "from_results.rrd"
        out = invoke("view", str(data.results), "--save", str(from_results))
        assert out.exit_code == 0, out.output
    return replayed, from_results


def _rows(path: Path) -> tuple[Counter[str], dict[str, set[str]]]:
    from rerun.chunk import RrdReader

    rows: Counter[str] = Counter()
    timelines: dict[str, set[str]] = {}
    for chunk in RrdReader(path).stream():
        if chunk.is_static:
            continue
        name = chunk.entity_path.lstrip("/")
        rows[name] += chunk.num_rows
        timelines.setdefault(name, set()).update(chunk.timeline_names)
    return rows, timelines


def test_rerun_verifies_the_saved_file(
    saved: tuple[Path, Path],
    rerun_env: dict[str, str],  # noqa: F811
) -> None:
    for path in saved:
        checked = _rerun(rerun_env, "rrd", "verify", str(path))
        assert checked.returncode == 0, checked.stderr
        assert "verified without error" in checked.stdout + checked.stderr


def test_every_frame_entity_has_one_row_per_frame(saved: tuple[Path, Path]) -> None:
    rows, timelines = _rows(saved[0])
    for entity in viewer.FRAME_ENTITIES:
        if entity == viewer.STATE_DETECTED:
            continue  # logged on state changes only
        assert rows[entity] == FRAMES, entity
        assert timelines[entity] == {viewer.LOG_TIMELINE, viewer.FRAME_TIMELINE}, entity
    for entity in viewer.MOTION_ENTITIES:  # the default profile has shake, onset and return
        assert rows[entity] == FRAMES, entity
    assert set(rows) <= set(viewer.ENTITY_PATHS)


def _aebs_demands(path: Path) -> int:
    from zsd_replay.recording import RecordingReader
    from zsd_replay.recording import topics as t

    with path.open("rb") as f:
        return sum(m.message.brake_demand for m in RecordingReader(f).messages([t.AEB_STATE]))


def test_can_aeb_gate_states_and_events_are_logged(
    saved: tuple[Path, Path], data: DeskData
) -> None:
    rows, timelines = _rows(saved[0])
    assert rows[f"{viewer.SPEED}/ccvs1"] > 0 and rows[f"{viewer.SPEED}/obd2"] > 0
    assert rows[viewer.AEBS_STATE] > 0 and rows[viewer.XBR_DEMAND] > 0
    # every AEBS1 message that carries a demand is a request the gate decides
    assert rows[f"{viewer.REQUESTS}/aebs"] == _aebs_demands(data.idle) > 1
    assert rows[viewer.GATE_SUPPRESSED] > 0
    assert rows[viewer.STATE_DETECTED] == 2  # unknown while warming up, then vibration
    assert rows[viewer.STATE_TRUTH] == 1  # vibration all along
    assert rows[viewer.LOG_EVENTS] == 2  # brake at standstill + gate suppression
    assert rows[viewer.STATE_EVENTS] == 4  # each event opens and closes a span
    assert timelines[viewer.LOG_EVENTS] == {viewer.LOG_TIMELINE, viewer.FRAME_TIMELINE}


def test_images_are_the_recorded_jpegs(saved: tuple[Path, Path]) -> None:
    from rerun.chunk import RrdReader

    blobs: list[bytes] = []
    media: set[str] = set()
    for chunk in RrdReader(saved[0]).stream():
        if chunk.entity_path != f"/{viewer.IMAGE}":
            continue
        batch = chunk.to_record_batch().to_pydict()
        blobs += [bytes(cell[0]) for cell in batch["EncodedImage:blob"]]
        media |= {cell[0] for cell in batch["EncodedImage:media_type"]}
    assert len(blobs) == FRAMES
    assert media == {"image/jpeg"}
    assert all(b[:2] == b"\xff\xd8" for b in blobs)  # JPEG, not decoded pixels


def test_keypoints_carry_inlier_and_outlier_colours(saved: tuple[Path, Path]) -> None:
    from rerun.chunk import RrdReader

    colours: Counter[int] = Counter()
    for chunk in RrdReader(saved[0]).stream():
        if chunk.entity_path == f"/{viewer.MATCHES}":
            for cell in chunk.to_record_batch().to_pydict()["Points2D:colors"]:
                colours.update(cell)
    green, red = 0x19E633FF, 0xF23333FF
    # Only the two colours; on a standing truck RANSAC keeps most matches, and with the
    # default's Lucas-Kanade tracks (checked forward and backward) often every one.
    assert set(colours) <= {green, red}
    assert colours[green] > colours[red]


def test_a_results_file_gives_the_same_view_without_replaying(saved: tuple[Path, Path]) -> None:
    replayed, _ = _rows(saved[0])
    read_back, _ = _rows(saved[1])
    assert read_back == replayed


def test_a_blueprint_is_saved_with_the_recording(saved: tuple[Path, Path]) -> None:
    from rerun.chunk import RrdReader

    reader = RrdReader(saved[0])
    assert [r.application_id for r in reader.recordings()] == [viewer.APPLICATION_ID]
    assert len(reader.blueprints()) == 1


def test_web_command_binds_to_loopback_only(tmp_path: Path) -> None:
    cmd = viewer.rerun_command(tmp_path / "x.rrd", web_port=9100, grpc_port=9200)
    assert cmd[cmd.index("--bind") + 1] == "127.0.0.1"
    url = viewer.web_viewer_url(9100, 9200)
    assert url.startswith("http://127.0.0.1:9100/") and "127.0.0.1%3A9200" in url


def test_view_of_a_missing_file_is_one_error_line(tmp_path: Path) -> None:
    out = invoke("view", str(tmp_path / "nope.mcap"), "--save", str(tmp_path / "x.rrd"))
    assert out.exit_code == 1
    assert "no such file" in out.output


def test_a_results_file_is_plotted_against_the_thresholds_it_was_decided_on(
    data: DeskData,
    rerun_env: dict[str, str],  # noqa: F811
) -> None:
    """A paper results file viewed with the default profile shows paper's bars, not ours.

    The paper's matrix has no shake, onset or return rule: those series and their
    thresholds must be absent although the command's own profile (default) has them.
    """
    results = data.root / "paper.results.mcap"
    out = invoke(
        "replay", str(data.idle), "--profile", "paper", "-o", str(results), "--copy-inputs"
    )
    assert out.exit_code == 0, out.output
    saved = data.root / "paper.rrd"
    with _rerun_home(rerun_env):
        out = invoke("view", str(results), "--save", str(saved))
        assert out.exit_code == 0, out.output
    rows, _ = _rows(saved)
    assert rows[viewer.MEAN_THRESHOLD] == FRAMES
    for entity in viewer.MOTION_ENTITIES:
        assert rows[entity] == 0, entity


def _descendants(pid: int) -> list[int]:
    """Every process under ``pid``, from /proc (children of each of its threads)."""
    found, todo = [], [pid]
    while todo:
        parent = todo.pop()
        for task in Path(f"/proc/{parent}/task").glob("*"):
            with contextlib.suppress(OSError):
                kids = [int(k) for k in (task / "children").read_text().split()]
                found += kids
                todo += kids
    return found


def _alive(pid: int) -> bool:
    """Whether ``pid`` runs: a zombie (dead, not yet reaped by init) does not."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs Linux /proc")
def test_view_web_killed_with_sigkill_leaves_no_rerun_server_listening(
    tmp_path: Path,
    rerun_env: dict[str, str],  # noqa: F811
) -> None:
    """A SIGKILL'ed ``view --web`` cannot stop its server: the server must notice and go."""
    import signal
    import subprocess
    import sys
    import time

    from tests.test_viewer_browser import _free_port

    web_port, grpc_port = _free_port(), _free_port()
    sample = Path(__file__).resolve().parents[1] / "recordings" / "static_osd.mcap"
    log = tmp_path / "view.log"
    env = {**rerun_env, "TMPDIR": str(tmp_path)}  # the .rrd a killed view leaves is in here
    with log.open("w") as out:
        ports = ["--web-port", str(web_port), "--grpc-port", str(grpc_port)]
        proc = subprocess.Popen(
            [sys.executable, "-m", "zsd_replay", "view", str(sample), "--web", *ports],
            stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env,
        )  # fmt: skip
    server: list[int] = []
    try:
        deadline = time.monotonic() + 120
        while viewer.port_free(web_port) or viewer.port_free(grpc_port):
            assert proc.poll() is None, log.read_text()
            assert time.monotonic() < deadline, f"the web viewer never listened: {log.read_text()}"
            time.sleep(0.2)
        assert "web viewer: http://127.0.0.1:" in log.read_text()
        server = _descendants(proc.pid)
        assert server, "the web viewer runs in a process of its own"
        proc.kill()  # SIGKILL: no handler, no finally, no atexit runs in view
        proc.wait(timeout=10)
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and any(_alive(p) for p in server):
            time.sleep(0.1)
        assert not [p for p in server if _alive(p)], "the rerun server outlived view --web"
        # A leader whose threads still exit reads as a zombie while they hold its sockets
        # a moment longer (CI, a loaded machine): the ports must come free within the wait.
        while time.monotonic() < deadline and not (
            viewer.port_free(web_port) and viewer.port_free(grpc_port)
        ):
            time.sleep(0.1)
        assert viewer.port_free(web_port) and viewer.port_free(grpc_port)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for pid in server:  # left by a failing run: stop them, by their pid
            with contextlib.suppress(ProcessLookupError):
                if _alive(pid):
                    os.kill(pid, signal.SIGKILL)
