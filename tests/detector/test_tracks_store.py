"""The array track store against the per-object store it replaced, on seeded match streams."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import cv2
import numpy as np
import pytest

from zsd_replay.detector.tracks import TrackManager


@dataclass(slots=True)
class _Ref:
    id: int
    points: deque[tuple[float, float]]
    missed: int = 0
    end_index: int = -1


class _ReferenceTracks:
    """The trajectory store as it was before the arrays: a deque of points per track."""

    def __init__(self, window: int, max_missed: int, gate_px: float, predict: bool) -> None:
        self.window, self.max_missed, self.gate_px, self.predict = (
            window,
            max_missed,
            gate_px,
            predict,
        )
        self.tracks: list[_Ref] = []
        self.next_id = 0
        self.last_model: np.ndarray | None = None

    def age(self, kept: list[_Ref]) -> None:
        linked = {id(t) for t in kept}
        survivors = list(kept)
        for t in self.tracks:
            if id(t) in linked:
                continue
            t.missed += 1
            t.end_index = -1
            if t.missed < self.max_missed:
                survivors.append(t)
        survivors.sort(key=lambda t: t.id)
        self.tracks = survivors

    def extend(self, t: _Ref, cur: np.ndarray, j: int) -> _Ref:
        t.points.append((float(cur[j][0]), float(cur[j][1])))
        t.missed = 0
        t.end_index = j
        return t

    def update(self, prev, cur, prev_idx, cur_idx, model) -> None:
        by_end = {t.end_index: t for t in self.tracks if t.end_index >= 0}
        extended: list[_Ref] = []
        taken: set[int] = set()
        pending: list[int] = []
        for i, (end, j) in enumerate(zip(prev_idx.tolist(), cur_idx.tolist(), strict=True)):
            t = by_end.get(end)
            if t is None:
                pending.append(i)
            else:
                extended.append(self.extend(t, cur, j))
                taken.add(id(t))
        free = [t for t in self.tracks if id(t) not in taken]
        if pending and free:
            ends = np.array([t.points[-1] for t in free], np.float64)
            if self.predict and self.last_model is not None:
                missed = np.array([t.missed > 0 for t in free])
                if missed.any():
                    moved = cv2.perspectiveTransform(
                        ends[missed].reshape(-1, 1, 2), self.last_model
                    )
                    ends[missed] = moved.reshape(-1, 2)
            starts = prev[prev_idx[np.array(pending)]].astype(np.float64)
            dist = np.linalg.norm(starts[:, None, :] - ends[None, :, :], axis=2)
            left: list[int] = []
            used = np.zeros(len(free), bool)
            for row, i in enumerate(pending):
                d = np.where(used, np.inf, dist[row])
                best = int(np.argmin(d))
                if d[best] < self.gate_px:
                    used[best] = True
                    extended.append(self.extend(free[best], cur, int(cur_idx[i])))
                else:
                    left.append(i)
            pending = left
        for i in pending:
            p = prev[int(prev_idx[i])]
            t = _Ref(self.next_id, deque([(float(p[0]), float(p[1]))], maxlen=self.window))
            self.next_id += 1
            extended.append(self.extend(t, cur, int(cur_idx[i])))
        self.age(extended)
        self.last_model = model


def _same(store: TrackManager, ref: _ReferenceTracks) -> None:
    got = store.tracks
    assert [t.id for t in got] == [t.id for t in ref.tracks]
    assert [t.missed for t in got] == [t.missed for t in ref.tracks]
    assert [t.end_index for t in got] == [t.end_index for t in ref.tracks]
    assert [t.points for t in got] == [tuple(t.points) for t in ref.tracks]
    full = [t for t in ref.tracks if t.missed == 0 and len(t.points) == ref.window]
    paths = store.full_paths()
    assert paths.dtype == np.float64 and paths.shape == (len(full), ref.window, 2)
    assert paths.tolist() == [[list(p) for p in t.points] for t in full]
    ids, lengths, pos = store.seen()
    seen = [t for t in ref.tracks if t.missed == 0]
    assert ids.tolist() == [t.id for t in seen]
    assert lengths.tolist() == [len(t.points) for t in seen]
    w = ref.window
    assert [pos[k, w - n :].tolist() for k, n in enumerate(lengths.tolist())] == [
        [list(p) for p in t.points] for t in seen
    ]


@pytest.mark.parametrize(
    ("seed", "window", "max_missed", "predict"),
    [(0, 5, 2, False), (1, 5, 2, True), (2, 3, 3, True), (3, 1, 2, False), (4, 5, 1, False)],
)
def test_the_array_store_keeps_the_same_trajectories_as_the_object_store(
    seed: int, window: int, max_missed: int, predict: bool
) -> None:
    rng = np.random.default_rng(seed)
    store = TrackManager(window=window, max_missed=max_missed, gate_px=1.0, predict_missed=predict)
    ref = _ReferenceTracks(window, max_missed, 1.0, predict)
    # Positions on a small area so that pending matches often start within the gate of a
    # trajectory's end (the association by distance), and often do not.
    prev = rng.uniform(0, 12, (30, 2)).astype(np.float32)
    for _ in range(120):
        if rng.random() < 0.1:
            store.miss_all()
            ref.age([])
            _same(store, ref)
            continue
        cur = rng.uniform(0, 12, (int(rng.integers(0, 40)), 2)).astype(np.float32)
        m = int(rng.integers(0, min(len(prev), len(cur)) + 1))
        prev_idx = np.sort(rng.choice(len(prev), m, replace=False)).astype(np.int32)
        cur_idx = rng.choice(len(cur), m, replace=False).astype(np.int32)
        shift = rng.uniform(-1, 1, 2)
        model = np.array([[1, 0, shift[0]], [0, 1, shift[1]], [0, 0, 1]], np.float64)
        store.update(prev, cur, prev_idx, cur_idx, model)
        ref.update(prev, cur, prev_idx, cur_idx, model)
        _same(store, ref)
        prev = cur
        if rng.random() < 0.03:
            store.reset()
            ref.tracks, ref.last_model = [], None
