"""The recorder: camera and CAN on one clock into MCAP segments, with threads that never stall.

Threads: the camera reader, the CAN reader, an optional detector fed from a one-frame slot,
and one writer that owns the open segment and takes everything from a bounded queue. A slow
disk fills the queue and costs counted drops, never a blocked camera or bus; a slow detector
skips frames (counted), never recorded ones.
"""

from __future__ import annotations

import contextlib
import fcntl
import math
import os
import queue
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Protocol, TypeVar

import can
import cv2
import numpy as np
import numpy.typing as npt

from zsd_replay.detector.result import DetectorResult, VehicleSignals
from zsd_replay.errors import (
    CanError,
    CanUnavailableError,
    ConfigError,
    OutputError,
    RecordingError,
    SourceError,
    ZsdError,
)
from zsd_replay.recorder.camera import Camera, CameraFrame, CameraOpener, encode_jpeg
from zsd_replay.recorder.clock import RecorderClock
from zsd_replay.recorder.segments import (
    ROOM_ERRNOS,
    DiskGuard,
    RecoveredSegment,
    SegmentFile,
    disk_free_bytes,
    ensure_index_base,
    next_segment_index,
    recover_open_segments,
)
from zsd_replay.recorder.snapshot import Envelope, MessageRing, SnapshotWindow, Trigger
from zsd_replay.recording import RecordingMetadata, topics
from zsd_replay.recording import messages as pb
from zsd_replay.recording.convert import detector_result_to_proto
from zsd_replay.recording.records import SPEED_STALE_NS, SpeedJoin, SpeedSample, speed_source_name
from zsd_replay.vehicle.decode import CanDecoder
from zsd_replay.vehicle.mapping import can_frame_to_proto, device_time_ns, vehicle_record_to_protos
from zsd_replay.vehicle.obd2 import build_speed_request

__all__ = [
    "CanBus",
    "FrameDetector",
    "RecordResult",
    "Recorder",
    "RecorderConfig",
    "RecorderStats",
]

Kind = pb.RecorderStatus.Kind
_NS = 1_000_000_000
_T = TypeVar("_T")
_WAIT_STATUS_S = 60.0  # a device still not there is said again this often


class CanBus(Protocol):
    """A CAN bus the recorder can read from and (to poll OBD-II) send on; any ``can.BusABC``."""

    def recv(self, timeout: float | None = None) -> can.Message | None:
        """Return the next frame, or None if none came within ``timeout`` seconds."""
        ...

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        """Transmit ``msg``."""
        ...

    def shutdown(self) -> None:
        """Release the interface."""
        ...


BusOpener = Callable[[], CanBus]
"""Opens the CAN bus; raises ``CanError`` when the interface is not there."""


class FrameDetector(Protocol):
    """What ``record --detect`` runs on frames; ``ZeroSpeedDetector`` is one."""

    def process(
        self, frame: npt.NDArray[Any], log_time: int, signals: VehicleSignals | None = None
    ) -> DetectorResult:
        """Classify one frame."""
        ...

    def unreadable(self, log_time: int) -> DetectorResult:
        """The result of a frame that could not be read: unknown."""
        ...


def _positive(name: str, value: float, *, allow_zero: bool = True) -> None:
    ok = math.isfinite(value) and (value >= 0 if allow_zero else value > 0)
    if not ok:
        limit = ">= 0" if allow_zero else "> 0"
        raise ConfigError(f"recorder {name} must be {limit}, got {value!r}")


@dataclass(frozen=True, slots=True)
class RecorderConfig:
    """How the recorder runs: where, how segments are cut, snapshot mode and rates.

    ``segment_bytes`` 0 and ``min_free_bytes`` 0 switch those limits off (``min_free_bytes``
    ``None``, the default, is 300 MiB or 5 % of the disk, whichever is less); snapshot mode is
    on when ``snapshot_before_s`` or ``snapshot_after_s`` is above 0.
    """

    output_dir: Path
    vehicle_id: str = "vehicle"
    camera_name: str = "camera"
    roi_profile: str = "default"
    segment_seconds: float = 60.0
    segment_bytes: int = 0
    min_free_bytes: int | None = None
    snapshot_before_s: float = 0.0
    snapshot_after_s: float = 0.0
    # The longest one event is extended by triggers that keep coming (a brake demand held
    # on); after it, the event ends and the brake demand starts no new one until it clears.
    snapshot_max_s: float = 60.0
    trigger_can_id: int | None = None
    jpeg_quality: int = 85
    obd_poll_hz: float = 0.0
    can_channel: str = ""
    compression: str = "zstd"
    config_toml: str | None = None
    # A kill or power cut loses at most the open chunk, so at most this long of data plus the
    # writer loop's 50 ms wait and the queue's latency: 0.4 s keeps the whole under 0.5 s.
    flush_interval_s: float = 0.4
    queue_size: int = 4096
    can_silence_s: float = 1.0
    camera_retry_max_s: float = 4.0
    # A bus that fails this long without a frame in between (an adapter unplugged, an
    # interface gone down) is shut down and opened again, with the camera's back-off.
    can_reopen_s: float = 1.0
    # At start, how long to keep trying to open a CAN interface that is not there yet,
    # recording the camera meanwhile; 0 gives up at once, inf never.
    can_wait_s: float = 0.0
    # At start, how long to keep trying to open a camera that is not there yet (one that
    # boots later than the recorder), recording CAN meanwhile; 0 gives up at once, inf never.
    camera_wait_s: float = 0.0
    duration_s: float | None = None

    def __post_init__(self) -> None:
        _positive("segment_seconds", self.segment_seconds, allow_zero=False)
        for name in ("snapshot_before_s", "snapshot_after_s", "obd_poll_hz"):
            _positive(name, getattr(self, name))
        for name in (
            "flush_interval_s",
            "can_silence_s",
            "camera_retry_max_s",
            "snapshot_max_s",
            "can_reopen_s",
        ):
            _positive(name, getattr(self, name), allow_zero=False)
        if self.segment_bytes < 0 or (self.min_free_bytes or 0) < 0:
            raise ConfigError(
                f"recorder segment_bytes and min_free_bytes must be >= 0, got "
                f"{self.segment_bytes!r} and {self.min_free_bytes!r}"
            )
        if not 1 <= self.jpeg_quality <= 100:
            raise ConfigError(f"recorder jpeg_quality must be 1..100, got {self.jpeg_quality!r}")
        if self.obd_poll_hz > 100:
            raise ConfigError(f"recorder obd_poll_hz must be at most 100, got {self.obd_poll_hz!r}")
        if self.queue_size < 1:
            raise ConfigError(f"recorder queue_size must be >= 1, got {self.queue_size!r}")
        if self.trigger_can_id is not None and not 0 <= self.trigger_can_id <= 0x1FFFFFFF:
            raise ConfigError(f"trigger_can_id {self.trigger_can_id!r} is not a CAN identifier")
        if self.duration_s is not None:
            _positive("duration_s", self.duration_s, allow_zero=False)
        for name in ("camera_wait_s", "can_wait_s"):
            if not getattr(self, name) >= 0:  # nan too; inf is "forever"
                raise ConfigError(f"recorder {name} must be >= 0, got {getattr(self, name)!r}")

    @property
    def snapshot_mode(self) -> bool:
        """Whether only triggered snapshots are written (else the recording is continuous)."""
        return self.snapshot_before_s > 0 or self.snapshot_after_s > 0


@dataclass(frozen=True, slots=True)
class RecorderStats:
    """Running totals of a recorder."""

    frames_captured: int = 0
    frames_recorded: int = 0
    frames_dropped: int = 0
    camera_losses: int = 0
    can_received: int = 0
    can_recorded: int = 0
    can_dropped: int = 0
    can_errors: int = 0
    can_sent: int = 0
    detector_results: int = 0
    detector_skipped: int = 0
    segments: int = 0
    event_segments: int = 0
    bytes_written: int = 0
    files_deleted: int = 0

    def to_proto(self) -> pb.RecorderCounters:
        """The ``zsd.RecorderCounters`` of these totals."""
        return pb.RecorderCounters(
            frames=self.frames_recorded,
            frames_dropped=self.frames_dropped,
            can_frames=self.can_recorded,
            can_errors=self.can_errors,
            detector_results=self.detector_results,
            detector_skipped=self.detector_skipped,
            segments=self.segments,
            bytes_written=self.bytes_written,
            files_deleted=self.files_deleted,
        )


@dataclass(frozen=True, slots=True)
class RecordResult:
    """What a run produced: closed segments, segments recovered and deleted, totals."""

    segments: tuple[Path, ...]
    recovered: tuple[RecoveredSegment, ...]
    deleted: tuple[Path, ...]
    stats: RecorderStats


@dataclass(slots=True)
class _Counters:
    """Mutable totals; each field is written by one thread only."""

    frames_captured: int = 0
    frames_recorded: int = 0
    frames_dropped: int = 0
    camera_losses: int = 0
    can_received: int = 0
    can_recorded: int = 0
    can_dropped: int = 0
    can_errors: int = 0
    can_sent: int = 0
    detector_results: int = 0
    detector_skipped: int = 0
    segments: int = 0
    event_segments: int = 0
    bytes_closed: int = 0
    bytes_open: int = 0
    files_deleted: int = 0

    def snapshot(self) -> RecorderStats:
        return RecorderStats(
            frames_captured=self.frames_captured,
            frames_recorded=self.frames_recorded,
            frames_dropped=self.frames_dropped,
            camera_losses=self.camera_losses,
            can_received=self.can_received,
            can_recorded=self.can_recorded,
            can_dropped=self.can_dropped,
            can_errors=self.can_errors,
            can_sent=self.can_sent,
            detector_results=self.detector_results,
            detector_skipped=self.detector_skipped,
            segments=self.segments,
            event_segments=self.event_segments,
            bytes_written=self.bytes_closed + self.bytes_open,
            files_deleted=self.files_deleted,
        )


@dataclass(frozen=True, slots=True)
class _Pending:
    """A frame waiting for the detector."""

    frame: CameraFrame
    index: int
    log_time: int
    publish_time: int


class _LatestSlot:
    """A one-place mailbox: a new frame replaces an untaken one (counted as skipped)."""

    def __init__(self) -> None:
        self._cond = threading.Condition()
        self._item: _Pending | None = None

    def put(self, item: _Pending) -> bool:
        """Store ``item``; True if it replaced one the detector never took."""
        with self._cond:
            replaced = self._item is not None
            self._item = item
            self._cond.notify()
            return replaced

    def take(self, timeout: float) -> _Pending | None:
        with self._cond:
            if self._item is None:
                self._cond.wait(timeout)
            item, self._item = self._item, None
            return item


@dataclass(slots=True)
class _BusTrouble:
    """The CAN thread's errors since the last frame, and when one was last said.

    A socketcan bus whose adapter is unplugged raises once and then receives nothing for
    ever (its socket is unbound), so an error and the silence after it count alike: from
    ``since`` until a frame comes.
    """

    since: int | None = None  # the first receive or send error since the last frame
    last: str = ""  # what the newest one said
    said_at: int = -_NS  # statuses of errors: one a second at most

    def error(self, text: str, now: int) -> bool:
        """Note an error at ``now``; True when it is to be said (a second after the last)."""
        self.since = now if self.since is None else self.since
        self.last = text
        if now - self.said_at < _NS:
            return False
        self.said_at = now
        return True


class _SpeedsSeen:
    """The speeds the CAN thread received, joined to a frame's time as replay joins them.

    Replay feeds its one speed join (``SpeedJoin``) the samples at or before a frame: the
    newest of those decides, and one older than ``SPEED_STALE_NS`` is not known (a bus
    gone quiet is no speed). The detector here runs behind the CAN thread, so the samples
    of the last ``keep_ns`` are kept and the join is made over those at or before the frame.
    """

    def __init__(self, keep_ns: int = 2 * SPEED_STALE_NS) -> None:
        self._keep_ns = keep_ns
        self._samples: deque[SpeedSample] = deque()
        self._lock = threading.Lock()

    def update(self, sample: SpeedSample) -> None:
        """Take the next sample (in time order)."""
        with self._lock:
            samples = self._samples
            samples.append(sample)
            while len(samples) > 1 and samples[1].log_time <= sample.log_time - self._keep_ns:
                samples.popleft()

    def at(self, log_time: int) -> SpeedSample | None:
        """The speed known at ``log_time``: what replay's join gives at that frame."""
        with self._lock:
            before = next((s for s in reversed(self._samples) if s.log_time <= log_time), None)
        join = SpeedJoin(SPEED_STALE_NS)
        if before is not None:
            join.update(before)
        return join.at(log_time)


@dataclass(frozen=True, slots=True)
class _Control:
    """A trigger request for the writer."""

    reason: Trigger
    log_time: int


_STOP = object()


@dataclass(slots=True)
class _Reported:
    """What the last periodic status said, so the next says only what changed."""

    frames_dropped: int = 0
    can_dropped: int = 0
    detector_skipped: int = 0


def _missing_folders(folder: Path) -> list[Path]:
    """``folder`` and each of its parents that does not exist yet, deepest first."""
    missing = []
    while not folder.exists() and folder.parent != folder:
        missing.append(folder)
        folder = folder.parent
    return missing


LOCK_NAME = ".zsd-record.lock"
"""The file in a segments folder that the recorder writing into it holds locked."""


@contextlib.contextmanager
def _folder_lock(folder: Path) -> Iterator[None]:
    """Hold ``folder``'s lock for the block; a second recorder there is refused in one line.

    Two recorders in one folder would each take the other's open segment for one a crash
    left and "recover" it from under the writer (found by an audit: the first lost all it
    wrote after the second started). The lock is an advisory ``flock`` on ``LOCK_NAME``:
    the kernel drops it when the process dies, so a kill -9 leaves no stale lock behind.
    """
    path = folder / LOCK_NAME
    try:
        handle = path.open("a+")
    except OSError as err:
        raise RecordingError(f"{path}: cannot create the folder's lock: {err}") from err
    held = False
    try:
        try:
            fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.seek(0)
            holder = handle.read().strip() or "another process"
            raise RecordingError(
                f"{folder}: another recorder is writing into it (pid {holder}); "
                "one folder, one recorder"
            ) from None
        held = True
        # Who holds it, for the refusal's message only: a disk too full to take these few
        # bytes must not stop the recording (it did, with a traceback), so past the buffer.
        with contextlib.suppress(OSError):
            os.ftruncate(handle.fileno(), 0)
            os.write(handle.fileno(), str(os.getpid()).encode("ascii"))
        yield
    finally:
        if held:  # a clean run leaves only its segments (a kill leaves the file: harmless)
            with contextlib.suppress(OSError):
                path.unlink()
        handle.close()


class Recorder:
    """Records a camera and a CAN bus, synchronized, into MCAP segments under one directory.

    ``camera`` opens the camera and is called again to reopen it after a loss; ``bus`` is
    any python-can bus, used as it is, or ``open_bus`` opens one and is called again to
    reopen it after it fails (the recorder then shuts it down at the end); neither: camera
    only. ``detector`` enables live detection.
    ``free_bytes`` tells the disk guard the free space (injectable for tests). Call
    :meth:`run` with an event that stops it; :meth:`trigger_snapshot` may be called from
    any thread or a signal handler.
    """

    def __init__(
        self,
        config: RecorderConfig,
        *,
        camera: CameraOpener,
        bus: CanBus | None = None,
        open_bus: BusOpener | None = None,
        decoder: CanDecoder | None = None,
        detector: FrameDetector | None = None,
        attachments: Iterable[tuple[str, bytes, str]] = (),
        free_bytes: Callable[[Path], int] = disk_free_bytes,
        clock: RecorderClock | None = None,
    ) -> None:
        self.config = config
        self._open_camera = camera
        if bus is not None and open_bus is not None:
            raise ConfigError("Recorder: give a bus or an opener for one, not both")
        self._bus = bus
        self._open_bus = open_bus
        self._owned_bus: CanBus | None = None  # opened by ``open_bus``: shut down at the end
        self._bus_opened = False  # whether ``open_bus`` has ever opened one
        self._decoder = decoder if decoder is not None else CanDecoder()
        self._detector = detector
        self._attachments = tuple(attachments)
        self._guard = DiskGuard(config.output_dir, config.min_free_bytes, free_bytes=free_bytes)
        self.clock = clock if clock is not None else RecorderClock()
        self._queue: queue.Queue[object] = queue.Queue(maxsize=config.queue_size)
        self._controls: deque[_Control] = deque()
        self._statuses: deque[Envelope] = deque()
        self._status_lock = threading.Lock()
        self._slot = _LatestSlot()
        self._counters = _Counters()
        self._stop = threading.Event()
        self._speeds = _SpeedsSeen()
        self._errors: list[BaseException] = []
        self._metadata: RecordingMetadata | None = None
        self._camera_deadline = math.inf  # a camera not there at start: when to give up
        self._can_deadline = math.inf  # a CAN interface not there at start: the same
        self._closed: list[Path] = []
        self._deleted: list[Path] = []

    # --- public -----------------------------------------------------------------------------

    def stats(self) -> RecorderStats:
        """The totals so far."""
        return self._counters.snapshot()

    def trigger_snapshot(self, reason: Trigger = Trigger.SIGNAL) -> None:
        """Ask for a snapshot now (snapshot mode); safe from a signal handler."""
        self._controls.append(_Control(reason, self.clock.now()))

    def run(self, stop: threading.Event) -> RecordResult:
        """Record until ``stop`` is set (or ``duration_s`` passes); close segments cleanly.

        Raises ``SourceError`` when the camera cannot be opened at start (with
        ``camera_wait_s``: within that long, the CAN recorded meanwhile kept), ``CanError``
        the same for the CAN interface (``can_wait_s``), and ``RecordingError`` when segments
        cannot be written (``OutputError`` when their disk is full or read-only).
        """
        cfg = self.config
        made = _missing_folders(cfg.output_dir)
        try:
            cfg.output_dir.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise RecordingError(f"{cfg.output_dir}: cannot create directory: {err}") from err
        began = False
        try:
            with _folder_lock(cfg.output_dir):
                # The bus first: a missing interface is said before a slow camera times out.
                bus_missing = self._first_bus()
                camera: Camera | None = None
                try:
                    camera = self._open_camera()
                except SourceError as err:
                    if not cfg.camera_wait_s > 0:
                        raise
                    missing = str(err)
                else:
                    missing = ""
                began = True
                return self._run_locked(stop, camera, missing, bus_missing)
        finally:
            if not began:
                for folder in made:  # made for a run that never began: not left
                    with contextlib.suppress(OSError):
                        folder.rmdir()
            self._shutdown_bus()

    def _first_bus(self) -> str:
        """Open the bus at start: "" when open (or none asked), else why it is not there yet.

        Raises the ``CanError`` at once when no wait can mend it: a driver that is not
        installed or a bad setting, or any error without ``can_wait_s``.
        """
        if self._open_bus is None:
            return ""
        try:
            self._owned_bus = self._bus = self._open_bus()
        except CanUnavailableError as err:
            if not self.config.can_wait_s > 0:
                raise
            return str(err)
        self._bus_opened = True
        return ""

    def _shutdown_bus(self) -> None:
        bus, self._owned_bus = self._owned_bus, None
        if bus is not None:
            with contextlib.suppress(can.CanError, OSError):
                bus.shutdown()

    def _run_locked(
        self, stop: threading.Event, camera: Camera | None, missing: str = "", bus_missing: str = ""
    ) -> RecordResult:
        """:meth:`run` once the folder is this recorder's: ``camera`` open, or None and why.

        ``bus_missing``: why the CAN interface to be opened is not there yet ("": it is).
        """
        cfg = self.config
        try:
            # After the lock: a second recorder must not "recover" the first one's open
            # segment.
            recovered = recover_open_segments(cfg.output_dir, make_room=self._make_room)
            try:
                ensure_index_base(cfg.output_dir)
            except OSError as err:
                raise RecordingError(
                    f"{cfg.output_dir}: cannot write: {err.strerror or err}"
                ) from err
        except BaseException:
            if camera is not None:
                camera.close()
            raise
        self._metadata = RecordingMetadata(
            vehicle_id=cfg.vehicle_id,
            camera_name=cfg.camera_name,
            # 0 x 0 (unknown) until a camera not there at start opens: the segments opened
            # after that carry its size (the one it opened in does not).
            width=camera.width if camera is not None else 0,
            height=camera.height if camera is not None else 0,
            roi_profile=cfg.roi_profile,
            recording_id=f"{cfg.vehicle_id}-{self.clock.anchor_ns}",
        )
        mode = "snapshot" if cfg.snapshot_mode else "continuous"
        floor = self._guard.min_free_bytes
        guard = f"disk floor {floor / 2**20:.2f} MiB" if floor else "no disk floor"
        name = camera.name if camera is not None else cfg.camera_name
        self._status(Kind.KIND_STARTED, f"recording {name!r} ({mode}, {guard})")
        if camera is None:
            wait = "ever" if math.isinf(cfg.camera_wait_s) else f" {cfg.camera_wait_s:g} s"
            self._status(
                Kind.KIND_CAMERA_LOST,
                f"{missing}; recording without it and retrying for{wait}",
            )
            self._camera_deadline = time.monotonic() + cfg.camera_wait_s
        if bus_missing:
            wait = "ever" if math.isinf(cfg.can_wait_s) else f" {cfg.can_wait_s:g} s"
            self._status(
                Kind.KIND_CAN_ERROR, f"{bus_missing}; recording without it and retrying for{wait}"
            )
            self._can_deadline = time.monotonic() + cfg.can_wait_s
        for seg in recovered:
            if seg.outcome is None:
                self._status(Kind.KIND_STARTED, _not_recovered(seg))
                continue
            self._status(
                Kind.KIND_STARTED,
                f"recovered crash-left segment {seg.open_path.name!r} -> {seg.path.name!r}: "
                f"{seg.messages} messages, {seg.outcome.name.lower().replace('_', ' ')}",
            )
        loops: list[tuple[str, Callable[[], None]]] = [
            ("rec-camera", lambda: self._camera_loop(camera))
        ]
        if self._bus is not None or self._open_bus is not None:
            loops.append(("rec-can", self._can_loop))
        if self._detector is not None:
            loops.append(("rec-detector", self._detector_loop))
        threads = [threading.Thread(target=self._guarded(loop), name=n) for n, loop in loops]
        writer = threading.Thread(target=self._writer_loop, name="rec-writer")
        writer.start()
        started: list[threading.Thread] = []
        try:
            for thread in threads:
                thread.start()
                started.append(thread)
            deadline = None if cfg.duration_s is None else time.monotonic() + cfg.duration_s
            while not stop.is_set() and writer.is_alive() and not self._errors:
                remaining = None if deadline is None else deadline - time.monotonic()
                if remaining is not None and remaining <= 0:
                    break
                stop.wait(0.1 if remaining is None else min(0.1, remaining))
        finally:
            # Also on an exception here (a KeyboardInterrupt in library use): the threads
            # stop and the segment is closed before the folder's lock and the bus go.
            self._stop.set()
            for thread in started:
                thread.join()
            self._status(Kind.KIND_STOPPED, "stopped")
            if writer.is_alive():
                self._queue.put(_STOP)
            writer.join()
        if self._errors:
            failure = self._errors[0]
            left = [seg for seg in recovered if seg.outcome is None]
            if isinstance(failure, OutputError) and left:
                # Said on no status (the disk took none): the crash-left one is still there.
                names = ", ".join(seg.open_path.name for seg in left)
                raise OutputError(
                    f"{failure}; the crash-left {names} is not recovered yet, kept as it was "
                    "for the next start"
                ) from failure
            if isinstance(failure, ZsdError):
                raise failure
            raise RecordingError(f"recorder writer failed: {failure!r}") from failure
        return RecordResult(
            segments=tuple(self._closed),
            recovered=tuple(recovered),
            deleted=tuple(self._deleted),
            stats=self.stats(),
        )

    # --- producers --------------------------------------------------------------------------

    def _guarded(self, loop: Callable[[], None]) -> Callable[[], None]:
        """``loop`` as a thread's body: an error it did not expect stops the run, said once.

        Without this a thread that died took its source with it and the run went on
        without it, said nowhere.
        """

        def body() -> None:
            try:
                loop()
            except Exception as err:
                name = threading.current_thread().name
                self._errors.append(
                    err if isinstance(err, ZsdError) else RecordingError(f"{name} failed: {err!r}")
                )
                self._stop.set()

        return body

    def _make_room(self, needed: int, keep: Sequence[Path]) -> bool:
        """Let the disk guard delete for ``needed`` bytes (a copy); whether it deleted any.

        Never ``keep``, the copies recovered before it: deleting one to make room for the
        next lost what a kept ``.open`` would not.
        """
        deleted = self._guard.enforce(keep, room=needed)
        self._note_deleted(deleted, why=f"no room for a {needed}-byte recovered copy")
        return bool(deleted)

    def _note_deleted(self, deleted: list[Path], *, why: str = "") -> None:
        """Count and say the segments the disk guard deleted."""
        if not deleted:
            return
        self._deleted.extend(deleted)
        self._counters.files_deleted += len(deleted)
        names = ", ".join(p.name for p in deleted)
        why = why or f"free space below {self._guard.min_free_bytes} bytes"
        self._status(Kind.KIND_DISK_GUARD_DELETED, f"{why}: deleted {names}")

    def _status(self, kind: pb.RecorderStatus.Kind, message: str) -> None:
        with self._status_lock:
            now = self.clock.now()
            status = pb.RecorderStatus(
                timestamp=now, kind=kind, message=message, counters=self.stats().to_proto()
            )
            self._statuses.append(Envelope(topics.RECORDER_STATUS, status, now, now))

    def _offer(self, item: Envelope) -> bool:
        try:
            self._queue.put_nowait(item)
        except queue.Full:
            return False
        return True

    def _camera_loop(self, camera: Camera | None) -> None:
        cfg = self.config
        counters = self._counters
        backoff = 0.1
        index = 0
        while not self._stop.is_set():
            if camera is None:
                try:
                    camera = self._open_camera()
                except SourceError as err:
                    if time.monotonic() > self._camera_deadline:
                        # Never there since the start, for longer than the recorder waits:
                        # the run stops, the CAN recorded meanwhile closed and kept.
                        self._errors.append(
                            SourceError(f"{err} (for {cfg.camera_wait_s:g} s since the start)")
                        )
                        return
                    # Said once by the CAMERA_LOST status; retried with exponential back-off.
                    self._stop.wait(backoff)
                    backoff = min(backoff * 2, cfg.camera_retry_max_s)
                    continue
                self._camera_deadline = math.inf  # once open, a lost camera is always retried
                if self._metadata is not None and self._metadata.width == 0:
                    # The segments opened from now on carry the size of the camera.
                    self._metadata = replace(
                        self._metadata, width=camera.width, height=camera.height
                    )
                    self._status(Kind.KIND_CAMERA_REOPENED, f"camera {camera.name!r} opened")
                else:
                    self._status(Kind.KIND_CAMERA_REOPENED, f"camera {camera.name!r} reopened")
                backoff = 0.1
            try:
                frame = camera.read()
            except cv2.error as err:
                self._status(Kind.KIND_CAMERA_LOST, f"camera {camera.name!r} failed: {err}")
                frame = None
            if frame is None:
                counters.camera_losses += 1
                self._status(Kind.KIND_CAMERA_LOST, f"camera {camera.name!r} gave no frame")
                camera.close()
                camera = None
                continue
            log_time = self.clock.now()
            publish_time = frame.device_time if frame.device_time is not None else log_time
            counters.frames_captured += 1
            try:
                jpeg = frame.jpeg
                if jpeg is None:
                    assert frame.image is not None
                    jpeg = encode_jpeg(frame.image, cfg.jpeg_quality)
            except SourceError as err:
                self._status(Kind.KIND_FRAME_DROPPED, str(err))
                counters.frames_dropped += 1
                continue
            image = pb.CompressedImage(frame_id=cfg.camera_name, data=jpeg, format="jpeg")
            image.timestamp.FromNanoseconds(publish_time)
            if not self._offer(Envelope(topics.CAMERA_IMAGE, image, log_time, publish_time)):
                counters.frames_dropped += 1
            if self._detector is not None:
                pending = _Pending(frame, index, log_time, publish_time)
                if self._slot.put(pending):
                    counters.detector_skipped += 1
            index += 1
        if camera is not None:
            camera.close()

    def _try_open_bus(self) -> tuple[CanBus | None, str]:
        """One try to open the bus: (the bus, "") or (None, why it could not be opened)."""
        assert self._open_bus is not None
        try:
            bus = self._open_bus()
        except CanError as err:
            return None, str(err)
        self._owned_bus = self._bus = bus
        again = "reopened" if self._bus_opened else "opened"
        self._bus_opened = True
        self._status(Kind.KIND_CAN_RECOVERED, f"CAN interface {again}")
        return bus, ""

    def _can_loop(self) -> None:
        cfg = self.config
        bus = self._bus
        counters = self._counters
        silence_ns = round(cfg.can_silence_s * _NS)
        reopen_ns = round(cfg.can_reopen_s * _NS)
        last_rx = self.clock.now()
        silent = False
        last_wait_status = time.monotonic()
        trouble = _BusTrouble()
        backoff = 0.0  # before the next open: grows while opening fails or the bus does
        poll_ns = round(_NS / cfg.obd_poll_hz) if cfg.obd_poll_hz > 0 else 0
        next_poll = self.clock.now()
        request = build_speed_request()
        while not self._stop.is_set():
            if bus is None:
                if backoff and self._stop.wait(backoff):
                    break
                backoff = min(max(2 * backoff, 0.1), cfg.camera_retry_max_s)
                bus, why = self._try_open_bus()
                if bus is None:
                    if time.monotonic() > self._can_deadline:
                        # Never there since the start, for longer than the recorder waits:
                        # the run stops, the camera recorded meanwhile closed and kept.
                        self._errors.append(
                            CanError(f"{why} (for {cfg.can_wait_s:g} s since the start)")
                        )
                        self._stop.set()
                        return
                    if time.monotonic() - last_wait_status >= _WAIT_STATUS_S:
                        last_wait_status = time.monotonic()
                        self._status(Kind.KIND_CAN_ERROR, f"{why}; still retrying")
                    continue
                self._can_deadline = math.inf  # once open, a failed bus is always reopened
                trouble.since = None
                last_rx = next_poll = self.clock.now()  # no burst of the polls missed
            if poll_ns and self.clock.now() >= next_poll:
                next_poll = max(next_poll + poll_ns, self.clock.now())
                error = self._poll(bus, request)
                if error:
                    counters.can_errors += 1
                    if trouble.error(f"OBD-II request failed: {error}", self.clock.now()):
                        self._status(Kind.KIND_CAN_ERROR, trouble.last)
            timeout = 0.1
            if poll_ns:
                timeout = max(0.0, min(timeout, (next_poll - self.clock.now()) / _NS))
            failed = False
            try:
                msg = bus.recv(timeout=timeout)
            except (can.CanError, OSError) as err:
                msg, failed = None, True
                counters.can_errors += 1
                if trouble.error(f"CAN receive failed: {err}", self.clock.now()):
                    self._status(Kind.KIND_CAN_ERROR, trouble.last)
            now = self.clock.now()
            if msg is None:
                if (
                    self._open_bus is not None
                    and trouble.since is not None
                    and now - trouble.since >= reopen_ns
                ):
                    # The interface under it has gone (the socket of an unplugged adapter
                    # stays dead when it comes back): a new bus, not more of the same.
                    self._status(
                        Kind.KIND_CAN_ERROR,
                        f"CAN bus failing for {cfg.can_reopen_s:g} s with no frame "
                        f"({trouble.last}); reopening",
                    )
                    self._shutdown_bus()
                    bus = self._bus = None
                    continue
                if failed:
                    self._stop.wait(0.2)
                elif not silent and now - last_rx > silence_ns:
                    silent = True
                    self._status(
                        Kind.KIND_CAN_SILENT,
                        f"no CAN frame for more than {cfg.can_silence_s:g} s",
                    )
                continue
            trouble.since = None
            backoff = 0.0
            if silent:
                silent = False
                self._status(Kind.KIND_CAN_RECOVERED, "CAN frames again")
            last_rx = now
            counters.can_received += 1
            self._record_can(msg, now, rx=True)

    def _poll(self, bus: CanBus, request: can.Message) -> str:
        """Send one OBD-II speed request and record it: "" when sent, else the error."""
        try:
            bus.send(request)
        except (can.CanError, OSError) as err:
            return str(err) or type(err).__name__
        self._counters.can_sent += 1
        now = self.clock.now()
        sent = can.Message(
            timestamp=now / _NS,
            arbitration_id=request.arbitration_id,
            is_extended_id=request.is_extended_id,
            data=request.data,
            is_rx=False,
        )
        self._record_can(sent, now, rx=False)
        return ""

    def _record_can(self, msg: can.Message, now: int, *, rx: bool) -> None:
        counters = self._counters
        device = device_time_ns(msg, now)
        frame = can_frame_to_proto(msg, timestamp=device, channel=self.config.can_channel)
        if not self._offer(Envelope(topics.CAN_RAW, frame, now, device)):
            counters.can_dropped += 1
        if not rx:
            return
        for record in self._decoder.decode(msg):
            for item in vehicle_record_to_protos(
                record, timestamp=device, arbitration_id=msg.arbitration_id, data=bytes(msg.data)
            ):
                if isinstance(item.message, pb.VehicleSpeed):
                    speed = item.message
                    self._speeds.update(
                        SpeedSample(
                            now,
                            float(speed.speed_kmh) if speed.valid else None,
                            speed_source_name(int(speed.source)),
                            msg.arbitration_id,
                        )
                    )
                if not self._offer(Envelope(item.topic, item.message, now, device)):
                    counters.can_dropped += 1
        trigger_id = self.config.trigger_can_id
        if trigger_id is not None and msg.arbitration_id == trigger_id:
            self._controls.append(_Control(Trigger.CAN_FRAME, now))

    def _detector_loop(self) -> None:
        detector = self._detector
        assert detector is not None
        counters = self._counters
        while not self._stop.is_set():
            pending = self._slot.take(0.2)
            if pending is None:
                continue
            image = pending.frame.image
            if image is None:
                assert pending.frame.jpeg is not None
                decoded = cv2.imdecode(
                    np.frombuffer(pending.frame.jpeg, np.uint8), cv2.IMREAD_COLOR
                )
                image = np.asarray(decoded, np.uint8) if decoded is not None else None
            speed = self._speeds.at(pending.log_time)
            signals = (
                VehicleSignals(speed_kmh=speed.speed_kmh, speed_source=speed.source)
                if speed is not None
                else VehicleSignals()
            )
            # A frame that does not decode, or that the detector fails on, is recorded as
            # unknown (bad_frame) at its time, as replay gives it: a fault seen at once,
            # not a gap in which the last answer seems to hold.
            if image is None:
                result = detector.unreadable(pending.log_time)
            else:
                try:
                    result = detector.process(image, pending.log_time, signals=signals)
                except (ZsdError, cv2.error, ValueError) as err:
                    self._status(Kind.KIND_DETECTOR_SKIPPED, f"detector failed on a frame: {err}")
                    result = detector.unreadable(pending.log_time)
            result = _with_frame(result, pending.index)
            message = detector_result_to_proto(result, timestamp=pending.publish_time)
            counters.detector_results += 1
            self._offer(
                Envelope(
                    topics.DETECTOR_LIVE_RESULT, message, self.clock.now(), pending.publish_time
                )
            )

    # --- the writer -------------------------------------------------------------------------

    def _writer_loop(self) -> None:
        try:
            _Writer(self).run()
        except BaseException as err:
            self._errors.append(err)
            self._stop.set()


def _not_recovered(seg: RecoveredSegment) -> str:
    """What a crash-left segment that could not be recovered for want of room says."""
    why = seg.problems[0] if seg.problems else "its copy could not be written"
    return (
        f"crash-left segment {seg.open_path.name!r} not recovered ({why}): kept as it was, "
        "for the next start"
    )


def _with_frame(result: DetectorResult, index: int) -> DetectorResult:
    return result if result.frame == index else replace(result, frame=index)


class _Writer:
    """The writer thread's state: the open segment, the snapshot ring and the periodic work."""

    def __init__(self, rec: Recorder) -> None:
        self.rec = rec
        self.cfg = rec.config
        self.segment: SegmentFile | None = None
        # On from the segments already in the folder: indices order them across restarts
        # whatever the wall clock says (the disk guard deletes by them).
        self.index = next_segment_index(self.cfg.output_dir)
        self.ring = MessageRing(round(self.cfg.snapshot_before_s * _NS))
        self.window: SnapshotWindow | None = None
        self.reported = _Reported()
        self.segment_ns = round(self.cfg.segment_seconds * _NS)
        self.after_ns = round(self.cfg.snapshot_after_s * _NS)
        self.max_ns = round(self.cfg.snapshot_max_s * _NS)
        # Per AEBS1 sender (its source address): when its brake demand began, and whether
        # that demand kept an event going to its longest (then it starts no new event
        # until the sender itself says the demand has cleared).
        self.demand_since: dict[int, int] = {}
        self.demand_spent: set[int] = set()

    def run(self) -> None:
        rec = self.rec
        flush_s = self.cfg.flush_interval_s
        next_tick = time.monotonic() + flush_s
        try:
            self._guard()  # make room before the first segment, not only at rotations
            while True:
                self._drain_side()
                try:
                    item = rec._queue.get(timeout=0.05)
                except queue.Empty:
                    item = None
                if item is _STOP:
                    break
                if isinstance(item, Envelope):
                    self._handle(item)
                if time.monotonic() >= next_tick:
                    next_tick = time.monotonic() + flush_s
                    self._tick()
            while True:
                try:
                    item = rec._queue.get_nowait()
                except queue.Empty:
                    break
                if isinstance(item, Envelope):
                    self._handle(item)
            self._report_losses()
            self._drain_side()
        finally:
            self._close()

    def _drain_side(self) -> None:
        rec = self.rec
        while rec._controls:
            control = rec._controls.popleft()
            self._trigger(control.reason, control.log_time)
        while rec._statuses:
            self._handle(rec._statuses.popleft())

    def _tick(self) -> None:
        rec = self.rec
        now = rec.clock.now()
        self._report_losses()
        if self.segment is not None:
            if not self.segment.event and now - self.segment.start_ns >= self.segment_ns:
                self._rotate(now)
            elif self.window is not None and now > self.window.end_ns + _NS:
                self._end_snapshot()
            else:
                self._with_room(self.segment.flush)
                rec._counters.bytes_open = self.segment.size
        self._guard()

    def _report_losses(self) -> None:
        c = self.rec._counters
        r = self.reported
        if c.frames_dropped > r.frames_dropped or c.can_dropped > r.can_dropped:
            self.rec._status(
                Kind.KIND_FRAME_DROPPED,
                f"writer queue full: {c.frames_dropped - r.frames_dropped} camera frames and "
                f"{c.can_dropped - r.can_dropped} CAN messages dropped "
                f"(totals {c.frames_dropped}, {c.can_dropped})",
            )
            r.frames_dropped, r.can_dropped = c.frames_dropped, c.can_dropped
        if c.detector_skipped > r.detector_skipped:
            self.rec._status(
                Kind.KIND_DETECTOR_SKIPPED,
                f"detector skipped {c.detector_skipped - r.detector_skipped} frames "
                f"(total {c.detector_skipped})",
            )
            r.detector_skipped = c.detector_skipped

    def _open_paths(self) -> list[Path]:
        """What the disk guard must never delete: the segment being written."""
        return [self.segment.path] if self.segment is not None else []

    def _guard(self) -> None:
        self.rec._note_deleted(self.rec._guard.enforce(self._open_paths()))

    def _with_room(self, action: Callable[[], _T]) -> _T:
        """``action`` on the segment, done again each time the disk guard makes room for it.

        The disk refusing a write (full, or filled by another program) loses nothing: the
        segment holds what it did not take, for the next try. The guard deletes the oldest
        closed non-event segments, never the open one; with none left to delete the
        recording stops in one line, the open segment kept as ``.open`` with what the disk
        took, for the next start to recover.
        """
        rec = self.rec
        while True:
            try:
                return action()
            except OutputError as err:
                cause = err.__cause__
                if isinstance(cause, OSError) and cause.errno in ROOM_ERRNOS:
                    deleted = rec._guard.make_room(self._open_paths())
                    if deleted:
                        rec._note_deleted(deleted)
                        continue
                    why = (
                        "the disk guard is off"
                        if rec._guard.min_free_bytes <= 0
                        else "no segment of the recorder's own is left to delete (event "
                        "segments are kept)"
                    )
                else:
                    why = "the disk cannot be written"
                said = f"{err}, and {why}: recording stopped"
                segment, self.segment = self.segment, None
                if segment is not None:
                    segment.abandon()
                    said += "; the segment keeps what the disk took, for the next start"
                raise OutputError(said) from err

    def _open(self, start_ns: int, *, event: bool) -> SegmentFile:
        rec = self.rec
        assert rec._metadata is not None
        metadata = replace(rec._metadata, segment_index=self.index)
        segment = self._with_room(
            lambda: SegmentFile(
                self.cfg.output_dir,
                metadata=metadata,
                start_ns=start_ns,
                index=self.index,
                event=event,
                config_toml=self.cfg.config_toml,
                compression=self.cfg.compression,
                attachments=rec._attachments,
            )
        )
        self.index += 1
        rec._counters.segments += 1
        if event:
            rec._counters.event_segments += 1
        self.segment = segment
        return segment

    def _close(self) -> None:
        segment = self.segment
        if segment is None:
            return
        rec = self.rec
        try:
            path = self._with_room(segment.close)
        except BaseException:
            segment.abandon()  # not closed again: its .open keeps what the disk took
            raise
        finally:
            self.segment = None
        rec._closed.append(path)
        rec._counters.bytes_closed += path.stat().st_size
        rec._counters.bytes_open = 0

    def _rotate(self, start_ns: int) -> None:
        self._close()
        self._guard()
        self._open(start_ns, event=False)
        self.rec._status(Kind.KIND_SEGMENT_STARTED, f"segment {self.index - 1} started")
        self._drain_side()

    def _write(self, item: Envelope) -> None:
        segment = self.segment
        assert segment is not None
        segment.write(
            item.topic, item.message, log_time=item.log_time, publish_time=item.publish_time
        )
        c = self.rec._counters
        if item.topic == topics.CAMERA_IMAGE:
            c.frames_recorded += 1
        elif item.topic == topics.CAN_RAW:
            c.can_recorded += 1

    def _handle(self, item: Envelope) -> None:
        if self.cfg.snapshot_mode:
            self._handle_snapshot(item)
            return
        if self.segment is None:
            self._open(item.log_time, event=False)
        elif item.log_time - self.segment.start_ns >= self.segment_ns:
            self._rotate(item.log_time)
        self._write(item)
        limit = self.cfg.segment_bytes
        if limit and self.segment is not None and self.segment.size >= limit:
            self._rotate(item.log_time)

    def _handle_snapshot(self, item: Envelope) -> None:
        window = self.window
        if (
            window is not None
            and item.log_time > window.end_ns
            and item.topic != topics.RECORDER_STATUS
        ):
            self._end_snapshot()
        if self.window is None:
            self.ring.push(item)
        else:
            segment = self.segment
            if segment is not None and (
                item.log_time - segment.start_ns >= self.segment_ns
                or (self.cfg.segment_bytes and segment.size >= self.cfg.segment_bytes)
            ):
                # A long event is cut like any recording: its segments stay a size that
                # can be copied off, each an event segment the disk guard keeps.
                self._close()
                self._open(item.log_time, event=True)
            self._write(item)
        if isinstance(item.message, pb.AebState):
            source = item.message.source_address
            if not item.message.brake_demand:
                self.demand_since.pop(source, None)
                self.demand_spent.discard(source)
            else:
                self.demand_since.setdefault(source, item.log_time)
                if source not in self.demand_spent:
                    self._trigger(Trigger.AEB_BRAKE_DEMAND, item.log_time, source)

    def _trigger(self, reason: Trigger, log_time: int, source: int | None = None) -> None:
        """Open an event at a trigger, or extend the open one (``source``: an AEBS1 sender)."""
        if not self.cfg.snapshot_mode:
            return
        window = self.window
        if window is not None:
            if window.extend(log_time, self.after_ns, self.max_ns):
                return
            # The event is at its longest. A brake demand that began within it is what kept
            # it going (held on, or stuck): spent until its sender says it cleared. Any
            # other trigger (a demand that began after, a signal, a CAN frame) is an event
            # of its own: this one ends here and the next begins, with nothing in between.
            cap = window.start_ns + self.max_ns
            if source is not None and self.demand_since.get(source, log_time) <= cap:
                self.demand_spent.add(source)
                self.rec._status(
                    Kind.KIND_SNAPSHOT,
                    f"event at its longest ({self.cfg.snapshot_max_s:g} s): the brake demand "
                    f"of source {source:#04x} that kept it going starts no new one until it "
                    "clears",
                )
                return
            self._end_snapshot()
        items = list(self.ring.drain())
        start = items[0].log_time if items else log_time
        self._open(start, event=True)
        self.window = SnapshotWindow(log_time + self.after_ns, reason, start_ns=log_time)
        for old in items:
            self._write(old)
        # The seconds before the trigger are the event: on the disk now, not at the next
        # tick, so that a power cut right after a brake keeps them (an audit lost 2.5 s of
        # them to a kill 30 ms after the trigger, 3 times in 4).
        assert self.segment is not None
        self._with_room(self.segment.flush)
        before, after = self.cfg.snapshot_before_s, self.cfg.snapshot_after_s
        self.rec._status(
            Kind.KIND_SNAPSHOT,
            f"snapshot on {reason.value}: {before:g} s before, {after:g} s after",
        )

    def _end_snapshot(self) -> None:
        self.window = None
        self._close()
        self._guard()
