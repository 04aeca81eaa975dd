"""The recording in rerun, laid out for a false-braking investigation (the only rerun importer).

One rerun recording per review (:mod:`zsd_replay.replay.review`): the camera frame as the
encoded JPEG it was recorded as, with the ROI, the keypoints (matched ones green when RANSAC
kept them, red when not) and the live trajectories; the detector's statistics against the
thresholds they were decided on; tracks and inliers; CAN speed per source; AEBS1 state, XBR
demands, brake requests and gate decisions; the detected and the true state, the AEB state
and the events as lanes of a state timeline; and a text log of events, state changes and gate
decisions. Everything is on two timelines: ``recording_time`` (timestamps: the messages'
MCAP ``log_time``, the recording's clock) and ``frame`` (the detector's frame number;
non-frame data carries the newest frame at or before it, as the replay joins them).

rerun 0.41 has no bookmarks: an event is a ``TextLog`` entry at its start (select it to jump
there) and a span on the ``state/events`` lane, from its start to its end.
"""

from __future__ import annotations

import bisect
import enum
import importlib.util
import os
import signal
import socket
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from zsd_replay.config import DetectorConfig
from zsd_replay.detector import explain
from zsd_replay.detector.result import MotionState
from zsd_replay.errors import ZsdError
from zsd_replay.gate import GateConfig
from zsd_replay.gate.events import EventKind
from zsd_replay.recording import RecordingReader
from zsd_replay.replay.engine import FrameStep, ReplayOptions, decode_image
from zsd_replay.replay.review import Review, clock_time, review_recording

__all__ = [
    "APPLICATION_ID",
    "ENTITY_PATHS",
    "FRAME_ENTITIES",
    "FRAME_TIMELINE",
    "LOG_TIMELINE",
    "MOTION_ENTITIES",
    "ViewMode",
    "blueprint",
    "rerun_binary",
    "rerun_command",
    "serve_web",
    "start_web_server",
    "stop_web_server",
    "view_recording",
    "web_viewer_url",
]

APPLICATION_ID = "zsd-replay"
LOG_TIMELINE = "recording_time"
"""The recording's clock: each message's MCAP ``log_time`` (timestamps, ns).

Not called ``log_time``: rerun has a timeline of its own by that name (the wall clock when
the SDK logged), which this module turns off so that the same input gives the same data.
"""
FRAME_TIMELINE = "frame"
"""The detector's frame number."""

IMAGE = "camera/image"
ROI = "camera/image/roi"
MASK = "camera/image/mask"  # the vehicle's mask (RoiProfile.mask), logged where it changes
KEYPOINTS = "camera/image/keypoints"
MATCHES = "camera/image/matches"
TRACKS = "camera/image/tracks"
MEAN = "displacement/mean"
MEAN_THRESHOLD = "displacement/threshold"
RETURN_GAP = "displacement/return_gap"
RETURN_MARGIN = "displacement/return_margin"
SIGMA = "spread/sigma"
SIGMA_THRESHOLD = "spread/threshold"
SHAKE = "motion/shake"
SHAKE_THRESHOLD = "motion/shake_threshold"
ONSET = "motion/onset"
ONSET_THRESHOLD = "motion/onset_threshold"
TRACK_COUNT = "tracks/tracks"
FULL_TRACKS = "tracks/full_tracks"
INLIERS = "tracks/inliers"
MATCH_COUNT = "tracks/matches"
SPEED = "can/speed"  # + "/<source>": ccvs1, obd2, ...
XBR_DEMAND = "aeb/xbr_demand"
AEBS_STATE = "aeb/aebs_system_state"
REQUESTS = "aeb/request"  # + "/aebs", "/xbr"
GATE_PASSED = "aeb/gate/passed"
GATE_SUPPRESSED = "aeb/gate/suppressed"
STATE_DETECTED = "state/detected"
STATE_TRUTH = "state/ground_truth"
STATE_AEB = "state/aeb"
STATE_EVENTS = "state/events"
LOG_EVENTS = "log/events"
LOG_DETECTOR = "log/detector"
LOG_GATE = "log/gate"

FRAME_ENTITIES = (
    IMAGE,
    ROI,
    KEYPOINTS,
    MATCHES,
    TRACKS,
    MEAN,
    MEAN_THRESHOLD,
    SIGMA,
    SIGMA_THRESHOLD,
    TRACK_COUNT,
    FULL_TRACKS,
    INLIERS,
    MATCH_COUNT,
    STATE_DETECTED,
)
"""Entities logged once per frame (the image ones only where the frame has an image)."""
MOTION_ENTITIES = (SHAKE, SHAKE_THRESHOLD, ONSET, ONSET_THRESHOLD, RETURN_GAP, RETURN_MARGIN)
"""Logged once per frame when the profile has the shake term, the onset and the return rule
(default)."""
ENTITY_PATHS = (
    *FRAME_ENTITIES,
    *MOTION_ENTITIES,
    MASK,
    f"{SPEED}/ccvs1",
    f"{SPEED}/obd2",
    XBR_DEMAND,
    AEBS_STATE,
    f"{REQUESTS}/aebs",
    f"{REQUESTS}/xbr",
    GATE_PASSED,
    GATE_SUPPRESSED,
    STATE_TRUTH,
    STATE_AEB,
    STATE_EVENTS,
    LOG_EVENTS,
    LOG_DETECTOR,
    LOG_GATE,
)
"""Every entity the viewer may log (those without data in a recording are left out)."""

_GREEN = (25, 230, 51, 255)
_RED = (242, 51, 51, 255)
_GREY = (160, 160, 160, 200)
_BLUE = (51, 153, 255, 255)
_YELLOW = (255, 217, 0, 255)
_ORANGE = (255, 140, 0, 255)
_STATE_COLOURS = {
    MotionState.STATIC.value: 0x3F7FBFFF,
    MotionState.VIBRATION.value: 0x8E6CC8FF,
    MotionState.MOVING.value: 0x2EAD4BFF,
    MotionState.UNKNOWN.value: 0x8A8A8AFF,
}
_EVENT_COLOURS = {
    EventKind.CAN_ZERO_CAMERA_MOVING.value: 0xE0A030FF,
    EventKind.CAN_MOVING_CAMERA_STANDING.value: 0xE07030FF,
    EventKind.BRAKE_AT_STANDSTILL.value: 0xE03030FF,
    EventKind.GATE_SUPPRESSION.value: 0xB040B0FF,
    EventKind.LONG_UNKNOWN.value: 0x909090FF,
}
_AEBS_NAMES = {
    0: "off",
    1: "passive",
    2: "passive",
    3: "ready",
    4: "override",
    5: "collision warning",
    6: "warning with braking",
    7: "emergency braking",
    14: "error",
    15: "not available",
}


class ViewMode(str, enum.Enum):
    """Where the rerun data goes."""

    SAVE = "save"  # an .rrd file
    SPAWN = "spawn"  # a native viewer spawned by rerun


def blueprint() -> rrb.Blueprint:
    """The layout: camera and logs on the left, plots and the state timeline on the right."""
    state_view = rrb.StateTimelineView(
        origin="state", name="state: detected / truth / AEB / events"
    )
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial2DView(origin="camera", name="camera"),
                rrb.TextLogView(origin=LOG_EVENTS, name="events"),
                rrb.TextLogView(
                    origin="log", contents=[LOG_DETECTOR, LOG_GATE], name="detector and gate"
                ),
                row_shares=[4, 1, 1],
            ),
            rrb.Vertical(
                rrb.TimeSeriesView(
                    origin="displacement", name="mean displacement and return gap vs thresholds"
                ),
                rrb.TimeSeriesView(origin="spread", name="sigma vs threshold"),
                rrb.TimeSeriesView(origin="motion", name="shake and onset vs thresholds"),
                rrb.TimeSeriesView(origin="tracks", name="tracks and inliers"),
                rrb.TimeSeriesView(origin="can", name="CAN speed (km/h)"),
                rrb.TimeSeriesView(origin="aeb", name="AEB: XBR demand, requests, gate"),
                state_view,
                row_shares=[1, 1, 1, 1, 1, 1, 2.6],
            ),
            column_shares=[5, 6],
        ),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(timeline=LOG_TIMELINE, state="expanded"),
    )


class _Logger:
    """Logs frames as they come and the rest of a review at its end."""

    def __init__(self, rec: rr.RecordingStream, config: DetectorConfig | None = None) -> None:
        self.rec = rec
        self.config = config
        self.mask_key: tuple[object, ...] | None = None
        self.last_state: str | None = None
        self.frame_times: list[int] = []
        self.frame_numbers: list[int] = []
        self._styles()

    def _styles(self) -> None:
        log = self.rec.log
        for path, name, colour, width in (
            (MEAN, "mean displacement (px)", _BLUE, None),
            (MEAN_THRESHOLD, "threshold", _RED, 1),
            (SIGMA, "sigma (px)", _BLUE, None),
            (SIGMA_THRESHOLD, "threshold", _RED, 1),
            (RETURN_GAP, "return: past older positions (px)", _GREEN, None),
            (RETURN_MARGIN, "return margin", _YELLOW, 1),
            (SHAKE, "shake (px)", _BLUE, 2),
            (SHAKE_THRESHOLD, "shake threshold", _RED, 1),
            (ONSET, "onset: past the envelope (px)", _GREEN, 2),
            (ONSET_THRESHOLD, "onset threshold", _YELLOW, 1),
        ):
            log(path, rr.SeriesLines(names=name, colors=colour, widths=width), static=True)
        for path, name, colour in (
            (TRACK_COUNT, "tracks", _BLUE),
            (FULL_TRACKS, "full tracks", _YELLOW),
            (INLIERS, "inliers", _GREEN),
            (MATCH_COUNT, "matches", _GREY),
        ):
            log(path, rr.SeriesLines(names=name, colors=colour), static=True)
        log(XBR_DEMAND, rr.SeriesLines(names="XBR demand (m/s^2)", colors=_RED), static=True)
        log(AEBS_STATE, rr.SeriesLines(names="AEBS1 system state", colors=_ORANGE), static=True)
        log(
            f"{REQUESTS}/aebs",
            rr.SeriesPoints(names="request: AEBS1", colors=_ORANGE, markers="up", marker_sizes=6),
            static=True,
        )
        log(
            f"{REQUESTS}/xbr",
            rr.SeriesPoints(names="request: XBR", colors=_RED, markers="down", marker_sizes=6),
            static=True,
        )
        log(
            GATE_PASSED,
            rr.SeriesPoints(names="gate: pass", colors=_GREEN, markers="circle", marker_sizes=5),
            static=True,
        )
        log(
            GATE_SUPPRESSED,
            rr.SeriesPoints(names="gate: suppress", colors=_BLUE, markers="cross", marker_sizes=7),
            static=True,
        )
        states = list(_STATE_COLOURS)
        for path in (STATE_DETECTED, STATE_TRUTH):
            log(
                path,
                rr.StateConfiguration(
                    values=states, colors=np.array(list(_STATE_COLOURS.values()), np.uint32)
                ),
                static=True,
            )
        log(
            STATE_EVENTS,
            rr.StateConfiguration(
                values=list(_EVENT_COLOURS),
                colors=np.array(list(_EVENT_COLOURS.values()), np.uint32),
            ),
            static=True,
        )

    def _at_frame(self, log_time: int, frame: int) -> None:
        self.rec.set_time(LOG_TIMELINE, timestamp=np.datetime64(log_time, "ns"))
        self.rec.set_time(FRAME_TIMELINE, sequence=frame)

    def _at(self, log_time: int) -> None:
        """Set both timelines for data between frames: the newest frame at or before it."""
        self.rec.set_time(LOG_TIMELINE, timestamp=np.datetime64(log_time, "ns"))
        i = bisect.bisect_right(self.frame_times, log_time)
        if i:
            self.rec.set_time(FRAME_TIMELINE, sequence=self.frame_numbers[i - 1])
        else:
            self.rec.disable_timeline(FRAME_TIMELINE)

    def _mask(self, step: FrameStep) -> None:
        """The vehicle's mask of the frame's ROI profile, where it changes (none: cleared).

        The mask is the configuration's (a results file read back shows the mask of the
        configuration given to ``view``); its fractions are of the frame's size, which the
        frame's image says.
        """
        r = step.result
        profiles = self.config.roi.profiles if self.config is not None else {}
        profile = profiles.get(r.roi_profile)
        rects = profile.mask if profile is not None else ()
        key = (r.roi_profile, r.roi_px, rects)
        if key == self.mask_key:
            return
        first = self.mask_key is None
        self.mask_key = key
        if not rects:
            if not first:
                self.rec.log(MASK, rr.Clear(recursive=False))
            return
        image = decode_image(step.jpeg, gray=True)
        if image is None:
            self.mask_key = None
            return
        h, w = image.shape
        boxes = [[x0 * w, y0 * h, x1 * w, y1 * h] for x0, y0, x1, y1 in rects]
        self.rec.log(
            MASK,
            rr.Boxes2D(
                array=np.array(boxes, np.float32),
                array_format=rr.Box2DFormat.XYXY,
                colors=_RED,
                labels=["mask"] * len(boxes),
            ),
        )

    def frame(self, step: FrameStep) -> None:
        """One replayed frame: the image with its overlay, the statistics, the state."""
        r = step.result
        log = self.rec.log
        self._at_frame(step.log_time, r.frame)
        self.frame_times.append(step.log_time)
        self.frame_numbers.append(r.frame)
        if step.jpeg:
            media = "image/png" if step.image_format.lower() == "png" else "image/jpeg"
            log(IMAGE, rr.EncodedImage(contents=step.jpeg, media_type=media))
            roi = r.roi_px
            log(
                ROI,
                rr.Boxes2D(
                    array=[roi.x0, roi.y0, roi.x1, roi.y1],
                    array_format=rr.Box2DFormat.XYXY,
                    colors=_YELLOW,
                    labels=f"ROI {r.roi_profile}",
                ),
            )
            self._mask(step)
            ov = r.overlay
            if ov is not None:
                log(KEYPOINTS, rr.Points2D(ov.keypoints, colors=_GREY, radii=1.0))
                colours = np.where(ov.inlier[:, None], _GREEN, _RED).astype(np.uint8)
                log(MATCHES, rr.Points2D(ov.matched, colors=colours, radii=2.0))
                strips = [p for p in ov.track_points if len(p) >= 2]
                log(TRACKS, rr.LineStrips2D(strips, colors=_BLUE, radii=0.5))
        # The bars the detector decided this frame against, carried by the result itself
        # (a results file of another profile is plotted against its own thresholds).
        th = r.thresholds
        log(MEAN, rr.Scalars(r.mean_displacement_px))
        log(SIGMA, rr.Scalars(r.sigma_px))
        if th is not None:
            log(MEAN_THRESHOLD, rr.Scalars(th.mean))
            log(SIGMA_THRESHOLD, rr.Scalars(th.sigma))
            if th.return_margin is not None:
                log(RETURN_GAP, rr.Scalars(r.return_gap_px))
                log(RETURN_MARGIN, rr.Scalars(th.return_margin))
            if th.shake > 0.0:
                log(SHAKE, rr.Scalars(r.shake_px))
                log(SHAKE_THRESHOLD, rr.Scalars(th.shake))
            if th.onset_excess > 0.0:
                log(ONSET, rr.Scalars(r.onset_excess_px))
                log(ONSET_THRESHOLD, rr.Scalars(th.onset_bar(r.onset_envelope_px)))
        log(TRACK_COUNT, rr.Scalars(r.tracks))
        log(FULL_TRACKS, rr.Scalars(r.full_tracks))
        log(INLIERS, rr.Scalars(r.inliers))
        log(MATCH_COUNT, rr.Scalars(r.matches))
        if r.state.value != self.last_state:
            log(STATE_DETECTED, rr.StateChange(state=r.state.value))
            log(
                LOG_DETECTOR,
                rr.TextLog(f"frame {r.frame}: {explain(r)}", level="INFO"),
            )
            self.last_state = r.state.value

    def finish(self, review: Review) -> None:
        """CAN, AEB, gate, ground truth and events: known once the review is complete."""
        log = self.rec.log
        sources: set[str] = set()
        for s in review.speeds:
            if s.speed_kmh is None:
                continue
            path = f"{SPEED}/{s.source}"
            if s.source not in sources:
                log(path, rr.SeriesLines(names=f"{s.source} (km/h)"), static=True)
                sources.add(s.source)
            self._at(s.log_time)
            log(path, rr.Scalars(s.speed_kmh))
        previous_aeb: str | None = None
        for a in review.aeb:
            self._at(a.log_time)
            log(AEBS_STATE, rr.Scalars(a.system_state))
            name = _AEBS_NAMES.get(a.system_state, f"state {a.system_state}")
            if name != previous_aeb:
                log(STATE_AEB, rr.StateChange(state=name))
                previous_aeb = name
        for x in review.xbr:
            self._at(x.log_time)
            log(XBR_DEMAND, rr.Scalars(x.accel_mps2))
        for q in review.requests:
            self._at(q.log_time)
            log(f"{REQUESTS}/{q.kind}", rr.Scalars(0.0))
        for d in review.decisions:
            self._at(d.log_time)
            log(GATE_SUPPRESSED if d.suppressed else GATE_PASSED, rr.Scalars(1.0))
            state = d.detector_state.value if d.detector_state is not None else "no result"
            can = "unknown" if d.can_speed_kmh is None else f"{d.can_speed_kmh:.1f} km/h"
            log(
                LOG_GATE,
                rr.TextLog(
                    f"{d.request_kind or 'request'}: {d.action.value} ({d.reason.value}); "
                    f"camera {state}, CAN {can}",
                    level="WARN" if d.suppressed else "DEBUG",
                ),
            )
        frame_of = dict(zip(self.frame_times, self.frame_numbers, strict=True))
        previous_truth: str | None = None
        for log_time, truth in sorted(review.labels.items()):
            if log_time not in frame_of or truth.state == previous_truth:
                continue
            self._at_frame(log_time, frame_of[log_time])
            log(STATE_TRUTH, rr.StateChange(state=truth.state))
            previous_truth = truth.state
        self._events(review)

    def _events(self, review: Review) -> None:
        log = self.rec.log
        origin = review.recording_start
        # A lane of spans: each event from its start; the lane clears at its end, unless
        # another event has started by then.
        marks: list[tuple[int, int, str]] = []
        for e in review.events:
            marks.append((e.start_ns, 1, e.kind.value))
            marks.append((max(e.end_ns, e.start_ns + 1), 0, e.kind.value))
        active: list[str] = []
        for when, opens, kind in sorted(marks, key=lambda m: (m[0], m[1])):
            if opens:
                active.append(kind)
            else:
                active.remove(kind)
            self._at(when)
            if active:
                log(STATE_EVENTS, rr.StateChange(state=active[-1]))
            else:
                log(STATE_EVENTS, rr.StateChange.from_fields(clear_unset=True))
        for e in review.events:
            self._at(e.start_ns)
            level = "ERROR" if e.kind is EventKind.BRAKE_AT_STANDSTILL else "WARN"
            log(
                LOG_EVENTS,
                rr.TextLog(f"{clock_time(e.start_ns)} UTC  {e.summary(origin)}", level=level),
            )


def view_recording(
    reader: RecordingReader,
    config: DetectorConfig,
    options: ReplayOptions | None = None,
    *,
    mode: ViewMode = ViewMode.SAVE,
    rrd_path: Path | None = None,
    use_results: bool | None = None,
    on_frame: Callable[[FrameStep], None] | None = None,
    gate_config: GateConfig | None = None,
    recording_id: str | None = None,
) -> Review:
    """Review ``reader``'s recording (see ``review_recording``) and log it to rerun.

    ``ViewMode.SAVE`` writes ``rrd_path`` (rerun's file sink writes the file itself);
    ``ViewMode.SPAWN`` starts a native viewer and streams to it while replaying.
    ``recording_id`` defaults to the recording's start time, so the same input gives the
    same rerun recording id.
    """
    if mode is ViewMode.SAVE and rrd_path is None:
        raise ZsdError("view: saving needs a path for the .rrd file")
    start = reader.summary().start_time or 0
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=recording_id or f"zsd-{start}")
    rec.set_log_time_enabled(False)
    rec.set_log_tick_enabled(False)
    layout = blueprint()
    try:
        if mode is ViewMode.SAVE:
            assert rrd_path is not None
            rec.save(rrd_path, default_blueprint=layout)
        else:
            rerun = Path(sys.executable).parent / "rerun"
            rr.spawn(
                recording=rec,
                default_blueprint=layout,
                executable_path=str(rerun) if rerun.exists() else None,
            )
    except (OSError, RuntimeError) as err:
        raise ZsdError(f"rerun: cannot {mode.value}: {err}") from err
    rec.send_recording_start_time_nanos(start)
    logger = _Logger(rec, config)

    def frame(step: FrameStep) -> None:
        logger.frame(step)
        if on_frame is not None:
            on_frame(step)

    try:
        review = review_recording(
            reader,
            config,
            options,
            use_results=use_results,
            on_frame=frame,
            gate_config=gate_config,
        )
        logger.finish(review)
    finally:
        rec.flush()
        rec.disconnect()
    return review


def web_viewer_url(web_port: int, grpc_port: int) -> str:
    """The address of the web viewer served by :func:`serve_web`, on the loopback interface."""
    return f"http://127.0.0.1:{web_port}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{grpc_port}%2Fproxy"


def rerun_binary() -> str:
    """The rerun viewer program of rerun-sdk, the one ``python -m rerun`` runs.

    ``RERUN_CLI_PATH`` overrides it, as it does for ``python -m rerun``.
    """
    override = os.environ.get("RERUN_CLI_PATH")
    if override:
        return override
    spec = importlib.util.find_spec("rerun_cli")
    if spec is None or not spec.submodule_search_locations:
        raise ZsdError("rerun: rerun-sdk's viewer program (package rerun_cli) is not installed")
    folder = Path(next(iter(spec.submodule_search_locations)))
    bundled = folder / "Rerun.app" / "Contents" / "MacOS" / "Rerun"
    if sys.platform == "darwin" and bundled.exists():
        return str(bundled)
    return str(folder / ("rerun.exe" if sys.platform == "win32" else "rerun"))


def rerun_command(rrd_path: Path, *, web_port: int, grpc_port: int) -> list[str]:
    """The rerun CLI command that serves ``rrd_path`` to a web viewer on 127.0.0.1 only."""
    return [
        rerun_binary(),
        str(rrd_path),
        "--web-viewer",
        "--bind",
        "127.0.0.1",
        "--web-viewer-port",
        str(web_port),
        "--port",
        str(grpc_port),
    ]


# Run by this Python in the new process, then replaced by the server (execv): on Linux it
# asks the kernel for SIGTERM when the thread that started it ends (PR_SET_PDEATHSIG, which
# survives the exec), so a parent killed with SIGKILL, which can stop nothing, still stops
# its server. A program of its own rather than a preexec_fn, which is not safe in a process
# that runs threads, as one that has used rerun's SDK does. A parent gone before the request
# was made is seen by the parent pid having changed. Run isolated (-I -S): only the standard
# library is imported.
_DIE_WITH_PARENT = """\
import ctypes, os, signal, sys
PR_SET_PDEATHSIG = 1
if sys.platform.startswith("linux"):
    if ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0):
        sys.exit("rerun: PR_SET_PDEATHSIG: " + os.strerror(ctypes.get_errno()))
    if os.getppid() != int(sys.argv[1]):
        sys.exit(0)
try:
    os.execv(sys.argv[2], sys.argv[2:])
except OSError as err:
    sys.exit(f"rerun: cannot run {sys.argv[2]!r}: {err.strerror or err}")
"""


def start_web_server(
    rrd_path: Path, *, web_port: int, grpc_port: int, **popen: Any
) -> subprocess.Popen[bytes]:
    """Start rerun's web viewer server for ``rrd_path`` on 127.0.0.1, in its own process group.

    The server is the process started (no ``python -m rerun`` wrapper between them), and on
    Linux it gets SIGTERM when the thread that called this ends, however it ends: even a
    ``kill -9`` of this process leaves no server behind on the ports. So call it from a
    thread that lives as long as the server should (the CLI's main thread).
    :func:`stop_web_server` stops its process group.
    """
    cmd = rerun_command(rrd_path, web_port=web_port, grpc_port=grpc_port)
    if not os.access(cmd[0], os.X_OK):
        fix = "set by RERUN_CLI_PATH" if os.environ.get("RERUN_CLI_PATH") else "reinstall rerun-sdk"
        raise ZsdError(f"rerun: no viewer program at {cmd[0]!r} ({fix})")
    launch = [sys.executable, "-I", "-S", "-c", _DIE_WITH_PARENT, str(os.getpid()), *cmd]
    try:
        proc: subprocess.Popen[bytes] = subprocess.Popen(
            launch, stdin=subprocess.DEVNULL, start_new_session=True, **popen
        )
        return proc
    except OSError as err:
        raise ZsdError(f"rerun: cannot start {sys.executable!r}: {err}") from err


def stop_web_server(proc: subprocess.Popen[bytes], *, timeout: float = 10.0) -> int:
    """Stop a server from :func:`start_web_server` and every process it started."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            break
        try:
            return proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            continue
    return proc.wait()


def serve_web(
    rrd_path: Path,
    *,
    web_port: int = 9090,
    grpc_port: int = 9876,
    on_ready: Callable[[str], None] | None = None,
) -> int:
    """Serve ``rrd_path`` to the web viewer on 127.0.0.1 until Ctrl-C; the CLI's exit code.

    Runs rerun's own CLI (``rerun FILE --web-viewer --bind 127.0.0.1``): the SDK's
    ``serve_grpc`` cannot choose its bind address and would listen on every interface.
    """
    require_free_ports(web_port, grpc_port)
    proc = start_web_server(rrd_path, web_port=web_port, grpc_port=grpc_port)
    try:
        if on_ready is not None:
            on_ready(web_viewer_url(web_port, grpc_port))
        return proc.wait()
    except KeyboardInterrupt:  # Ctrl-C, or SIGTERM, which the CLI raises as one
        stop_web_server(proc)
        return 0
    finally:
        if proc.poll() is None:
            stop_web_server(proc)


def require_free_ports(web_port: int, grpc_port: int) -> None:
    """Raise ``ZsdError`` in one line when the web viewer's ports are taken on 127.0.0.1."""
    for name, port in (("--web-port", web_port), ("--grpc-port", grpc_port)):
        if not port_free(port):
            raise ZsdError(f"{name} {port}: 127.0.0.1:{port} is in use; choose another port")


def port_free(port: int) -> bool:
    """Whether a server could listen on 127.0.0.1:``port`` now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        # As a server binds: a port left in TIME_WAIT by an earlier viewer is free.
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True
