"""The image new corners are found in is made only on the frames that look for corners."""

from __future__ import annotations

import cv2
import numpy as np

from tests.framegen import clip
from zsd_replay.detector.flow import PointTracker


def _frames() -> list[np.ndarray]:
    return list(clip(lambda i: (0.4 * i, -0.2 * i), frames=12, seed=4))


def test_corners_image_is_made_only_when_corners_are_looked_for() -> None:
    frames = _frames()
    made: list[int] = []
    tracker = PointTracker(redetect_every=5, redetect_below=0)
    for i, frame in enumerate(frames):

        def corners_in(i: int = i, frame: np.ndarray = frame) -> np.ndarray:
            made.append(i)
            return frame

        tracker.step(frame, "key", corners_in)
    # The first frame, then every fifth: never the frames in between.
    assert made == [0, 5, 10]


def test_a_corners_function_gives_what_the_image_itself_gives() -> None:
    frames = _frames()
    clahe = cv2.createCLAHE(clipLimit=2.0, tileGridSize=(8, 8))
    eager = PointTracker(redetect_every=3, redetect_below=350)
    lazy = PointTracker(redetect_every=3, redetect_below=350)
    for frame in frames:
        enhanced = clahe.apply(frame)
        a = eager.step(frame, "key", enhanced)
        b = lazy.step(frame, "key", lambda frame=frame: clahe.apply(frame))
        for x, y in zip(a, b, strict=True):
            np.testing.assert_array_equal(x, y)
