"""The zero-speed detector: one frame in, one ``DetectorResult`` out (paper figure 1)."""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass, replace
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from zsd_replay.config import DetectorConfig
from zsd_replay.detector.background import (
    MAX_MOVER_CELLS,
    MIN_CELLS,
    MIN_SHARE,
    kept_background,
    occupied_cells,
    translation_cluster,
)
from zsd_replay.detector.decision import (
    Evidence,
    Onset,
    came_back,
    decide,
    frame_thresholds,
    onset_fires,
)
from zsd_replay.detector.enhance import adaptive_clip, apply_clahe, grey_std, to_gray
from zsd_replay.detector.features import Features, ThresholdAdapter, detect_sift
from zsd_replay.detector.flow import PointTracker, normalise, to_frame
from zsd_replay.detector.health import CameraHealth
from zsd_replay.detector.light import cell_levels, light_changed
from zsd_replay.detector.matching import MatchResult, match_frames, verify_matches
from zsd_replay.detector.parts import PointChains, scene_behind_parts, scene_spans
from zsd_replay.detector.result import (
    DetectorResult,
    Latency,
    MotionState,
    Overlay,
    Roi,
    Thresholds,
    TrackBlock,
    UnknownReason,
    VehicleSignals,
)
from zsd_replay.detector.roi import mask_pixels, roi_pixels, select_profile
from zsd_replay.detector.statistics import (
    displacement_stats,
    excursion,
    global_motion,
    never_moved,
    onset_excess,
    parallax_spread,
    path_extent,
    return_gap,
    reverses,
    shake_rms,
    steady_motion,
)
from zsd_replay.detector.tracks import TrackManager

__all__ = ["ZeroSpeedDetector"]

_BLANK_STD = 2.0  # a region this flat (0..255 grey levels) has nothing to track

U8Array = npt.NDArray[np.uint8]
F64Array = npt.NDArray[np.float64]


def _flags(n: int, idx: npt.NDArray[np.integer[Any]]) -> npt.NDArray[np.bool_]:
    """A flag per feature of ``n``, True at ``idx``."""
    out = np.zeros(n, np.bool_)
    out[idx] = True
    return out


def _ms(start: int, end: int) -> float:
    return (end - start) / 1e6


def _mean_level(image: npt.NDArray[Any]) -> float:
    """The mean grey level, as ``image.mean()`` gives it.

    For 8-bit pixels OpenCV's sum is the same integer numpy's float sum reaches (every
    partial sum is an integer well under 2**53), so the division gives the same float,
    at a fifteenth of the cost (0.2 ms a frame on the ROI of a 704x576 frame).
    """
    if image.dtype == np.uint8 and image.ndim == 2 and image.size:
        return float(cv2.sumElems(image)[0]) / image.size
    return float(image.mean())


@dataclass(frozen=True, slots=True)
class _Launch:
    """A launch the onset rule saw, held while the image stays past the envelope it left.

    The way the image left (unit vector), how far along it the envelope reached, the bar
    the image cleared past that, and how many more frames the launch may hold.
    """

    direction: tuple[float, float]
    edge: float
    bar: float
    left: int


class ZeroSpeedDetector:
    """Classifies each frame as static, vibration, moving or unknown.

    Feed frames in time order with :meth:`process`; the detector keeps the previous
    frame's features and the trajectories between calls and touches no clock except to
    measure its own latency, which never enters a digest.
    """

    def __init__(self, config: DetectorConfig | None = None, *, overlay: bool = False) -> None:
        self.config = config if config is not None else DetectorConfig()
        self.overlay = overlay
        f = self.config.features
        self._adapter = ThresholdAdapter(
            contrast_threshold=f.contrast_threshold,
            edge_threshold=f.edge_threshold,
            max_features=f.max_features,
            target_min=f.target_min,
            relax_factor=f.relax_factor,
            max_relax=f.max_relax,
            enabled=f.adaptive,
        )
        t = self.config.tracks
        self._tracks = TrackManager(
            window=t.window,
            max_missed=t.max_missed,
            gate_px=t.gate_px,
            predict_missed=t.predict_missed,
        )
        fl = self.config.flow
        self._flow = (
            PointTracker(
                max_points=fl.max_points,
                quality=fl.quality,
                min_distance_px=fl.min_distance_px,
                block_px=fl.block_px,
                win_px=fl.win_px,
                levels=fl.levels,
                fb_max_px=fl.fb_max_px,
                fb_noise_factor=fl.fb_noise_factor,
                fb_noisy_max_px=fl.fb_noisy_max_px,
                redetect_every=fl.redetect_every,
                redetect_below=fl.redetect_below,
            )
            if fl.method == "lk"
            else None
        )
        self._health = CameraHealth(self.config.health)
        # The vehicle's mask per (profile, frame size, work size): None where it masks nothing.
        self._masks: dict[tuple[str, int, int], U8Array | None] = {}
        self.reset()

    def reset(self) -> None:
        """Start over as if no frame had been seen."""
        self._frame = 0
        self._profile: str | None = None
        self._roi: Roi | None = None  # the last frame's, for a frame that cannot be read
        self._health.reset()
        self._restart()

    def _restart(self) -> None:
        """Restart the window (trajectories, motion history, warm-up); frames keep counting."""
        self._since_reset = 0
        self._prev: Features | None = None
        self._motions: deque[tuple[float, float]] = deque(maxlen=self.config.tracks.window - 1)
        # The image's position (global motions summed) over the onset and return
        # histories, newest last.
        d = self.config.decision
        self._positions: deque[tuple[float, float]] = deque(
            maxlen=max(d.onset_history, d.return_history) + 1
        )
        self._times: deque[int] = deque(maxlen=self.config.tracks.window)
        # Whether the tracker was noise-limited, over the window's intervals.
        self._noise_limited: deque[bool] = deque(maxlen=self.config.tracks.window - 1)
        self._last_brightness: float | None = None
        self._last_cells: npt.NDArray[np.float64] | None = None
        self._light_hold = 0
        self._launch: _Launch | None = None
        # The background's translations over the window's intervals (background.py).
        self._background: deque[tuple[float, float]] = deque(maxlen=self.config.tracks.window - 1)
        # Which of the last frame's features were the still background (background_keep).
        self._background_points: npt.NDArray[np.bool_] | None = None
        # Every tracked point's positions over the window, for the parts rule (parts.py).
        parts = self.config.matching.parts
        self._chains = PointChains(self.config.tracks.window) if parts else None
        self._adapter.reset()
        self._tracks.reset()
        if self._flow is not None:
            self._flow.reset()

    def process(
        self,
        frame: npt.NDArray[Any],
        log_time: int,
        signals: VehicleSignals | None = None,
    ) -> DetectorResult:
        """Take the next frame (gray or BGR) at ``log_time`` ns and say what the truck does."""
        cfg = self.config
        t0 = time.perf_counter_ns()
        gray = to_gray(frame)
        height, width = gray.shape

        profile = select_profile(cfg.roi, signals)
        switched = self._profile is not None and profile != self._profile
        self._profile = profile
        roi = roi_pixels(cfg.roi.profiles[profile], width, height)
        self._roi = roi
        crop = gray[roi.y0 : roi.y1, roi.x0 : roi.x1]
        keep = self._mask(profile, width, height)
        # Camera health first: a frame that is no evidence of the scene stays out of the
        # window; one that breaks the timeline restarts the window at itself.
        health = self._health.check(gray, roi, log_time, keep)
        if not health.feed:
            return self._no_evidence(health.reason, log_time, roi, profile, switched, t0)
        if health.restart:
            self._restart()
        self._health.fed(gray, log_time)
        t1 = time.perf_counter_ns()

        e = cfg.enhance
        clip = adaptive_clip(
            crop,
            base_clip=e.clahe_clip,
            target_std=e.target_std,
            clip_min=e.clip_min,
            clip_max=e.clip_max,
            adaptive=e.adaptive,
        )
        blank = grey_std(crop) < _BLANK_STD
        scale = 1.0
        work = crop
        if 0 < e.work_width < crop.shape[1]:
            scale = e.work_width / crop.shape[1]
            size = (e.work_width, max(1, round(crop.shape[0] * scale)))
            work = np.asarray(cv2.resize(crop, size, interpolation=cv2.INTER_AREA), np.uint8)
        # Lucas-Kanade tracks the work image itself unless told to track the enhanced one;
        # then CLAHE is needed only on the frames that look for new corners (1 in 5 here).
        lazy = self._flow is not None and cfg.flow.track_on != "enhanced"
        enhanced = work if lazy else apply_clahe(work, clip=clip, grid=e.clahe_grid)
        work_keep = keep
        if keep is not None and keep.shape != work.shape:
            # A work pixel partly on the mask is masked (INTER_AREA averages it below 255).
            size = (work.shape[1], work.shape[0])
            shrunk = cv2.resize(keep, size, interpolation=cv2.INTER_AREA)
            work_keep = np.where(shrunk >= 255, 255, 0).astype(np.uint8)
        t2 = time.perf_counter_ns()

        contrast, edge = self._adapter.thresholds
        m = cfg.matching
        prev = self._prev
        if self._flow is not None:
            feats, match, t3 = self._track_flow(work, enhanced, clip, blank, roi, scale, work_keep)
        else:
            feats = (
                Features.empty()
                if blank
                else detect_sift(
                    enhanced,
                    max_features=cfg.features.max_features,
                    contrast_threshold=contrast,
                    edge_threshold=edge,
                    offset=(roi.x0, roi.y0),
                    scale=scale,
                    keep=work_keep,
                )
            )
            self._adapter.update(len(feats))
            t3 = time.perf_counter_ns()
            if prev is not None and len(prev) and len(feats):
                match = match_frames(
                    prev.points,
                    prev.descriptors,
                    feats.points,
                    feats.descriptors,
                    ratio=m.ratio,
                    k=m.knn_k,
                    **self._ransac(),
                )
            else:
                match = MatchResult.none()
        t4 = time.perf_counter_ns()

        d = cfg.decision
        self._times.append(log_time)
        th = frame_thresholds(d, cfg.tracks.window, width, self._times)
        if self._chains is not None:
            self._chains.update(feats.points, match.prev_idx, match.cur_idx)
        # The pairs' displacements, for the parts and background rules (the rules keep the
        # pairs, and change only which of them are the global motion's).
        pairs = (
            (feats.points[match.cur_idx] - prev.points[match.prev_idx]).astype(np.float64)
            if (self._chains is not None or m.background) and match.valid and prev is not None
            else None
        )
        parts = False
        if self._chains is not None and pairs is not None and prev is not None:
            match, parts = self._scene_behind_parts(prev, feats, match, pairs, roi, th)
        if m.background and pairs is not None and prev is not None and not parts:
            match = self._still_background(feats, match, pairs, roi, th)
        else:
            # The still pairs the parts rule found are the truck's own parts, no background
            # of the world: the background rule must not give their stillness back, and its
            # window starts again.
            self._background_points = None
            if parts:
                self._background.clear()
        if match.valid and prev is not None:
            pi = match.prev_idx[match.inlier]
            ci = match.cur_idx[match.inlier]
            self._tracks.update(prev.points, feats.points, pi, ci, match.model)
            motion = global_motion(
                prev.points[pi].astype(np.float64),
                feats.points[ci].astype(np.float64),
                th.stuck,
            )
            self._motions.append(motion)
            if not self._positions:
                self._positions.append((0.0, 0.0))
            x, y = self._positions[-1]
            self._positions.append((x + motion[0], y + motion[1]))
        else:
            self._tracks.miss_all()
            self._motions.clear()
            self._positions.clear()
        self._prev = feats
        t5 = time.perf_counter_ns()

        # The full trajectories as one n x window x 2 array, built once for every rule below.
        paths = self._tracks.full_paths()
        disp = paths[:, -1, :] - paths[:, 0, :]  # what displacements() gives, without a 2nd build
        # The image's own path over the window: where it went twice as far as a stuck
        # feature's jitter (2 x stuck_px), a trajectory that stayed within that jitter of
        # its start did not move with the scene.
        image_moves = th.stuck > 0.0 and excursion(list(self._motions)) > 4.0 * th.stuck
        if d.stuck_tracks and image_moves and len(disp):
            moved = ~never_moved(paths, 2.0 * th.stuck)
            disp = disp[moved]
            paths = paths[moved]
        stats = displacement_stats(disp, method=d.statistics, combine=d.sigma_combine)
        motions = list(self._motions)
        shake = shake_rms(motions)
        t6 = time.perf_counter_ns()

        # The envelope means something once it has its whole history: a shake that has
        # only begun has not yet drawn its full swing. Before that (a recording's first
        # frames, after a lost frame) the rule runs on the window's own positions when
        # its motions all go one way, as a truck's do pulling away and a shake's never.
        positions = list(self._positions)
        swings = reverses(motions)
        ready = d.onset_history > 0 and (
            len(positions) > d.onset_history or (len(positions) >= cfg.tracks.window and not swings)
        )
        onset = Onset(*onset_excess(positions[-d.onset_history - 1 :])) if ready else Onset()
        # The return rule, like the onset rule's envelope, needs its whole history.
        full = th.return_margin is not None and len(positions) > d.return_history
        gap = (
            return_gap(positions[-d.return_history - 1 :], motions, d.return_recent)
            if full
            else 0.0
        )
        returned = full and came_back(
            th, stats.mean_displacement, gap, swings, path_extent(motions)
        )
        fired = onset_fires(onset, th.onset, th.onset_excess, th.onset_envelope_share)
        holds = self._hold_launch(fired, onset, positions, th)
        window_motion = float(np.hypot(*np.sum(motions, axis=0))) if motions else 0.0
        steady = (
            len(motions) == cfg.tracks.window - 1
            and steady_motion(motions, th.per_interval) > th.mean
        )
        decision = decide(
            Evidence(
                mean=stats.mean_displacement,
                sigma=stats.sigma,
                shake=shake,
                onset=onset,
                returned=returned,
                launch_holds=holds,
                steady=steady,
                parallax=d.parallax_px > 0.0
                and parallax_spread(paths) > d.parallax_px * width / (d.reference_width or width),
                problem=self._unknown_reason(crop, work, blank, len(feats), stats.n),
                health=health.reason,
                noise_limited=d.noise_spread
                and 2 * sum(self._noise_limited) > cfg.tracks.window - 1,
            ),
            th,
        )
        state, reason = decision.state, decision.reason
        t7 = time.perf_counter_ns()

        result = DetectorResult(
            frame=self._frame,
            log_time=log_time,
            state=state,
            valid=state is not MotionState.UNKNOWN,
            reason=reason,
            mean_displacement_px=stats.mean_displacement,
            sigma_x_px=stats.sigma_x,
            sigma_y_px=stats.sigma_y,
            sigma_px=stats.sigma,
            keypoints=len(feats),
            matches=match.matches,
            inliers=match.inliers,
            tracks=len(self._tracks),
            full_tracks=stats.n,
            roi_px=roi,
            roi_profile=profile,
            roi_switched=switched,
            clahe_clip=clip,
            contrast_threshold=contrast,
            edge_threshold=edge,
            shake_px=shake,
            last_motion_px=float(np.hypot(*motions[-1])) if motions else 0.0,
            onset_excess_px=onset.excess,
            onset_envelope_px=onset.envelope,
            window_motion_px=window_motion,
            return_gap_px=gap,
            returned=returned and state is not MotionState.UNKNOWN,
            onset_held=decision.held and state is not MotionState.UNKNOWN,
            thresholds=th,
            latency=Latency(
                enhance=_ms(t1, t2),
                roi=_ms(t0, t1),
                features=_ms(t2, t3),
                matching=_ms(t3, t4),
                tracks=_ms(t4, t5),
                statistics=_ms(t5, t6),
                decision=_ms(t6, t7),
                total=_ms(t0, t7),
            ),
            overlay=self._overlay(feats, match) if self.overlay else None,
        )
        self._frame += 1
        self._since_reset += 1
        return result

    def unreadable(self, log_time: int) -> DetectorResult:
        """The result of a frame at ``log_time`` whose image could not be read at all.

        A frame that arrived but does not decode (a torn JPEG, a bad buffer) is a camera
        fault like a black one: ``unknown`` (``BAD_FRAME``), kept out of the window, so that
        the gate passes at once rather than keep the last answer until it goes stale. The
        next good frame continues the window, or restarts it after a gap (health.py).
        """
        t0 = time.perf_counter_ns()
        roi = self._roi if self._roi is not None else Roi(0, 0, 0, 0)
        profile = self._profile if self._profile is not None else self.config.roi.default_profile
        return self._no_evidence(UnknownReason.BAD_FRAME, log_time, roi, profile, False, t0)

    def _track_flow(
        self,
        work: npt.NDArray[np.uint8],
        enhanced: npt.NDArray[np.uint8],
        clip: float,
        blank: bool,
        roi: Roi,
        scale: float,
        keep: U8Array | None = None,
    ) -> tuple[Features, MatchResult, int]:
        """The features and matching stages by Lucas-Kanade.

        ``enhanced`` is the CLAHE image when the points are tracked on it (else the work
        image, and CLAHE runs only when new corners are looked for). This frame's points,
        the pairs from the last frame's verified by RANSAC, and when the features stage
        ended.
        """
        flow = self._flow
        assert flow is not None
        if blank:
            flow.reset()
            return Features.empty(), MatchResult.none(), time.perf_counter_ns()
        track_on = self.config.flow.track_on
        tracked = (
            enhanced
            if track_on == "enhanced"
            else normalise(work, target_std=self.config.enhance.target_std)
            if track_on == "normalised"
            else work
        )
        grid = self.config.enhance.clahe_grid

        def corners_in() -> npt.NDArray[np.uint8]:
            return enhanced if track_on == "enhanced" else apply_clahe(work, clip=clip, grid=grid)

        found, prev_idx, cur_idx = flow.step(tracked, (roi, work.shape), corners_in, keep)
        self._noise_limited.append(flow.noise_limited)
        points = to_frame(found, offset=(roi.x0, roi.y0), scale=scale)
        feats = Features(points, np.zeros((points.shape[0], 0), np.float32))
        t3 = time.perf_counter_ns()
        prev = self._prev
        if prev is None or not len(prev) or not prev_idx.shape[0]:
            return feats, MatchResult.none(), t3
        match = verify_matches(
            prev.points,
            points,
            prev_idx,
            cur_idx,
            **self._ransac(),
        )
        return feats, match, t3

    def _still_background(
        self, feats: Features, match: MatchResult, disp: F64Array, roi: Roi, th: Thresholds
    ) -> MatchResult:
        """``match``, or its pairs verified against a still background that RANSAC missed.

        See ``detector/background.py``: the background replaces the dominant motion only
        after a whole window of it, spread over the ROI and gone nowhere. With
        ``background_keep`` the window counts the frames in which the still background was
        the dominant motion itself, and a background among the rejected pairs continues it
        only while it keeps the points it had.
        """
        keep = self.config.matching.background_keep
        was = self._background_points
        self._background_points = None
        pi, ci = match.prev_idx, match.cur_idx
        n = int(pi.shape[0])
        inl = match.inlier
        radius = self.config.matching.ransac_threshold_px
        need = max(th.min_tracks, MIN_SHARE * n)
        cand = np.zeros(n, bool)
        outliers = np.flatnonzero(~inl)
        if outliers.shape[0] >= need and inl.any():
            cand[outliers[translation_cluster(disp[outliers], radius)]] = True
        found = int(cand.sum()) >= need
        if found:
            t1 = np.median(disp[inl], axis=0)
            t2 = np.median(disp[cand], axis=0)
            found = (
                float(np.hypot(*(t1 - t2))) > 2.0 * radius
                and occupied_cells(feats.points[ci[cand]], roi) >= MIN_CELLS
                and occupied_cells(feats.points[ci[inl]], roi) <= MAX_MOVER_CELLS
            )
        if not found:
            own = np.median(disp[inl], axis=0) if keep > 0.0 and inl.any() else None
            if (
                own is not None
                and float(np.hypot(*own)) <= 2.0 * th.per_interval
                and occupied_cells(feats.points[ci[inl]], roi) >= MIN_CELLS
            ):
                # The dominant motion is a background: all over the ROI, hardly moving.
                self._background.append((float(own[0]), float(own[1])))
                self._background_points = _flags(len(feats), ci[inl])
            else:
                self._background.clear()
            return match
        if keep > 0.0 and not kept_background(was, pi, cand, keep, th.min_tracks):
            # A background that did not keep its points is no continuation of the last
            # (a launch takes them along with the road): its window starts again here.
            self._background.clear()
        self._background.append((float(t2[0]), float(t2[1])))
        if keep > 0.0:
            self._background_points = _flags(len(feats), ci[cand])
        went = np.sum(self._background, axis=0)
        full = len(self._background) == self._background.maxlen
        if not full or float(np.hypot(*went)) > th.mean:
            return match
        model = np.array([[1.0, 0.0, t2[0]], [0.0, 1.0, t2[1]], [0.0, 0.0, 1.0]], np.float64)
        return MatchResult(pi, ci, cand, model, True)

    def _scene_behind_parts(
        self,
        prev: Features,
        feats: Features,
        match: MatchResult,
        disp: F64Array,
        roi: Roi,
        th: Thresholds,
    ) -> tuple[MatchResult, bool]:
        """``match``, or the scene's motion among the pairs it rejected (detector/parts.py).

        ``disp``: the displacements of ``match``'s pairs. The flag says whether the rule
        found RANSAC's still motion to be the truck's parts and fitted the scene's instead.
        """
        assert self._chains is not None
        pi, ci = match.prev_idx, match.cur_idx
        m = self.config.matching
        since, age = self._chains.since_first()
        view = scene_behind_parts(
            disp,
            match.inlier,
            feats.points,
            self._chains.displacement(),
            roi,
            still_px=th.stuck,
            jitter_px=2.0 * th.stuck,
            min_points=max(th.min_tracks, m.min_matches),
            since=since,
            age=age,
        )
        if view is None:
            return match, False
        rest = np.flatnonzero(~match.inlier)
        scene = verify_matches(
            prev.points,
            feats.points,
            pi[rest],
            ci[rest],
            **self._ransac(),
        )
        if not scene.valid:
            return match, False
        fitted_pairs = rest[scene.inlier]
        fitted_points = _flags(feats.points.shape[0], ci[fitted_pairs])
        if not scene_spans(view, feats.points, fitted_points, roi):
            # One motion that follows only a part of the view is a car crossing a still
            # scene (two or three fill a band together), no scene moving past the truck.
            return match, False
        fitted = MatchResult(pi, ci, _flags(pi.shape[0], fitted_pairs), scene.model, True)
        return fitted, True

    def _ransac(self) -> dict[str, Any]:
        """The RANSAC settings every fit of the global motion uses (``[matching]``)."""
        m = self.config.matching
        return {
            "model": m.model,
            "threshold_px": m.ransac_threshold_px,
            "max_iters": m.ransac_max_iters,
            "confidence": m.ransac_confidence,
            "seed": m.seed,
            "min_matches": m.min_matches,
        }

    def _mask(self, profile: str, width: int, height: int) -> U8Array | None:
        """The profile's mask over its ROI crop (255 scene, 0 masked), or None: no mask."""
        key = (profile, width, height)
        if key not in self._masks:
            if len(self._masks) > 16:  # a camera that keeps changing size: do not grow
                self._masks.clear()
            self._masks[key] = mask_pixels(self.config.roi.profiles[profile], width, height)
        return self._masks[key]

    def _hold_launch(
        self,
        fired: bool,
        onset: Onset,
        positions: list[tuple[float, float]],
        th: Thresholds,
    ) -> bool:
        """Whether a launch the onset rule saw in an earlier frame still holds in this one.

        When the rule fires, remember the way the image left (its latest motion), the
        envelope's edge along it (where the newest position lies, less the rule's excess)
        and the bar it cleared. For up to ``onset_hold`` frames after, the truck is still
        moving while the image stays more than that bar past the edge; a swing back inside
        (a shake) or a lost frame ends it.
        """
        hold = self.config.decision.onset_hold
        if hold <= 0 or not positions:
            self._launch = None
            return False
        x, y = positions[-1]
        if fired:
            last, excess, envelope = onset.last, onset.excess, onset.envelope
            px, py = positions[-2]
            u = ((x - px) / last, (y - py) / last)
            edge = x * u[0] + y * u[1] - excess
            self._launch = _Launch(u, edge, th.onset_bar(envelope), hold)
            return False
        launch = self._launch
        if launch is None:
            return False
        along = x * launch.direction[0] + y * launch.direction[1]
        if launch.left <= 0 or along - launch.edge <= launch.bar:
            self._launch = None
            return False
        self._launch = replace(launch, left=launch.left - 1)
        return True

    def _no_evidence(
        self,
        reason: UnknownReason,
        log_time: int,
        roi: Roi,
        profile: str,
        switched: bool,
        t0: int,
    ) -> DetectorResult:
        """The result of a frame the health check kept out of the window: unknown, no stats."""
        total = _ms(t0, time.perf_counter_ns())
        clip = self.config.enhance.clahe_clip
        contrast, edge = self._adapter.thresholds
        result = DetectorResult(
            frame=self._frame,
            log_time=log_time,
            state=MotionState.UNKNOWN,
            valid=False,
            reason=reason,
            mean_displacement_px=0.0,
            sigma_x_px=0.0,
            sigma_y_px=0.0,
            sigma_px=0.0,
            keypoints=0,
            matches=0,
            inliers=0,
            tracks=len(self._tracks),
            full_tracks=0,
            roi_px=roi,
            roi_profile=profile,
            roi_switched=switched,
            clahe_clip=clip,
            contrast_threshold=contrast,
            edge_threshold=edge,
            latency=Latency(roi=total, total=total),
            overlay=self._overlay(Features.empty(), MatchResult.none()) if self.overlay else None,
        )
        self._frame += 1
        return result

    def _unknown_reason(
        self,
        crop: npt.NDArray[np.uint8],
        work: npt.NDArray[np.uint8],
        blank: bool,
        keypoints: int,
        full: int,
    ) -> UnknownReason:
        d = self.config.decision
        window = self.config.tracks.window
        if d.light_jump > 0.0:
            brightness = _mean_level(crop)
            last = self._last_brightness
            self._last_brightness = brightness
            # The cells on the work image (the crop shrunk): the same means, a tenth the cost.
            cells = cell_levels(work) if d.light_cells > 0.0 else None
            before, self._last_cells = self._last_cells, cells
            jump = brightness - last if last is not None else 0.0
            spread = cells is None or light_changed(
                before, cells, jump, d.light_jump, d.light_cells
            )
            if last is not None and abs(jump) > d.light_jump and spread:
                self._light_hold = window
            elif self._light_hold > 0:
                self._light_hold -= 1
        if blank:  # the health check keeps blank frames out; this stays as a second guard
            return UnknownReason.BAD_FRAME
        if keypoints < d.min_keypoints:
            return UnknownReason.LOW_TEXTURE
        if self._light_hold > 0:
            return UnknownReason.LIGHT_CHANGE
        if self._since_reset < window - 1:
            return UnknownReason.WARMUP
        if full < d.min_tracks:
            return UnknownReason.FEW_TRACKS
        return UnknownReason.NONE

    def _overlay(self, feats: Features, match: MatchResult) -> Overlay:
        ids, lengths, pos = self._tracks.seen()
        # One array sliced into views: an array per trajectory cost 1 ms a frame. Most
        # trajectories fill the window, and iterating the array gives their rows at C
        # speed; only the shorter ones are sliced one by one.
        flat = pos.astype(np.float32)
        w = pos.shape[1]
        views = list(flat)
        for k in np.flatnonzero(lengths < w).tolist():
            views[k] = flat[k, w - int(lengths[k]) :]
        return Overlay(
            keypoints=feats.points.copy(),
            matched=feats.points[match.cur_idx].copy()
            if match.matches
            else np.zeros((0, 2), np.float32),
            inlier=match.inlier.copy(),
            track_ids=tuple(ids.tolist()),
            track_points=tuple(views),
            track_block=TrackBlock(lengths, flat),
        )
