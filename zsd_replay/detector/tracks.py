"""Trajectory management: creation, update, elimination and reset (paper section 3.3)."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

__all__ = ["Track", "TrackManager"]

F32Array = npt.NDArray[np.float32]
F64Array = npt.NDArray[np.float64]
I32Array = npt.NDArray[np.int32]
I64Array = npt.NDArray[np.int64]
IntpArray = npt.NDArray[np.intp]


@dataclass(frozen=True, slots=True)
class Track:
    """One feature's positions over the last frames, oldest first, with a unique id."""

    id: int
    points: tuple[tuple[float, float], ...]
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

    The trajectories are kept as arrays, one row per trajectory in id order (a replay
    carries some 400 of them a frame, and a Python object per trajectory and per point
    cost a millisecond a frame): the window's positions newest last, how many of them are
    filled, ids, missed frames and end indices.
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
        self._next_id = 0
        self.reset()

    def reset(self) -> None:
        """Forget every trajectory (the paper's reset stage); ids keep counting."""
        self._ids: I64Array = np.zeros(0, np.int64)
        self._missed: I64Array = np.zeros(0, np.int64)
        self._end: IntpArray = np.zeros(0, np.intp)
        self._len: IntpArray = np.zeros(0, np.intp)
        # Positions of each trajectory over the window, newest at [:, -1]; the last
        # ``_len`` of a row are filled, the rest are never read.
        self._pos: F64Array = np.zeros((0, self.window, 2), np.float64)
        self._last_model: F64Array | None = None

    def __len__(self) -> int:
        """How many trajectories are live."""
        return int(self._ids.shape[0])

    @property
    def tracks(self) -> list[Track]:
        """The live trajectories, in id order (a snapshot: built on each call)."""
        w = self.window
        return [
            Track(
                id=int(self._ids[k]),
                points=tuple((x, y) for x, y in self._pos[k, w - int(self._len[k]) :].tolist()),
                missed=int(self._missed[k]),
                end_index=int(self._end[k]),
            )
            for k in range(len(self))
        ]

    def miss_all(self) -> None:
        """A frame without usable matches: every trajectory misses it."""
        keep = self._missed + 1 < self.max_missed
        self._ids = self._ids[keep]
        self._missed = self._missed[keep] + 1
        self._end = np.full(int(keep.sum()), -1, np.intp)
        self._len = self._len[keep]
        self._pos = self._pos[keep]

    def update(
        self,
        prev_points: F32Array,
        cur_points: F32Array,
        prev_idx: I32Array,
        cur_idx: I32Array,
        model: F64Array | None = None,
    ) -> None:
        """Take the verified matches ``prev_idx[i] -> cur_idx[i]`` between two frames.

        The matches are one-to-one (no previous or current feature in two of them), as
        both the KNN matcher and the point tracker give them.
        """
        n = len(self)
        m = int(prev_idx.shape[0])
        # The trajectory each match's previous point ends, by a lookup from end index.
        slot = np.full(m, -1, np.intp)
        has_end = self._end >= 0
        if m and has_end.any():
            ends = self._end[has_end]
            lookup = np.full(max(int(ends.max()), int(prev_idx.max())) + 1, -1, np.intp)
            lookup[ends] = np.flatnonzero(has_end)
            slot = lookup[prev_idx]
        hit = slot >= 0
        ext_slot = slot[hit]
        ext_j = np.asarray(cur_idx, np.intp)[hit]
        pending = np.flatnonzero(~hit)
        if pending.size and n > ext_slot.size:
            link_slot, link_j, pending = self._link_near(
                pending, prev_points, prev_idx, cur_idx, ext_slot
            )
            ext_slot = np.concatenate([ext_slot, link_slot])
            ext_j = np.concatenate([ext_j, link_j])

        w = self.window
        extended = np.zeros(n, bool)
        extended[ext_slot] = True
        end = np.full(n, -1, np.intp)
        end[ext_slot] = ext_j
        pos = self._pos.copy()
        pos[ext_slot, :-1] = self._pos[ext_slot, 1:]
        pos[ext_slot, -1] = cur_points[ext_j]
        missed = np.where(extended, 0, self._missed + 1)
        length = np.where(extended, np.minimum(self._len + 1, w), self._len)
        keep = extended | (missed < self.max_missed)

        # Every match left starts a trajectory: its previous point, then its current one.
        k = int(pending.shape[0])
        new_pos = np.zeros((k, w, 2), np.float64)
        new_pos[:, -1] = cur_points[cur_idx[pending]]
        if w > 1:
            new_pos[:, -2] = prev_points[prev_idx[pending]]
        self._ids = np.concatenate(
            [self._ids[keep], np.arange(self._next_id, self._next_id + k, dtype=np.int64)]
        )
        self._next_id += k
        self._missed = np.concatenate([missed[keep], np.zeros(k, np.int64)])
        self._end = np.concatenate([end[keep], np.asarray(cur_idx, np.intp)[pending]])
        self._len = np.concatenate([length[keep], np.full(k, min(2, w), np.intp)])
        self._pos = np.concatenate([pos[keep], new_pos])
        self._last_model = model

    def _link_near(
        self,
        pending: IntpArray,
        prev_points: F32Array,
        prev_idx: I32Array,
        cur_idx: I32Array,
        taken: IntpArray,
    ) -> tuple[IntpArray, IntpArray, IntpArray]:
        """Link ``pending`` matches to free trajectories within the gate, in match order.

        Each match takes the nearest trajectory not yet taken; returns the trajectories
        linked, the current indices they take, and the matches left over.
        """
        free_mask = np.ones(len(self), bool)
        free_mask[taken] = False
        free = np.flatnonzero(free_mask)
        ends = self._pos[free, -1].copy()
        if self.predict_missed and self._last_model is not None:
            missed = self._missed[free] > 0
            if missed.any():
                moved = cv2.perspectiveTransform(ends[missed].reshape(-1, 1, 2), self._last_model)
                ends[missed] = moved.reshape(-1, 2)
        starts = prev_points[prev_idx[pending]].astype(np.float64)
        dist = np.linalg.norm(starts[:, None, :] - ends[None, :, :], axis=2)
        # A match with no trajectory within the gate is left whatever the others take
        # (taking only removes candidates), so only the near ones go through the loop.
        linked = np.zeros(pending.shape[0], bool)
        slots: list[int] = []
        used = np.zeros(free.shape[0], bool)
        for row in np.flatnonzero(dist.min(axis=1) < self.gate_px).tolist():
            d = np.where(used, np.inf, dist[row])
            best = int(np.argmin(d))
            if d[best] < self.gate_px:
                used[best] = True
                linked[row] = True
                slots.append(int(free[best]))
        link_j = np.asarray(cur_idx, np.intp)[pending[linked]]
        return np.array(slots, np.intp), link_j, pending[~linked]

    def _full(self) -> npt.NDArray[np.bool_]:
        return np.asarray((self._missed == 0) & (self._len == self.window), np.bool_)

    def full_window(self) -> list[Track]:
        """Trajectories extended this frame that span the whole window."""
        return [t for t, full in zip(self.tracks, self._full().tolist(), strict=True) if full]

    def full_paths(self) -> F64Array:
        """The full-window trajectories' positions, oldest first: an n x window x 2 array."""
        return self._pos[self._full()]

    def displacements(self) -> F64Array:
        """End minus start of each full-window trajectory, an n x 2 array in pixels."""
        paths = self.full_paths()
        return paths[:, -1, :] - paths[:, 0, :]

    def seen(self) -> tuple[I64Array, IntpArray, F64Array]:
        """The trajectories extended this frame: ids, lengths, and positions (n x window x 2).

        A row's positions are its last ``length`` entries, oldest first.
        """
        seen = self._missed == 0
        return self._ids[seen], self._len[seen], self._pos[seen]
