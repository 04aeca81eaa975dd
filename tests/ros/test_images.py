"""ROS images to a recording's frames: JPEG/PNG kept by their bytes, raw pixels to BGR."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from zsd_replay.errors import SourceError
from zsd_replay.sources.ros.images import RAW_ENCODINGS, compressed_format, raw_to_bgr

BGR = np.array(
    [[[10, 20, 30], [40, 50, 60], [70, 80, 90]], [[1, 2, 3], [4, 5, 6], [7, 8, 9]]], np.uint8
)


def test_compressed_images_are_told_by_their_bytes_not_their_format() -> None:
    jpeg = cv2.imencode(".jpg", BGR)[1].tobytes()
    png = cv2.imencode(".png", BGR)[1].tobytes()
    assert compressed_format(jpeg, "bgr8; jpeg compressed bgr8") == "jpeg"
    assert compressed_format(png, "jpeg") == "png"
    with pytest.raises(SourceError, match=r"/cam: .*format 'qoi' is neither JPEG nor PNG"):
        compressed_format(b"qoif....", "qoi", topic="/cam")


@pytest.mark.parametrize(
    ("encoding", "pixels"),
    [
        ("bgr8", BGR),
        ("8UC3", BGR),
        ("rgb8", BGR[:, :, ::-1]),
        ("bgra8", np.dstack([BGR, np.full(BGR.shape[:2], 255, np.uint8)])),
        ("rgba8", np.dstack([BGR[:, :, ::-1], np.full(BGR.shape[:2], 255, np.uint8)])),
    ],
)
def test_colour_encodings_give_the_same_bgr(encoding: str, pixels: np.ndarray) -> None:
    pixels = np.ascontiguousarray(pixels)
    height, width = pixels.shape[:2]
    got = raw_to_bgr(
        pixels.tobytes(), encoding=encoding, width=width, height=height, step=pixels.strides[0]
    )
    assert np.array_equal(got, BGR)


def test_rows_padded_past_their_pixels_are_cropped() -> None:
    gray = np.arange(12, dtype=np.uint8).reshape(3, 4)
    padded = np.zeros((3, 8), np.uint8)
    padded[:, :4] = gray
    got = raw_to_bgr(padded.tobytes()[:-4], encoding="mono8", width=4, height=3, step=8)
    assert np.array_equal(got[:, :, 0], gray) and np.array_equal(got[:, :, 2], gray)


@pytest.mark.parametrize("bigendian", [False, True])
def test_mono16_keeps_its_top_byte(bigendian: bool) -> None:
    words = np.array([[0x1234, 0xFF00], [0x0080, 0x8001]], ">u2" if bigendian else "<u2")
    got = raw_to_bgr(
        words.tobytes(), encoding="mono16", width=2, height=2, step=4, is_bigendian=bigendian
    )
    assert got[:, :, 1].tolist() == [[0x12, 0xFF], [0x00, 0x80]]


def _mosaic(bgr: np.ndarray, pattern: str) -> np.ndarray:
    """The Bayer sensor's view of ``bgr``: ``pattern`` names the 2x2 cell from the top left."""
    index = {"r": 2, "g": 1, "b": 0}
    out = np.zeros(bgr.shape[:2], np.uint8)
    for k, colour in enumerate(pattern):
        dy, dx = divmod(k, 2)
        out[dy::2, dx::2] = bgr[dy::2, dx::2, index[colour]]
    return out


@pytest.mark.parametrize("pattern", ["rggb", "bggr", "gbrg", "grbg"])
def test_bayer_encodings_demosaic_to_the_scene_colour(pattern: str) -> None:
    scene = np.zeros((16, 16, 3), np.uint8)
    scene[:] = (40, 120, 220)  # a distinct B, G, R: a wrong pattern swaps red and blue
    mosaic = _mosaic(scene, pattern)
    got = raw_to_bgr(mosaic.tobytes(), encoding=f"bayer_{pattern}8", width=16, height=16, step=16)
    assert np.abs(got[4:12, 4:12].astype(int) - scene[4:12, 4:12]).max() <= 2


def test_an_unknown_encoding_and_a_short_buffer_are_one_line_each() -> None:
    with pytest.raises(SourceError, match=r"/cam: image encoding 'yuv422' is not read"):
        raw_to_bgr(b"\0" * 8, encoding="yuv422", width=2, height=2, step=4, topic="/cam")
    with pytest.raises(SourceError, match=r"needs 12 bytes, has 11"):
        raw_to_bgr(b"\0" * 11, encoding="bgr8", width=2, height=2, step=6)
    assert "bayer_rggb8" in RAW_ENCODINGS and "mono8" in RAW_ENCODINGS
