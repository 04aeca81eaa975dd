"""Fleet batch replay: many recordings through one configuration, on a process pool or Ray.

Each recording is replayed by ``replay_one`` in a worker of its own (a local process pool
started with ``spawn`` by default, or Ray tasks on a local or existing cluster) into
``OUTDIR/NAME.results.mcap``, ``OUTDIR/NAME.jsonl`` and ``OUTDIR/NAME.triage.json`` (what
the fleet report shows of it, ``replay.triage``); the worker returns a small picklable
``BatchRow``. A recording that fails is reported in its row and the others go on. The results
are those of a single ``replay`` of the same file: the digests match.

Workers open their own files, as they must in another process; the driver only writes the
tables. Nothing here prints.
"""

from __future__ import annotations

import contextlib
import csv
import enum
import glob
import json
import logging
import os
import socket
import time
from collections.abc import Callable, Generator, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from multiprocessing import get_context
from pathlib import Path
from typing import Any, NoReturn

from zsd_replay.atomic import WRITE_ERRNOS, atomic_binary, atomic_path, atomic_text
from zsd_replay.config import DetectorConfig, config_digest
from zsd_replay.detector.result import MotionState
from zsd_replay.errors import ConfigError, OutputError, ZsdError
from zsd_replay.gate.rule import GateConfig
from zsd_replay.replay.regression import find_recordings
from zsd_replay.replay.triage import triage_path

__all__ = [
    "CSV_NAME",
    "PARQUET_NAME",
    "BatchEngine",
    "BatchProgress",
    "BatchReport",
    "BatchRow",
    "ReplayJob",
    "TableFormat",
    "batch_outputs",
    "batch_replay",
    "collect_recordings",
    "engine_for",
    "ray_session",
    "replay_one",
    "run_batch",
]

CSV_NAME = "batch.csv"
PARQUET_NAME = "batch.parquet"
STATES = tuple(s.value for s in MotionState)


class BatchEngine(str, enum.Enum):
    """Where the recordings are replayed."""

    POOL = "pool"
    RAY = "ray"


class TableFormat(str, enum.Enum):
    """The table written beside the CSV (which is always written)."""

    CSV = "csv"
    PARQUET = "parquet"


@dataclass(frozen=True, slots=True)
class BatchRow:
    """What replaying one recording gave: counts and digests, or the error that stopped it."""

    name: str
    path: str
    frames: int = 0
    states: dict[str, int] = field(default_factory=dict)
    spans: int = 0
    digest: str = ""
    config_digest: str = ""
    seconds: float = 0.0
    error: str | None = None
    input_complete: bool = True
    results_path: str = ""
    jsonl_path: str = ""
    # The error was the batch's own: its outputs could not be written (a full disk), not
    # the recording; every recording after it would fail the same way.
    output_failed: bool = False

    @property
    def ok(self) -> bool:
        """Whether the recording was replayed."""
        return self.error is None

    def to_json(self) -> dict[str, Any]:
        """The JSON form (also the table row, states flattened)."""
        return {
            "name": self.name,
            "path": self.path,
            "frames": self.frames,
            **{s: self.states.get(s, 0) for s in STATES},
            "spans": self.spans,
            "digest": self.digest,
            "config_digest": self.config_digest,
            "seconds": round(self.seconds, 6),
            "error": self.error or "",
            "input_complete": self.input_complete,
            "results_path": self.results_path,
            "jsonl_path": self.jsonl_path,
        }


TABLE_COLUMNS = tuple(BatchRow(name="", path="").to_json())
"""The columns of ``batch.csv``, in order."""


@dataclass(frozen=True, slots=True)
class BatchReport:
    """Every row of a batch (in the order the recordings were given) and the totals."""

    rows: tuple[BatchRow, ...]
    outdir: str
    engine: BatchEngine
    workers: int
    seconds: float
    config_name: str
    config_digest: str
    csv_path: str
    parquet_path: str | None = None

    @property
    def failed(self) -> tuple[BatchRow, ...]:
        """The rows of recordings that could not be replayed."""
        return tuple(r for r in self.rows if not r.ok)

    @property
    def damaged(self) -> tuple[BatchRow, ...]:
        """The rows of recordings replayed only in part: their input was damaged."""
        return tuple(r for r in self.rows if r.ok and not r.input_complete)

    @property
    def frames(self) -> int:
        """Frames replayed over every recording."""
        return sum(r.frames for r in self.rows)

    @property
    def frames_per_second(self) -> float:
        """Frames replayed per second of wall time over the whole batch."""
        return self.frames / self.seconds if self.seconds > 0 else 0.0

    def to_json(self) -> dict[str, Any]:
        """The JSON form."""
        states = {s: sum(r.states.get(s, 0) for r in self.rows) for s in STATES}
        return {
            "outdir": self.outdir,
            "engine": self.engine.value,
            "workers": self.workers,
            "profile": self.config_name,
            "config_digest": self.config_digest,
            "recordings": len(self.rows),
            "succeeded": len(self.rows) - len(self.failed),
            "failed": len(self.failed),
            "damaged": len(self.damaged),
            "frames": self.frames,
            "states": states,
            "seconds": round(self.seconds, 6),
            "frames_per_second": round(self.frames_per_second, 3),
            "csv": self.csv_path,
            "parquet": self.parquet_path,
            "rows": [r.to_json() for r in self.rows],
        }


def _remove(*paths: Path) -> None:
    for p in paths:
        with contextlib.suppress(OSError):
            p.unlink()


@dataclass(frozen=True, slots=True)
class ReplayJob:
    """What every recording of a batch is replayed with: one object shared by all tasks.

    ``cv_threads`` > 0 caps OpenCV's threads so that parallel workers do not oversubscribe
    the cores (results do not depend on it); ``gate_config`` is the vehicle's gate
    (``None``: the defaults). The results files have no overlays unless ``overlays``: they
    hold no camera frames to draw them on, and the report's moments open the recording
    itself (``view``, ``--cuts``), which draws its own.
    """

    outdir: str
    config: DetectorConfig
    cv_threads: int = 0
    gate_config: GateConfig | None = None
    overlays: bool = False


def replay_one(path: str, job: ReplayJob) -> BatchRow:
    """Replay one recording into ``job.outdir``; the per-recording task of every engine.

    Expected failures (a missing, unreadable or corrupt recording) come back in the row's
    ``error`` and leave no partial output.
    """
    import cv2

    from zsd_replay.replay.session import run_replay
    from zsd_replay.replay.triage import triage_of
    from zsd_replay.sources.inputs import open_input

    if job.cv_threads > 0:
        cv2.setNumThreads(job.cv_threads)
    src = Path(path)
    name = src.stem
    out = Path(job.outdir)
    results_path, jsonl_path, triage_file = _recording_outputs(out, name)
    start = time.perf_counter()
    damage = ""  # what the input lost, once it is open
    try:
        with (
            open_input(src, verify=True) as reader,  # a ROS bag too
            atomic_binary(results_path) as res,
            atomic_text(jsonl_path) as lines,
            atomic_text(triage_file) as triage,
        ):
            read = reader.report
            if read.data_lost:
                damage = read.problems[0] if read.problems else "data lost"
            report = run_replay(
                reader,
                job.config,
                results=res,
                jsonl=lines,
                keep_results=True,
                gate_config=job.gate_config,
                overlays=job.overlays,
            )
            # The fleet report is built from this, so that it never replays again.
            found = triage_of(reader, report, name=name, path=path)
            json.dump(found.to_json(), triage, separators=(",", ":"))
    except (ZsdError, OSError) as err:
        _remove(results_path, jsonl_path, triage_file)
        # A full or read-only output disk (OutputError from the atomic writer, or the
        # OSError under it): the batch's own failure, said of its folder.
        cause = err.__cause__ if isinstance(err, OutputError) else err
        if isinstance(cause, OSError) and (
            isinstance(err, OutputError) or _writing_failed(cause, out)
        ):
            error = f"{out}: cannot write: {cause.strerror or cause}"
            seconds = time.perf_counter() - start
            return BatchRow(name, path, seconds=seconds, error=error, output_failed=True)
        message = str(err) if isinstance(err, ZsdError) else (err.strerror or str(err))
        if damage:  # a torn file with no camera left: the damage is the reason, said first
            message = f"damaged ({damage}): {message.removeprefix(f'{path}: ')}"
        # Opening the input names its path already; anything else gets it here.
        error = message if message.startswith(f"{path}: ") else f"{path}: {message}"
        return BatchRow(
            name=name,
            path=path,
            seconds=time.perf_counter() - start,
            error=error,
            input_complete=not damage,
        )
    summary = report.summary
    return BatchRow(
        name=name,
        path=path,
        frames=summary.frames,
        states={s: summary.states.get(s, 0) for s in STATES},
        spans=len(summary.spans),
        digest=report.digest,
        config_digest=report.config_digest,
        seconds=time.perf_counter() - start,
        input_complete=report.input_complete,
        results_path=str(results_path),
        jsonl_path=str(jsonl_path),
    )


def _writing_failed(err: OSError, outdir: Path) -> bool:
    """Whether ``err`` came from writing the outputs into ``outdir``, not from the input."""
    if err.errno in WRITE_ERRNOS:  # reading a recording never fills or freezes a disk
        return True
    names = [n for n in (err.filename, err.filename2) if isinstance(n, str | os.PathLike)]
    return any(Path(n).absolute().parent == outdir.absolute() for n in names)


def _crashed(path: str, err: BaseException) -> BatchRow:
    """The row of a task that died of something unexpected (a bug, a killed worker)."""
    return BatchRow(name=Path(path).stem, path=path, error=f"{path}: {type(err).__name__}: {err}")


Task = tuple[int, str]
Done = Callable[[BatchRow], None]


def _run_pool(
    tasks: Sequence[Task], job: ReplayJob, workers: int, done: Done
) -> Generator[tuple[int, BatchRow], None, None]:
    """Replay ``tasks`` on a pool of ``workers`` processes, a row as each finishes.

    A worker that dies (killed, or a crash in a native library) breaks the whole pool and
    every task in it: those tasks are run again, each alone in a pool of its own, so that
    only the one that kills its worker is a crashed row and the others are replayed. An
    interrupt (Ctrl-C, SIGTERM) stops the workers at once and removes what the tasks in
    flight had begun to write.
    """
    broken = yield from _pool_round(tasks, job, workers, done, last=False)
    for task in broken:
        yield from _pool_round([task], job, 1, done, last=True)


def _pool_round(
    tasks: Sequence[Task], job: ReplayJob, workers: int, done: Done, *, last: bool
) -> Generator[tuple[int, BatchRow], None, list[Task]]:
    """One pool over ``tasks``; the tasks a broken pool took down (unless ``last``)."""
    broken: list[Task] = []
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"))
    pending: dict[Future[BatchRow], Task] = {}
    try:
        pending = {pool.submit(replay_one, path, job): (i, path) for i, path in tasks}
        while pending:
            finished, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in finished:
                i, path = pending.pop(fut)
                try:
                    row = fut.result()
                except BrokenProcessPool as err:
                    # What a dead worker had begun to write stays behind: not its outputs.
                    _remove_partial(Path(job.outdir), Path(path).stem)
                    if not last:
                        broken.append((i, path))  # maybe only beside the one that died
                        continue
                    row = _crashed(path, err)
                except Exception as err:  # a crashed worker must not stop the batch
                    row = _crashed(path, err)
                done(row)
                yield i, row
    except BaseException:
        # Interrupted: no task waits for its turn, no worker finishes its recording.
        workers_now = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for process in workers_now:
            with contextlib.suppress(OSError):
                process.kill()
        for _, path in pending.values():
            _remove_partial(Path(job.outdir), Path(path).stem)
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
    return broken


def _remove_partial(outdir: Path, name: str) -> None:
    """Remove what a killed task had begun to write: its ``.NAME.*.tmp`` files."""
    for tmp in outdir.glob(f".{glob.escape(name)}.*.tmp"):
        _remove(tmp)


def _reachable(address: str, timeout: float = 5.0) -> None:
    """Fail at once on a ``HOST:PORT`` nobody listens on (``ray.init`` would retry for long)."""
    host, sep, port = address.removeprefix("ray://").rpartition(":")
    if not sep or not port.isdigit():
        return  # "auto" and other forms are Ray's to resolve
    try:
        socket.create_connection((host, int(port)), timeout=timeout).close()
    except OSError as err:
        raise ConfigError(f"ray address {address!r}: cannot connect: {err}") from err


@contextlib.contextmanager
def ray_session(address: str | None = None, workers: int = 1) -> Iterator[Any]:
    """The ``ray`` module, initialized: on ``address`` or a quiet local cluster.

    ``None`` or ``"local"`` starts a local cluster of ``workers`` CPUs on the loopback
    address, without dashboard, usage stats or worker logs; ``"auto"`` or ``HOST:PORT``
    joins an existing one. What this starts it shuts down; an already initialized Ray is
    used as it is and left running.
    """
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")  # never phone home
    local = address in (None, "", "local")
    if local:
        # Ray turns a node address of 127.0.0.1 into the machine's routable one unless it
        # is told there is no cluster, and then listens on every interface, with no
        # authentication (found by an audit): told so, every server binds to 127.0.0.1.
        os.environ["RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"] = "0"
    try:
        import ray
        import ray._private.ray_constants as ray_constants
    except ImportError as err:  # pragma: no cover - ray is a dependency
        raise ConfigError(f"engine 'ray': ray is not importable ({err})") from err
    started = False
    if not ray.is_initialized():
        quiet: dict[str, Any] = {
            "include_dashboard": False,
            "log_to_driver": False,
            "logging_level": logging.WARNING,
            "configure_logging": True,
        }
        try:
            if address is not None and not local:
                _reachable(address)
                ray.init(address=address, **quiet)
            else:
                ray_constants.ENABLE_RAY_CLUSTER = False  # read at call time; ray may be imported
                ray.init(num_cpus=workers, _node_ip_address="127.0.0.1", **quiet)
        except (ConnectionError, RuntimeError, ValueError) as err:
            raise ConfigError(f"ray address {address!r}: cannot connect: {err}") from err
        started = True
    try:
        yield ray
    finally:
        if started:
            ray.shutdown()


def _run_ray(
    tasks: Sequence[Task], job: ReplayJob, workers: int, done: Done, address: str | None
) -> Generator[tuple[int, BatchRow], None, None]:
    with ray_session(address, workers) as ray:
        remote = ray.remote(num_cpus=1, max_retries=0)(replay_one)
        job_ref = ray.put(job)  # stored once, not sent again with every task
        pending = {remote.remote(path, job_ref): (i, path) for i, path in tasks}
        try:
            while pending:
                ready, _ = ray.wait(list(pending), num_returns=1)
                for ref in ready:
                    i, path = pending.pop(ref)
                    try:
                        row = ray.get(ref)
                    except Exception as err:  # a crashed task must not stop the batch
                        row = _crashed(path, err)
                    done(row)
                    yield i, row
        finally:
            for ref in pending:  # stopped early: the rest is not replayed
                with contextlib.suppress(Exception):
                    ray.cancel(ref, force=True)


def _write_csv(path: Path, rows: Sequence[BatchRow]) -> None:
    try:
        with atomic_text(path) as f:
            writer = csv.DictWriter(f, fieldnames=TABLE_COLUMNS)
            writer.writeheader()
            for row in rows:
                writer.writerow(row.to_json())
    except OSError as err:
        raise ZsdError(f"{path}: cannot write: {err.strerror or err}") from err


def _parquet() -> tuple[Any, Any]:
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError as err:
        raise ConfigError(
            f"format 'parquet' needs pyarrow, which is not importable: {err}"
        ) from err
    return pa, pq


def _write_parquet(path: Path, rows: Sequence[BatchRow]) -> None:
    pa, pq = _parquet()
    columns = {c: [r.to_json()[c] for r in rows] for c in TABLE_COLUMNS}
    try:
        with atomic_path(path) as tmp:
            pq.write_table(pa.table(columns), str(tmp))
    except OSError as err:
        raise ZsdError(f"{path}: cannot write: {err}") from err


def batch_replay(
    paths: Sequence[Path],
    outdir: Path,
    *,
    config: DetectorConfig,
    gate_config: GateConfig | None = None,
    workers: int = 1,
    engine: BatchEngine | str = BatchEngine.POOL,
    ray_address: str | None = None,
    on_done: Callable[[BatchRow], None] | None = None,
    table_format: TableFormat | str = TableFormat.CSV,
    overlays: bool = False,
) -> BatchReport:
    """Replay every recording of ``paths`` into ``outdir`` with ``workers`` in parallel.

    ``engine`` ``pool`` runs a local spawn-started process pool; ``ray`` runs Ray tasks on a
    local cluster of ``workers`` CPUs (``ray_address`` ``None`` or ``"local"``) or on the
    cluster at ``ray_address`` (``"auto"`` or ``host:port``). ``on_done`` sees each row as
    its recording finishes; ``gate_config`` is the vehicle's gate. Writes
    ``outdir/batch.csv`` (and ``batch.parquet`` with ``table_format="parquet"``); rows keep
    the order of ``paths``. ``overlays`` writes the overlays into the results files too.
    """
    try:
        kind = BatchEngine(engine)
    except ValueError as err:
        allowed = ", ".join(e.value for e in BatchEngine)
        raise ConfigError(f"engine {engine!r}: unknown (known: {allowed})") from err
    try:
        fmt = TableFormat(table_format)
    except ValueError as err:
        allowed = ", ".join(f.value for f in TableFormat)
        raise ConfigError(f"format {table_format!r}: unknown (known: {allowed})") from err
    if workers < 1:
        raise ConfigError(f"workers {workers!r}: expected at least 1")
    if fmt is TableFormat.PARQUET:
        _parquet()  # before any work: a missing pyarrow fails at once
    seen: dict[str, Path] = {}
    for p in paths:
        other = seen.setdefault(p.stem, p)
        if other != p:
            raise ZsdError(
                f"{p}: has the same name as {other}; their outputs in {outdir} would collide"
            )
    _refuse_outputs_over_inputs(paths, outdir, fmt)
    try:
        outdir.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ZsdError(f"{outdir}: cannot create: {err.strerror or err}") from err
    # Absolute in the table and the triage: the report's cuts and view commands are run
    # from wherever it is read, not from where the batch ran.
    tasks = [(i, str(p.absolute())) for i, p in enumerate(paths)]
    workers = min(workers, max(1, len(tasks)))  # no more than there is work for
    cv = max(1, (os.cpu_count() or 1) // workers)
    done = on_done or (lambda _row: None)
    rows: list[BatchRow | None] = [None] * len(tasks)
    start = time.perf_counter()
    if tasks:
        job = ReplayJob(str(outdir.absolute()), config, cv, gate_config, overlays)
        runs = (
            _run_pool(tasks, job, workers, done)
            if kind is BatchEngine.POOL
            else _run_ray(tasks, job, workers, done, ray_address)
        )
        failed = None
        try:
            for i, row in runs:
                rows[i] = row
                if row.output_failed:
                    failed = row
                    break
        finally:
            runs.close()  # stops the workers and removes what they had begun to write
        if failed is not None:
            _stop_on_output_error(failed, rows, outdir)
    seconds = time.perf_counter() - start
    final = tuple(r for r in rows if r is not None)
    csv_path = outdir / CSV_NAME
    _write_csv(csv_path, final)
    parquet_path = None
    if fmt is TableFormat.PARQUET:
        parquet_path = outdir / PARQUET_NAME
        _write_parquet(parquet_path, final)
    return BatchReport(
        rows=final,
        outdir=str(outdir),
        engine=kind,
        workers=workers,
        seconds=seconds,
        config_name=config.name,
        config_digest=config_digest(config),
        csv_path=str(csv_path),
        parquet_path=None if parquet_path is None else str(parquet_path),
    )


def _recording_outputs(outdir: Path, name: str) -> tuple[Path, Path, Path]:
    """The results MCAP, JSON lines and triage ``replay_one`` writes for recording ``name``."""
    return outdir / f"{name}.results.mcap", outdir / f"{name}.jsonl", triage_path(outdir, name)


def batch_outputs(paths: Sequence[Path], outdir: Path, fmt: TableFormat) -> list[Path]:
    """Every file a batch of ``paths`` writes into ``outdir``."""
    outputs = [outdir / CSV_NAME]
    if fmt is TableFormat.PARQUET:
        outputs.append(outdir / PARQUET_NAME)
    for p in paths:
        outputs += _recording_outputs(outdir, p.stem)
    return outputs


def _refuse_outputs_over_inputs(paths: Sequence[Path], outdir: Path, fmt: TableFormat) -> None:
    """Refuse, in one line and before any work, a batch that would write over an input.

    A recording in OUTDIR named like another's output (``y.results.mcap`` beside
    ``y.mcap``, or ``batch.csv``) was replaced by that output, then read back as itself.
    """
    inputs: dict[object, Path] = {}
    for p in paths:
        with contextlib.suppress(OSError, RuntimeError):
            inputs[p.resolve()] = p
            st = p.stat()
            inputs[(st.st_dev, st.st_ino)] = p  # a hard link too
    for out in batch_outputs(paths, outdir, fmt):
        hit = None
        with contextlib.suppress(OSError, RuntimeError):
            hit = inputs.get(out.resolve())
            if hit is None and out.exists():
                st = out.stat()
                hit = inputs.get((st.st_dev, st.st_ino))
        if hit is not None:
            raise ZsdError(
                f"{out}: is the input {hit}: the batch would write over it (give another OUTDIR)"
            )


def _stop_on_output_error(
    failed: BatchRow, rows: Sequence[BatchRow | None], outdir: Path
) -> NoReturn:
    """Raise the batch's own error: every recording after it would fail the same way.

    The recordings replayed before it keep their outputs, and the table lists them when
    it can still be written.
    """
    done = tuple(r for r in rows if r is not None and r.ok)
    with contextlib.suppress(ZsdError):
        _write_csv(outdir / CSV_NAME, done)
    raise ZsdError(
        f"{failed.error}; the batch stopped at {failed.path}, {len(done)} of "
        f"{len(rows)} recordings replayed (their outputs kept)"
    )


def collect_recordings(roots: Sequence[Path]) -> list[Path]:
    """The ``.mcap`` recordings under ``roots`` (files, or directories giving their own).

    A root that does not exist, or roots holding no recording at all, is a ``ZsdError``. A
    recording named twice (a folder and a file in it, or one path given twice) is taken
    once, where it first came: replayed twice, its outputs would be written twice over.
    """
    for root in roots:
        if not root.exists():
            raise ZsdError(f"{root}: no such file or directory")
    first: dict[Path, Path] = {}
    for path in find_recordings(roots):
        first.setdefault(path.resolve(), path)
    paths = list(first.values())
    if not paths:
        raise ZsdError(f"no .mcap recordings in {', '.join(str(r) for r in roots)}")
    return paths


def engine_for(ray_address: str | None) -> BatchEngine:
    """The engine a batch runs on: Ray when given an address (``"local"`` too), else the pool."""
    return BatchEngine.POOL if ray_address is None else BatchEngine.RAY


@dataclass(slots=True)
class BatchProgress:
    """Recordings done of ``total`` and frames replayed so far: the figures of a progress bar."""

    total: int
    done: int = 0
    frames: int = 0
    start: float = field(default_factory=time.perf_counter)

    def add(self, row: BatchRow) -> None:
        """Count a finished recording."""
        self.done += 1
        self.frames += row.frames

    @property
    def frames_per_second(self) -> float:
        """Frames replayed per second of wall time since ``start``."""
        return self.frames / max(time.perf_counter() - self.start, 1e-9)


ProgressFactory = Callable[[int], contextlib.AbstractContextManager[Done]]
"""Given how many recordings there are, a context whose value sees each finished row."""


def run_batch(
    paths: Sequence[Path],
    outdir: Path,
    *,
    config: DetectorConfig,
    gate_config: GateConfig | None = None,
    workers: int = 1,
    ray_address: str | None = None,
    table_format: TableFormat | str = TableFormat.CSV,
    progress: ProgressFactory | None = None,
    overlays: bool = False,
) -> BatchReport:
    """``batch_replay`` of ``paths`` (see ``collect_recordings``), on Ray given ``ray_address``.

    ``progress`` is entered with the number of recordings, before any work.
    """
    track = progress or (lambda _total: contextlib.nullcontext(lambda _row: None))
    with track(len(paths)) as on_done:
        return batch_replay(
            paths,
            outdir,
            config=config,
            gate_config=gate_config,
            workers=workers,
            engine=engine_for(ray_address),
            ray_address=ray_address,
            on_done=on_done,
            table_format=table_format,
            overlays=overlays,
        )
