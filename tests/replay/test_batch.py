"""Fleet batch: many recordings on a process pool or Ray give the digests of single replays."""

from __future__ import annotations

import contextlib
import csv
import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from tests.framegen import clip
from tests.recgen import last_chunk, write_recording
from zsd_replay.cli import main
from zsd_replay.config import load_profile
from zsd_replay.errors import ZsdError
from zsd_replay.recording import RecordingReader
from zsd_replay.recording import topics as t
from zsd_replay.replay import run_replay
from zsd_replay.replay.batch import (
    CSV_NAME,
    TABLE_COLUMNS,
    BatchEngine,
    BatchProgress,
    BatchRow,
    batch_replay,
    collect_recordings,
    engine_for,
    ray_session,
    run_batch,
)

GOOD = {
    "parked": lambda i: (0.0, 0.0),
    "creeping": lambda i: (0.3 * i, 0.0),
    "driving": lambda i: (2.0 * i, 0.5 * i),
}
BAD = ("garbage", "truncated")


@pytest.fixture(scope="module")
def fleet(tmp_path_factory) -> Path:
    """Three good recordings, one that is not MCAP and one cut short."""
    folder = tmp_path_factory.mktemp("fleet")
    for seed, (name, motion) in enumerate(GOOD.items()):
        write_recording(
            folder / f"{name}.mcap", clip(motion, frames=12, seed=seed), speed=lambda i: 0.0
        )
    (folder / "garbage.mcap").write_bytes(b"this is not a recording\n" * 40)
    whole = (folder / "driving.mcap").read_bytes()
    (folder / "truncated.mcap").write_bytes(whole[: len(whole) // 2])
    return folder


@pytest.fixture(scope="module")
def single_digests(fleet) -> dict[str, str]:
    cfg = load_profile("default")
    out = {}
    for name in GOOD:
        with (fleet / f"{name}.mcap").open("rb") as f:
            out[name] = run_replay(RecordingReader(f), cfg).digest
    return out


def _csv(path: Path) -> list[dict[str, str]]:
    with path.open(encoding="utf-8", newline="") as f:
        return list(csv.DictReader(f))


def _assert_batch(report: dict, outdir: Path, single: dict[str, str]) -> None:
    rows = {r["name"]: r for r in report["rows"]}
    assert sorted(rows) == sorted([*GOOD, *BAD])
    for name, digest in single.items():
        row = rows[name]
        assert row["error"] == ""
        assert row["digest"] == digest
        assert row["frames"] == 12
        with (outdir / f"{name}.results.mcap").open("rb") as f:
            results = list(RecordingReader(f).messages([t.DETECTOR_RESULT]))
        assert len(results) == 12
        lines = (outdir / f"{name}.jsonl").read_text(encoding="utf-8").splitlines()
        assert [json.loads(ln)["frame"] for ln in lines] == list(range(12))
    for name in BAD:
        assert f"{name}.mcap" in rows[name]["error"]
        assert rows[name]["frames"] == 0
        assert not (outdir / f"{name}.results.mcap").exists()
        assert not (outdir / f"{name}.jsonl").exists()
    assert report["recordings"] == 5 and report["failed"] == 2 and report["succeeded"] == 3
    assert report["frames"] == 36
    table = _csv(outdir / CSV_NAME)
    assert tuple(table[0]) == TABLE_COLUMNS
    assert sorted(r["name"] for r in table) == sorted(rows)
    assert {r["name"]: r["digest"] for r in table if not r["error"]} == single


def test_pool_batch_matches_single_replays_and_reports_bad_recordings(
    fleet, single_digests, tmp_path
):
    outdir = tmp_path / "out"
    result = CliRunner().invoke(
        main, ["batch", str(fleet), "-o", str(outdir), "--workers", "2", "--json"]
    )
    assert result.exit_code == 3, result.output
    report = json.loads(result.stdout)
    assert report["engine"] == "pool" and report["workers"] == 2
    _assert_batch(report, outdir, single_digests)


def test_an_all_good_batch_exits_0_and_writes_parquet(fleet, single_digests, tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    outdir = tmp_path / "out"
    files = [str(fleet / f"{name}.mcap") for name in GOOD]
    result = CliRunner().invoke(
        main, ["batch", *files, "-o", str(outdir), "--workers", "2", "--format", "parquet"]
    )
    assert result.exit_code == 0, result.output
    assert "3 recordings, 3 replayed, 0 failed" in result.output
    table = pq.read_table(outdir / "batch.parquet").to_pylist()
    assert [r["name"] for r in table] == list(GOOD)  # the order given
    assert {r["name"]: r["digest"] for r in table} == single_digests
    assert len(_csv(outdir / CSV_NAME)) == 3


def test_recordings_with_one_name_are_refused_before_any_work(fleet, tmp_path):
    other = tmp_path / "elsewhere"
    other.mkdir()
    (other / "parked.mcap").write_bytes((fleet / "parked.mcap").read_bytes())
    with pytest.raises(ZsdError, match="same name"):
        batch_replay(
            [fleet / "parked.mcap", other / "parked.mcap"],
            tmp_path / "out",
            config=load_profile("default"),
        )
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


@pytest.mark.parametrize("clash", ["y.results.mcap", "y.jsonl", "y.triage.json", "batch.csv"])
def test_an_input_named_like_an_output_is_refused_before_anything_is_written(
    fleet, tmp_path, clash
):
    folder = tmp_path / "dd"
    folder.mkdir()
    (folder / "y.mcap").write_bytes((fleet / "parked.mcap").read_bytes())
    other = (fleet / "driving.mcap").read_bytes()
    (folder / clash).write_bytes(other)
    # y.jsonl beside y.mcap is refused as a name collision; alone it is its own output
    inputs = [folder / clash] if clash == "y.jsonl" else [folder / "y.mcap", folder / clash]
    result = CliRunner().invoke(main, ["batch", *map(str, inputs), "-o", str(folder)])
    assert result.exit_code == 1
    assert "the batch would write over it" in result.output
    assert (folder / clash).read_bytes() == other  # before, replaced by y's output
    assert sorted(p.name for p in folder.iterdir()) == sorted(["y.mcap", clash])


def test_more_workers_than_recordings_are_not_asked_for(fleet, tmp_path):
    report = batch_replay(
        [fleet / "parked.mcap"], tmp_path / "out", config=load_profile("default"), workers=100_000
    )
    assert report.workers == 1 and report.rows[0].error is None  # said "on 100000 workers"


def test_run_batch_collects_tracks_progress_and_uses_the_pool(fleet, single_digests, tmp_path):
    paths = collect_recordings([fleet])
    assert [p.stem for p in paths] == sorted([*GOOD, *BAD])
    totals: list[int] = []
    tally: list[BatchProgress] = []

    @contextlib.contextmanager
    def progress(total: int):
        totals.append(total)
        tally.append(BatchProgress(total))
        yield tally[0].add

    report = run_batch(
        paths, tmp_path / "out", config=load_profile("default"), workers=2, progress=progress
    )
    assert totals == [5] and report.engine is BatchEngine.POOL
    assert tally[0].done == 5 and tally[0].frames == 36 and tally[0].frames_per_second > 0
    _assert_batch(report.to_json(), tmp_path / "out", single_digests)


def test_batch_writes_overlays_only_when_asked_and_the_results_stay_the_same(
    fleet, single_digests, tmp_path
):
    files = [str(fleet / f"{name}.mcap") for name in GOOD]
    runs = {}
    for flag in ([], ["--overlays"]):
        outdir = tmp_path / ("with" if flag else "without")
        result = CliRunner().invoke(
            main, ["batch", *files, "-o", str(outdir), "--workers", "1", "--json", *flag]
        )
        assert result.exit_code == 0, result.output
        rows = json.loads(result.stdout)["rows"]
        assert {r["name"]: r["digest"] for r in rows} == single_digests
        runs[bool(flag)] = outdir
    for name in GOOD:
        counts = {}
        for flag, outdir in runs.items():
            with (outdir / f"{name}.results.mcap").open("rb") as f:
                reader = RecordingReader(f)
                results = list(reader.messages([t.DETECTOR_RESULT]))
                drawn = list(reader.messages([t.CAMERA_ANNOTATIONS]))
            counts[flag] = (len(results), len(drawn))
            triage = json.loads((outdir / f"{name}.triage.json").read_text(encoding="utf-8"))
            assert triage["digest"] == single_digests[name]
        assert counts == {False: (12, 0), True: (12, 12)}
        without, with_ = (runs[f] / f"{name}.triage.json" for f in (False, True))
        assert without.read_bytes() == with_.read_bytes()


def test_the_engine_follows_the_ray_address() -> None:
    assert engine_for(None) is BatchEngine.POOL
    assert engine_for("local") is BatchEngine.RAY
    assert engine_for("127.0.0.1:6379") is BatchEngine.RAY


def test_batch_progress_counts_rows() -> None:
    tally = BatchProgress(total=2)
    tally.add(BatchRow(name="a", path="a.mcap", frames=10))
    tally.add(BatchRow(name="b", path="b.mcap", error="b.mcap: broken"))
    assert (tally.done, tally.frames, tally.total) == (2, 10, 2)


@pytest.fixture(scope="module")
def local_ray():
    """One local Ray cluster of 2 CPUs for the module, started and stopped by ray_session."""
    with ray_session("local", 2) as ray:
        yield ray
    assert not ray.is_initialized()


def test_the_local_ray_cluster_listens_on_loopback_only(local_ray) -> None:
    # Ray made 127.0.0.1 into the machine's routable address and listened on every
    # interface, with no authentication: anyone on the network could submit code.
    gcs = local_ray.get_runtime_context().gcs_address
    assert gcs.startswith("127.0.0.1:"), gcs
    port = int(gcs.rsplit(":", 1)[1])
    listening = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            if state == "0A" and int(local.rsplit(":", 1)[1], 16) == port:  # LISTEN
                listening.add(local.rsplit(":", 1)[0])
    loopback = {"0100007F", "0000000000000000FFFF00000100007F"}
    assert listening and listening <= loopback, listening


@pytest.mark.slow
def test_ray_batch_gives_the_same_digests_as_the_pool(local_ray, fleet, single_digests, tmp_path):
    outdir = tmp_path / "out"
    seen = []
    report = batch_replay(
        sorted(fleet.glob("*.mcap")),
        outdir,
        config=load_profile("default"),
        workers=2,
        engine="ray",
        on_done=lambda row: seen.append(row.name),
    )
    assert local_ray.is_initialized()  # a cluster we did not start is left running
    assert sorted(seen) == sorted([*GOOD, *BAD])
    assert report.engine.value == "ray"
    _assert_batch(report.to_json(), outdir, single_digests)


def _children() -> list[int]:
    """The pids of this process's pool workers."""
    import os

    pids: list[int] = []
    for task in Path(f"/proc/{os.getpid()}/task").iterdir():
        for child in (task / "children").read_text().split():
            cmdline = Path(f"/proc/{child}/cmdline").read_bytes()
            if b"spawn_main" in cmdline:  # a pool worker, not the resource tracker
                pids.append(int(child))
    return pids


def test_a_killed_pool_worker_costs_no_recording_but_its_own_retry(tmp_path):
    # kill -9 of one worker broke the pool: every recording running or queued came back
    # FAILED (BrokenProcessPool), 9 of 12 in the audit. Now those are run again, each in
    # a pool of its own, and all twelve replay.
    import os
    import signal

    folder = tmp_path / "many"
    folder.mkdir()
    src = Path(__file__).parents[2] / "recordings" / "static_osd.mcap"
    for k in range(6):
        (folder / f"r{k}.mcap").write_bytes(src.read_bytes())
    paths = collect_recordings([folder])
    rows: list[BatchRow] = []
    killed: list[int] = []

    @contextlib.contextmanager
    def progress(total: int):
        def seen(row: BatchRow) -> None:
            rows.append(row)
            if len(rows) == 1:  # the workers are up and busy: kill one
                workers = [p for p in _children() if p not in killed]
                if workers:
                    os.kill(workers[0], signal.SIGKILL)
                    killed.append(workers[0])

        yield seen

    report = run_batch(
        paths, tmp_path / "out", config=load_profile("default"), workers=2, progress=progress
    )
    assert killed, "no worker was there to kill"
    assert len(report.rows) == 6
    assert [r.error for r in report.rows] == [None] * 6
    digests = {r.digest for r in report.rows}
    assert len(digests) == 1  # the same recording six times: one digest
    assert not list((tmp_path / "out").glob(".*.tmp"))


@pytest.fixture
def full_disk(tmp_path: Path):
    """A 4 MiB tmpfs with about 300 kB left (mounting needs root; CI runs as root)."""
    import os
    import shutil
    import subprocess

    if os.geteuid() != 0 or shutil.which("mount") is None:
        pytest.skip("mounting a tmpfs needs root and mount")
    point = tmp_path / "small"
    point.mkdir()
    done = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=4m", "tmpfs", str(point)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.strip()}")
    try:
        (point / "filler").write_bytes(bytes(shutil.disk_usage(point).free - 300_000))
        yield point
    finally:
        subprocess.run(["umount", str(point)], check=False)


def test_a_full_output_disk_stops_the_batch_in_one_line_and_keeps_what_was_done(
    full_disk: Path,
) -> None:
    """Disk full is the batch's own failure, not the recordings': it was reported as each
    recording "damaged" in turn, every one after the first failing the same way. Now the
    batch stops at the first, says so in one line (exit 1), removes what it had begun to
    write and keeps the outputs of the recordings done before."""
    recs = sorted((Path(__file__).parents[2] / "recordings").glob("*.mcap"))
    out = full_disk / "out"
    result = CliRunner().invoke(main, ["batch", *map(str, recs), "-o", str(out), "--workers", "1"])
    assert result.exit_code == 1, result.output
    lines = [ln for ln in result.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, result.stderr
    assert f"{out}: cannot write: No space left on device" in lines[0]
    assert "the batch stopped at" in lines[0] and f"of {len(recs)} recordings replayed" in lines[0]
    assert not list(out.glob(".*.tmp"))
    for results in out.glob("*.results.mcap"):  # what was done before is whole
        assert RecordingReader(results.open("rb")).report.complete


def test_a_damaged_input_is_replayed_in_part_and_the_batch_says_so_in_its_exit(
    tmp_path: Path,
) -> None:
    """A recording torn in its last chunk is replayed as far as it reads and marked; the
    batch exited 0 as if every recording had been replayed whole."""
    data = (Path(__file__).parents[2] / "recordings" / "stop_and_go.mcap").read_bytes()
    start, length = last_chunk(data)
    torn = tmp_path / "torn.mcap"
    torn.write_bytes(data[: start + length // 2])
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["batch", str(torn), "-o", str(out), "--workers", "1"])
    assert result.exit_code == 3, result.output
    assert "(input damaged)" in result.stdout
    assert "1 replayed (1 of them in part: input damaged), 0 failed" in result.stdout
    [row] = _csv(out / "batch.csv")
    assert row["input_complete"] == "False" and int(row["frames"]) > 0


def test_a_recording_torn_in_its_only_chunk_fails_with_its_damage_as_the_reason(tmp_path):
    torn = tmp_path / "torn.mcap"
    whole = (Path(__file__).resolve().parents[2] / "recordings" / "stop_and_go.mcap").read_bytes()
    torn.write_bytes(whole[:500_000])  # inside the first chunk, which holds every frame
    report = batch_replay([torn], tmp_path / "out", config=load_profile("default"))
    [row] = report.rows
    # before: "no foxglove.CompressedImage camera topic", and the input said complete
    assert row.error.startswith(f"{torn.absolute()}: damaged (CHUNK at byte")
    assert not row.input_complete
