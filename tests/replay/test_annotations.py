"""The overlays a replay writes: the numpy encoding is protobuf's, byte for byte."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from foxglove_schemas_protobuf.ImageAnnotations_pb2 import ImageAnnotations

from tests.factories import make_result
from zsd_replay.config import load_profile
from zsd_replay.detector.result import MotionState, Overlay, TrackBlock
from zsd_replay.recording import RecordingReader
from zsd_replay.replay.annotations import encode_result_annotations, result_annotations
from zsd_replay.replay.engine import ReplayOptions, replay_steps
from zsd_replay.replay.inputs import overlay_from_annotations

RECORDINGS = Path(__file__).parents[2] / "recordings"


def _overlay(rng: np.random.Generator, tracks: int, matched: int) -> Overlay:
    lengths = rng.integers(1, 6, tracks)
    points = rng.uniform(0.0, 704.0, (matched, 2)).astype(np.float32)
    return Overlay(
        keypoints=points,
        matched=points,
        inlier=rng.random(matched) < 0.8,
        track_ids=tuple(range(tracks)),
        track_points=tuple(
            rng.uniform(0.0, 704.0, (int(n), 2)).astype(np.float32) for n in lengths
        ),
    )


def _block_overlay(rng: np.random.Generator, tracks: int, matched: int, window: int) -> Overlay:
    """An overlay as the detector makes it: trajectories as views of one block."""
    lengths = rng.integers(1, window + 1, tracks).astype(np.intp)
    block = rng.uniform(0.0, 704.0, (tracks, window, 2)).astype(np.float32)
    # What lies before a row's first position is never drawn: zeros there change nothing.
    block[np.arange(window) < (window - lengths)[:, None]] = 0.0
    points = rng.uniform(0.0, 704.0, (matched, 2)).astype(np.float32)
    return Overlay(
        keypoints=points,
        matched=points,
        inlier=rng.random(matched) < 0.8,
        track_ids=tuple(range(tracks)),
        track_points=tuple(block[k, window - n :] for k, n in enumerate(lengths.tolist())),
        track_block=TrackBlock(lengths, block),
    )


@pytest.mark.parametrize(("seed", "window"), [(0, 5), (1, 5), (2, 5), (3, 3), (4, 1), (5, 2)])
def test_encoding_from_the_block_is_protobufs(seed: int, window: int) -> None:
    rng = np.random.default_rng(seed)
    tracks, matched = (0, 0) if seed == 0 else (int(rng.integers(1, 500)), 300)
    overlay = _block_overlay(rng, tracks, matched, window)
    result = make_result(MotionState.MOVING, overlay=overlay)
    want = result_annotations(result, timestamp=seed).SerializeToString()
    assert encode_result_annotations(result, timestamp=seed) == want


def test_a_block_of_one_length_is_protobufs() -> None:
    rng = np.random.default_rng(11)
    overlay = _block_overlay(rng, 50, 10, 5)
    assert overlay.track_block is not None
    overlay.track_block.lengths[:] = 5
    full = Overlay(
        keypoints=overlay.keypoints,
        matched=overlay.matched,
        inlier=overlay.inlier,
        track_points=tuple(overlay.track_block.positions),
        track_block=overlay.track_block,
    )
    result = make_result(MotionState.STATIC, overlay=full)
    want = result_annotations(result, timestamp=3).SerializeToString()
    assert encode_result_annotations(result, timestamp=3) == want


def test_a_zero_in_the_block_is_left_out_as_protobuf_leaves_it() -> None:
    rng = np.random.default_rng(8)
    overlay = _block_overlay(rng, 40, 30, 5)
    assert overlay.track_block is not None
    k = int(np.flatnonzero(overlay.track_block.lengths >= 2)[0])
    overlay.track_block.positions[k, -1, 1] = 0.0
    result = make_result(MotionState.VIBRATION, overlay=overlay)
    want = result_annotations(result, timestamp=0).SerializeToString()
    assert encode_result_annotations(result, timestamp=0) == want


@pytest.mark.parametrize("seed", range(6))
def test_encoding_is_protobufs_for_random_overlays(seed: int) -> None:
    rng = np.random.default_rng(seed)
    tracks, matched = (
        (0, 0) if seed == 0 else (int(rng.integers(0, 500)), int(rng.integers(0, 500)))
    )
    overlay = _overlay(rng, tracks, matched)
    result = make_result(MotionState.MOVING, 40_000_000 * seed, overlay=overlay)
    stamp = 1_700_000_000_123_456_789 + seed
    want = result_annotations(result, timestamp=stamp).SerializeToString()
    assert encode_result_annotations(result, timestamp=stamp) == want


def test_encoding_without_overlay_is_the_roi_box() -> None:
    result = make_result(MotionState.STATIC, overlay=None)
    want = result_annotations(result, timestamp=5).SerializeToString()
    assert encode_result_annotations(result, timestamp=5) == want


@pytest.mark.parametrize("zero", [0.0, -0.0])
def test_a_coordinate_of_zero_is_left_out_as_protobuf_leaves_it(zero: float) -> None:
    # proto3 does not encode a double of 0.0, so a point on the frame's edge is shorter.
    rng = np.random.default_rng(7)
    overlay = _overlay(rng, 40, 30)
    overlay.track_points[3][:] = rng.uniform(1.0, 9.0, overlay.track_points[3].shape)
    overlay.track_points[3][0, 0] = zero
    overlay.matched[5, 1] = zero
    result = make_result(MotionState.VIBRATION, overlay=overlay)
    want = result_annotations(result, timestamp=0).SerializeToString()
    assert encode_result_annotations(result, timestamp=0) == want


def test_encoding_of_a_replay_reads_back_as_its_overlay() -> None:
    cfg = load_profile("default")
    with (RECORDINGS / "stop_and_go.mcap").open("rb") as src:
        steps = list(replay_steps(RecordingReader(src), cfg, ReplayOptions(overlay=True)))
    assert steps
    for step in steps:
        data = encode_result_annotations(step.result, timestamp=step.publish_time)
        assert (
            data == result_annotations(step.result, timestamp=step.publish_time).SerializeToString()
        )
        back = overlay_from_annotations(ImageAnnotations.FromString(data))
        overlay = step.result.overlay
        assert overlay is not None
        np.testing.assert_array_equal(back.matched, overlay.matched)
        np.testing.assert_array_equal(back.inlier, overlay.inlier)
        kept = [tr for tr in overlay.track_points if tr.shape[0] >= 2]
        assert len(back.track_points) == len(kept)
        for a, b in zip(back.track_points, kept, strict=True):
            np.testing.assert_array_equal(a, b)
