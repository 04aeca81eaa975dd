"""Camera health: whether a frame is fresh evidence of the scene at all (pure: no I/O, no clock).

A frozen image is the commonest camera fault (a capture driver that hangs and hands out its
last buffer, a cable glitch with last-frame hold) and it looks exactly like a truck
standing still: every trajectory full, every displacement 0. So, before the detector looks
for motion, each frame is checked here, and a frame that fails says ``unknown`` with its
own reason. Two kinds of fault:

- **No evidence** (``FROZEN``, ``BLACK``, ``SATURATED``, ``BAD_FRAME`` for a blank ROI):
  the frame says nothing of the scene and does not enter the window; the trajectories and
  the motion history wait for the next good frame. When it comes more than
  ``max_gap_periods`` frame periods after the window's last frame, the window restarts.
- **A broken timeline** (``TIME_BACKWARDS``, ``FRAME_GAP``, ``RESOLUTION_CHANGE``): the
  frame is good but cannot continue the window (its time is not after the last frame's,
  or frames are missing, or its pixels are in other coordinates): the window restarts at
  it, so the frames after it are ``warmup`` until the window is full again.

What a repeated frame means, per kind of source (measured on the synthetic scene, ROI of a
704 x 576 frame; share of ROI pixels that change between two consecutive frames):

- **Live camera**: a sensor always shows noise; a still scene changes 80 % of the ROI's
  pixels from one frame to the next (96 % at night's gain). A repeated frame is a frozen
  or duplicated buffer, never a still scene, from the first repeat on.
- **JPEG recording** (the recorder's, or ``synth``): JPEG keeps most of that noise
  (68-82 % at q85; 6 % on a low-texture scene and 59 % on asphalt at q35; 0.7 % even at
  q10 on low texture) and encodes equal pixels into equal bytes, so a frozen buffer
  stays exactly frozen. The same rule holds: frozen from the first repeat.
- **Imported video** (H.264 and other inter-frame codecs, through ``import``, which
  re-encodes each decoded frame as JPEG): an encoder skips the blocks that did not change
  beyond its quantizer, so a still scene decodes into exact repeats: x264 at CRF 23 after
  about a second of a standing truck with the engine off, at CRF 35 within a second, at
  CRF 45 even an idling cab's 0.2-0.6 px shake. There a repeat cannot tell a frozen camera
  from a still scene, and no count of repeats can either (a still scene repeats until the
  next key frame, seconds). Both read ``frozen``: the safe side, at the cost of the gate's
  benefit on a perfectly still scene in heavily compressed video. A scene that moves is
  never repeated by an encoder (at CRF 23 an idling cab changes 6-50 % of the pixels), so
  no moving frame is lost to this rule.

Exact equality or a tolerance: a camera whose capture froze while the DVR keeps burning a
running clock into the picture changes 0.03-0.08 % of the ROI's pixels (0.1-0.25 % after
JPEG spreads them over 8 x 8 blocks), which exact equality would call fresh. A tolerance of
``frozen_share`` (0.5 %) catches it and sits more than ten times below the least a live
sensor changes at q35 (6 %); it is at most 2 % (``config.HealthConfig``), so it never
reaches a live scene.

A repeated frame that is one duplicate (a live source handing out a buffer twice) is one
``frozen`` frame and no more: it is left out of the window, and the next fresh frame,
two frame periods after the window's last, continues it.

A capture that hangs does not always hand out its last buffer: it can keep cycling
through its ring of buffers (V4L2 drivers keep 4 by default, double buffering 2), and a
ring of N shows the same pixels every N frames. A ring of 2 or 4 divides the trajectory
window's four intervals, so the window starts and ends on the same buffer and reads
standing still, though no frame equals the one just before it. So a frame is compared
with each of the ``repeat_frames`` frames seen before it (8: every ring up to 8 buffers):
a live sensor's noise never repeats an earlier frame, a ring of buffers does. Each
compare looks at every 4th pixel each way first, and at the whole ROI only for a frame
that could still be a repeat (27 us a whole compare over a 704 x 576 frame's ROI on one
core; the check as a whole, eight earlier frames, about 0.25 ms).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from zsd_replay.config import HealthConfig
from zsd_replay.detector.result import Roi, UnknownReason

__all__ = [
    "NO_EVIDENCE",
    "CameraHealth",
    "HealthVerdict",
    "changed_share",
    "frame_fault",
    "timeline_fault",
]

U8Array = npt.NDArray[np.uint8]

NO_EVIDENCE = frozenset(
    {UnknownReason.FROZEN, UnknownReason.BLACK, UnknownReason.SATURATED, UnknownReason.BAD_FRAME}
)
"""The reasons of a frame that says nothing of the scene and does not enter the window."""

_PERIODS = 8  # frame intervals the frame period is the median of
# Every _THUMB-th pixel each way is looked at first; a frame that differs from an earlier
# one in more of those than a repeat could (see CameraHealth._repeats) is no repeat of it.
_THUMB = 4
_THUMB_SHARE = 0.05  # never prune below this: a live frame differs in 6-96 % of its pixels


@dataclass(frozen=True, slots=True)
class HealthVerdict:
    """What the health check says of one frame.

    ``reason``: ``NONE`` for a healthy frame, else why it is unknown. ``feed``: whether the
    frame enters the window (False for the reasons in :data:`NO_EVIDENCE`). ``restart``:
    whether the window restarts at this frame before it enters.
    """

    reason: UnknownReason
    feed: bool
    restart: bool


def frame_fault(
    crop: U8Array,
    *,
    mask: U8Array | None = None,
    black_level: int = 24,
    saturated_level: int = 235,
    extreme_share: float = 0.98,
    blank_std: float = 2.0,
) -> UnknownReason:
    """``BLACK``, ``SATURATED`` or ``BAD_FRAME`` (blank) for an ROI with nothing to see.

    Black: at least ``extreme_share`` of the pixels at or below ``black_level``; saturated:
    at or above ``saturated_level``; blank: a standard deviation under ``blank_std`` (a
    uniform grey, a "no signal" screen). ``NONE`` otherwise. With ``mask`` (255: scene,
    0: the vehicle's own parts), only the scene's pixels count; an ROI masked whole is
    ``BAD_FRAME``.
    """
    if mask is not None:
        return _masked_fault(crop, mask, black_level, saturated_level, extreme_share, blank_std)
    n = crop.size
    if n == 0:
        return UnknownReason.BAD_FRAME
    need = extreme_share * n
    if np.count_nonzero(crop <= black_level) >= need:
        return UnknownReason.BLACK
    if np.count_nonzero(crop >= saturated_level) >= need:
        return UnknownReason.SATURATED
    _, std = cv2.meanStdDev(crop)
    if float(std[0, 0]) < blank_std:
        return UnknownReason.BAD_FRAME
    return UnknownReason.NONE


def _masked_fault(
    crop: U8Array,
    mask: U8Array,
    black_level: int,
    saturated_level: int,
    extreme_share: float,
    blank_std: float,
) -> UnknownReason:
    """:func:`frame_fault` over the pixels ``mask`` keeps."""
    keep = mask > 0
    n = int(np.count_nonzero(keep))
    if n == 0 or mask.shape != crop.shape:
        return UnknownReason.BAD_FRAME
    need = extreme_share * n
    if np.count_nonzero((crop <= black_level) & keep) >= need:
        return UnknownReason.BLACK
    if np.count_nonzero((crop >= saturated_level) & keep) >= need:
        return UnknownReason.SATURATED
    _, std = cv2.meanStdDev(crop, mask=mask)
    if float(std[0, 0]) < blank_std:
        return UnknownReason.BAD_FRAME
    return UnknownReason.NONE


def changed_share(prev: U8Array, cur: U8Array, mask: U8Array | None = None) -> float:
    """The share of pixels that differ at all between two equal-sized 8-bit images.

    With ``mask``, of the pixels it keeps (255) only.
    """
    if prev.shape != cur.shape or cur.size == 0:
        return 1.0
    diff = cv2.absdiff(prev, cur)
    if mask is None:
        return float(cv2.countNonZero(diff)) / float(cur.size)
    n = cv2.countNonZero(mask)
    if mask.shape != cur.shape or n == 0:
        return 1.0
    return float(cv2.countNonZero(cv2.bitwise_and(diff, mask))) / float(n)


def timeline_fault(
    log_time: int,
    *,
    last_seen: int | None,
    last_fed: int | None,
    period: float | None,
    max_gap_periods: float,
) -> UnknownReason:
    """``TIME_BACKWARDS`` or ``FRAME_GAP`` for a frame that cannot continue the window.

    Backwards: ``log_time`` (ns) is not after the last frame seen. A gap: it lies more
    than ``max_gap_periods`` frame periods (``period``, ns) after the window's last frame
    (``last_fed``). ``NONE`` otherwise, and without a period yet.
    """
    if last_seen is not None and log_time <= last_seen:
        return UnknownReason.TIME_BACKWARDS
    if last_fed is None or period is None or period <= 0.0:
        return UnknownReason.NONE
    if log_time - last_fed > max_gap_periods * period:
        return UnknownReason.FRAME_GAP
    return UnknownReason.NONE


class CameraHealth:
    """The health check over a stream of frames: keeps the frame before and the frame period.

    Call :meth:`check` once per frame in arrival order, and :meth:`fed` when the frame
    entered the window (the check says whether it may).
    """

    def __init__(self, config: HealthConfig | None = None) -> None:
        self.config = config if config is not None else HealthConfig()
        self.reset()

    def reset(self) -> None:
        """Forget every frame seen."""
        # The frames seen, newest last (copies): the one before, and the ring a hung
        # capture may cycle through.
        self._seen: deque[tuple[U8Array, U8Array]] = deque(maxlen=self.config.repeat_frames)
        self._last_seen: int | None = None
        self._last_fed: int | None = None
        self._fed_shape: tuple[int, ...] | None = None
        self._intervals: deque[int] = deque(maxlen=_PERIODS)

    @property
    def period(self) -> float | None:
        """The frame period, ns: the median of the recent intervals between frames seen.

        Frames seen, not frames fed: a frozen camera keeps sending at its rate, so the
        intervals across a freeze do not stretch the period the gap is measured in.
        """
        return float(np.median(self._intervals)) if self._intervals else None

    def check(
        self, gray: U8Array, roi: Roi, log_time: int, mask: U8Array | None = None
    ) -> HealthVerdict:
        """Check the gray frame ``gray`` at ``log_time`` (ns) over ``roi``.

        ``mask`` (the ROI's size; 255 scene, 0 the vehicle's own parts) keeps the masked
        pixels out of every check: the thresholds were set on what the camera sees of the
        scene, and a hood or a burned-in clock says nothing of whether the sensor is live.
        """
        c = self.config
        crop = gray[roi.y0 : roi.y1, roi.x0 : roi.x1]
        # What the frame shows first: a black frame held frozen is black.
        fault = frame_fault(
            crop,
            mask=mask,
            black_level=c.black_level,
            saturated_level=c.saturated_level,
            extreme_share=c.extreme_share,
            blank_std=c.blank_std,
        )
        thumb = np.ascontiguousarray(gray[::_THUMB, ::_THUMB])
        if fault is UnknownReason.NONE and self._repeats(crop, thumb, gray.shape, roi, mask):
            fault = UnknownReason.FROZEN
        timeline = timeline_fault(
            log_time,
            last_seen=self._last_seen,
            last_fed=self._last_fed,
            period=self.period,
            max_gap_periods=c.max_gap_periods,
        )
        # A copy: a capture that hands out the same buffer, rewritten, must not make the
        # frame before equal to this one.
        self._seen.append((gray.copy(), thumb))
        if self._last_seen is not None and log_time > self._last_seen:
            self._intervals.append(log_time - self._last_seen)
        # The newest time, even backwards: a clock set back once is one restart, not a
        # stream of frames all "before" the time it left.
        self._last_seen = log_time
        if fault is not UnknownReason.NONE:
            return HealthVerdict(fault, feed=False, restart=False)
        if self._fed_shape is not None and gray.shape != self._fed_shape:
            return HealthVerdict(UnknownReason.RESOLUTION_CHANGE, feed=True, restart=True)
        if timeline is not UnknownReason.NONE:
            return HealthVerdict(timeline, feed=True, restart=True)
        return HealthVerdict(UnknownReason.NONE, feed=True, restart=False)

    def _repeats(
        self,
        crop: U8Array,
        thumb: U8Array,
        shape: tuple[int, ...],
        roi: Roi,
        mask: U8Array | None,
    ) -> bool:
        """Whether ``crop`` repeats, within ``frozen_share``, any frame seen of the same size.

        Each frame seen is first compared on every ``_THUMB``-th pixel each way (its
        ``thumb``, 1/16 of the pixels): a live frame differs there in most of them and needs
        no more; one that differs there in no more pixels than a repeat could is compared
        whole, so the pre-check never hides a repeat (nor with a mask that keeps few or none
        of the pixels looked at).
        """
        share = self.config.frozen_share
        t = _THUMB
        box = (slice(-(-roi.y0 // t), -(-roi.y1 // t)), slice(-(-roi.x0 // t), -(-roi.x1 // t)))
        small = thumb[box]
        small_mask = None
        looked, kept = small.size, crop.size
        if mask is not None:
            # the ROI's mask on the pixels the thumb keeps: those at multiples of _THUMB
            small_mask = np.ascontiguousarray(mask[(-roi.y0) % t :: t, (-roi.x0) % t :: t])
            looked, kept = cv2.countNonZero(small_mask), cv2.countNonZero(mask)
        # A frame within `share` of an earlier one over the ROI differs from it in at most
        # share * kept pixels, so in at most that many of the `looked` at: a bound, not a
        # guess (16 x share when nothing is masked). Above it, the frame is no repeat.
        near = max(_THUMB_SHARE, share * kept / looked) if looked else 1.0
        for before, before_thumb in reversed(self._seen):  # the frame before first
            if before.shape != shape:
                continue
            if near < 1.0 and changed_share(before_thumb[box], small, small_mask) > near:
                continue  # a live frame: it differs in more of the pixels looked at
            if changed_share(before[roi.y0 : roi.y1, roi.x0 : roi.x1], crop, mask) <= share:
                return True
        return False

    def fed(self, gray: U8Array, log_time: int) -> None:
        """Note that the frame at ``log_time`` entered the window."""
        self._last_fed = log_time
        self._fed_shape = gray.shape
