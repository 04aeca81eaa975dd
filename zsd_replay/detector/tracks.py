"""Trajectory management: creation, update, elimination and reset (paper section 3.3)."""

from __future__ import annotations

import itertools
from collections import deque
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

__all__ = ["Track", "TrackManager"]

F32Array = npt.NDArray[np.float32]
F64Array = npt.NDArray[np.float64]
I32Array = npt.NDArray[np.int32]


@dataclass(slots=True)
class Track:
    """One feature's positions over the last frames, oldest first, with a unique id."""

    id: int
    points: deque[tuple[float, float]]
    missed: int = 0
    end_index: int = -1  # index of its end point among the previous frame's features

    @property
    def end(self) -> tuple[float, float]:
        """The newest position."""
        return self.points[-1]


class TrackManager:
    """Keeps each verified feature's trajectory over a sliding window (kWindowSize = 5).

    Association follows the paper's update rule, read as a gate on association: a match
    extends a trajectory when the match's point in the previous frame lies within
    ``gate_px`` of the trajectory's end point. A trajectory whose end point is that very
    feature is linked at distance 0; one that missed a frame is looked for within the gate
    (at its end point carried forward by the last global motion when ``predict_missed``).
    A trajectory not extended in ``max_missed`` consecutive frames is discarded, and every
    match that extends none starts a new trajectory with a fresh id.
    """

    def __init__(
        self,
        *,
        window: int = 5,  # paper 3.3: kWindowSize = 5
        max_missed: int = 2,  # paper 3.3: discarded after 2 unmatched frames
        gate_px: float = 1.0,  # paper 3.3: < 1 px
        predict_missed: bool = False,
    ) -> None:
        self.window = window
        self.max_missed = max_missed
        self.gate_px = gate_px
        self.predict_missed = predict_missed
        self._tracks: list[Track] = []
        self._next_id = 0
        self._last_model: F64Array | None = None

    @property
    def tracks(self) -> list[Track]:
        """The live trajectories."""
        return self._tracks

    def reset(self) -> None:
        """Forget every trajectory (the paper's reset stage); ids keep counting."""
        self._tracks = []
        self._last_model = None

    def miss_all(self) -> None:
        """A frame without usable matches: every trajectory misses it."""
        self._age([])

    def _age(self, kept: list[Track]) -> None:
        linked = {id(t) for t in kept}
        survivors = list(kept)
        for track in self._tracks:
            if id(track) in linked:
                continue
            track.missed += 1
            track.end_index = -1
            if track.missed < self.max_missed:
                survivors.append(track)
        survivors.sort(key=lambda t: t.id)
        self._tracks = survivors

    def update(
        self,
        prev_points: F32Array,
        cur_points: F32Array,
        prev_idx: I32Array,
        cur_idx: I32Array,
        model: F64Array | None = None,
    ) -> None:
        """Take the verified matches ``prev_idx[i] -> cur_idx[i]`` between two frames."""
        by_end = {t.end_index: t for t in self._tracks if t.end_index >= 0}
        extended: list[Track] = []
        taken: set[int] = set()
        pending: list[int] = []
        # Python lists, not numpy scalars, in this loop over every match (400 a frame):
        # ``tolist`` gives the same floats as ``float()`` of each element, at a third the cost.
        here = cur_points.tolist()
        for i, (end, j) in enumerate(zip(prev_idx.tolist(), cur_idx.tolist(), strict=True)):
            track = by_end.get(end)
            if track is None:
                pending.append(i)
            else:
                x, y = here[j]
                track.points.append((x, y))
                track.missed = 0
                track.end_index = j
                extended.append(track)
                taken.add(id(track))
        if pending:
            pending = self._link_near(
                pending, prev_points, cur_points, prev_idx, cur_idx, taken, extended
            )
        for i in pending:
            p = prev_points[int(prev_idx[i])]
            track = Track(
                id=self._next_id,
                points=deque([(float(p[0]), float(p[1]))], maxlen=self.window),
            )
            self._next_id += 1
            extended.append(self._extend(track, cur_points, int(cur_idx[i])))
        self._age(extended)
        self._last_model = model

    def _extend(self, track: Track, cur_points: F32Array, j: int) -> Track:
        q = cur_points[j]
        track.points.append((float(q[0]), float(q[1])))
        track.missed = 0
        track.end_index = j
        return track

    def _link_near(
        self,
        pending: list[int],
        prev_points: F32Array,
        cur_points: F32Array,
        prev_idx: I32Array,
        cur_idx: I32Array,
        taken: set[int],
        extended: list[Track],
    ) -> list[int]:
        """Link matches to trajectories within the gate; returns the matches left over."""
        free = [t for t in self._tracks if id(t) not in taken]
        if not free:
            return pending
        ends = np.array([t.end for t in free], np.float64)
        if self.predict_missed and self._last_model is not None:
            missed = np.array([t.missed > 0 for t in free])
            if missed.any():
                moved = cv2.perspectiveTransform(ends[missed].reshape(-1, 1, 2), self._last_model)
                ends[missed] = moved.reshape(-1, 2)
        starts = prev_points[prev_idx[np.array(pending)]].astype(np.float64)
        dist = np.linalg.norm(starts[:, None, :] - ends[None, :, :], axis=2)
        left: list[int] = []
        used = np.zeros(len(free), bool)
        for row, i in enumerate(pending):
            d = np.where(used, np.inf, dist[row])
            best = int(np.argmin(d))
            if d[best] < self.gate_px:
                used[best] = True
                extended.append(self._extend(free[best], cur_points, int(cur_idx[i])))
            else:
                left.append(i)
        return left

    def full_window(self) -> list[Track]:
        """Trajectories extended this frame that span the whole window."""
        return [t for t in self._tracks if t.missed == 0 and len(t.points) == self.window]

    def full_paths(self) -> F64Array:
        """The full-window trajectories' positions, oldest first: an n x window x 2 array."""
        full = self.full_window()
        flat = np.fromiter(
            itertools.chain.from_iterable(itertools.chain.from_iterable(t.points for t in full)),
            np.float64,
            count=2 * self.window * len(full),
        )
        return flat.reshape(len(full), self.window, 2)

    def displacements(self) -> F64Array:
        """End minus start of each full-window trajectory, an n x 2 array in pixels."""
        paths = self.full_paths()
        return paths[:, -1, :] - paths[:, 0, :]
