"""Overlay geometry of a detector result as ``foxglove.ImageAnnotations``."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.ImageAnnotations_pb2 import ImageAnnotations
from foxglove_schemas_protobuf.Point2_pb2 import Point2
from foxglove_schemas_protobuf.PointsAnnotation_pb2 import PointsAnnotation

from zsd_replay.detector.result import DetectorResult, TrackBlock

__all__ = [
    "INLIER_RGBA",
    "OUTLIER_RGBA",
    "ROI_RGBA",
    "TRACK_RGBA",
    "encode_result_annotations",
    "result_annotations",
]

ROI_RGBA = (1.0, 0.85, 0.0, 1.0)
INLIER_RGBA = (0.1, 0.9, 0.2, 1.0)
OUTLIER_RGBA = (0.95, 0.2, 0.2, 1.0)
KEYPOINT_RGBA = (0.6, 0.6, 0.6, 0.8)
TRACK_RGBA = (0.2, 0.6, 1.0, 1.0)


def _color(rgba: tuple[float, float, float, float]) -> Color:
    return Color(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])


def _roi_box(result: DetectorResult, timestamp: int) -> ImageAnnotations:
    """Annotations holding only the ROI's line loop."""
    ann = ImageAnnotations()
    roi = result.roi_px
    box = ann.points.add(type=PointsAnnotation.LINE_LOOP, thickness=2.0)
    box.timestamp.FromNanoseconds(timestamp)
    box.outline_color.CopyFrom(_color(ROI_RGBA))
    box.points.extend(
        [
            Point2(x=roi.x0, y=roi.y0),
            Point2(x=roi.x1, y=roi.y0),
            Point2(x=roi.x1, y=roi.y1),
            Point2(x=roi.x0, y=roi.y1),
        ]
    )
    return ann


def result_annotations(result: DetectorResult, *, timestamp: int) -> ImageAnnotations:
    """The ROI box, matched keypoints (green inlier, red outlier) and trajectories."""
    ann = _roi_box(result, timestamp)
    overlay = result.overlay
    if overlay is None:
        return ann
    if overlay.matched.shape[0]:
        pts = ann.points.add(type=PointsAnnotation.POINTS, thickness=4.0)
        pts.timestamp.FromNanoseconds(timestamp)
        inlier, outlier = _color(INLIER_RGBA), _color(OUTLIER_RGBA)
        for (x, y), ok in zip(overlay.matched.tolist(), overlay.inlier.tolist(), strict=True):
            pts.points.append(Point2(x=x, y=y))
            pts.outline_colors.append(inlier if ok else outlier)
    for track in overlay.track_points:
        if track.shape[0] < 2:
            continue
        line = ann.points.add(type=PointsAnnotation.LINE_STRIP, thickness=1.0)
        line.timestamp.FromNanoseconds(timestamp)
        line.outline_color.CopyFrom(_color(TRACK_RGBA))
        line.points.extend(Point2(x=x, y=y) for x, y in track.tolist())
    return ann


# --- The same message, encoded with numpy ------------------------------------------------------
#
# A replay writes one ImageAnnotations a frame with some 400 trajectories and 400 points;
# building it field by field costs 4-5 ms a frame in protobuf objects, about half of what
# the detector itself costs. Protobuf's encoding of a message is its fields in number
# order, and the encoding of two messages one after the other is their merge (repeated
# fields appended), so the bytes below are put together from pieces that protobuf itself
# encodes once (headers, colours, thickness) and the points, written by numpy.

_POINT_TAG = 0x1A  # PointsAnnotation.points: field 3, length-delimited
_COLORS_TAG = 0x2A  # PointsAnnotation.outline_colors: field 5, length-delimited
_ANNOTATION_TAG = 0x12  # ImageAnnotations.points: field 2, length-delimited
_POINT_BYTES = 20  # tag, length 18, then x (tag 0x09, 8 bytes) and y (tag 0x11, 8 bytes)


def _varint(value: int) -> bytes:
    out = bytearray()
    while True:
        low = value & 0x7F
        value >>= 7
        if value:
            out.append(low | 0x80)
        else:
            out.append(low)
            return bytes(out)


def _head(kind: int, timestamp: int) -> bytes:
    """The encoding of a PointsAnnotation's fields before its points: timestamp, type."""
    head = PointsAnnotation(type=kind)  # type: ignore[arg-type]
    head.timestamp.FromNanoseconds(timestamp)
    return head.SerializeToString()


def _tail(rgba: tuple[float, float, float, float] | None, thickness: float) -> bytes:
    """The encoding of the fields after the points and colours: outline colour, thickness."""
    tail = PointsAnnotation(thickness=thickness)
    if rgba is not None:
        tail.outline_color.CopyFrom(_color(rgba))
    return tail.SerializeToString()


def _color_entry(rgba: tuple[float, float, float, float]) -> bytes:
    body = _color(rgba).SerializeToString()
    return bytes([_COLORS_TAG]) + _varint(len(body)) + body


_INLIER_ENTRY = _color_entry(INLIER_RGBA)
_OUTLIER_ENTRY = _color_entry(OUTLIER_RGBA)
_POINTS_TAIL = _tail(None, 4.0)
_TRACK_TAIL = _tail(TRACK_RGBA, 1.0)


def _point_rows(points: npt.NDArray[np.float64]) -> npt.NDArray[np.uint8]:
    """``(..., 2)`` positions as encoded ``Point2`` entries, ``(..., 20)`` bytes each."""
    rows = np.empty((*points.shape[:-1], _POINT_BYTES), np.uint8)
    rows[..., 0] = _POINT_TAG
    rows[..., 1] = _POINT_BYTES - 2
    rows[..., 2] = 0x09
    rows[..., 11] = 0x11
    xy = np.ascontiguousarray(points, "<f8")
    rows[..., 3:11] = xy[..., 0:1].view(np.uint8)
    rows[..., 12:20] = xy[..., 1:2].view(np.uint8)
    return rows


def _wrapped(body_len: int) -> bytes:
    return bytes([_ANNOTATION_TAG]) + _varint(body_len)


def encode_result_annotations(result: DetectorResult, *, timestamp: int) -> bytes:
    """The encoded ``foxglove.ImageAnnotations`` of :func:`result_annotations`, byte for byte.

    proto3 leaves a coordinate of exactly 0.0 out of the encoding; an overlay with one
    (a point on the frame's edge) is encoded by protobuf itself.
    """
    overlay = result.overlay
    box = _roi_box(result, timestamp).SerializeToString()
    if overlay is None:
        return box
    block = overlay.track_block
    if block is None:
        block = _as_block(overlay.track_points)
    return _encode_with_block(result, block, box, timestamp)


def _as_block(tracks: tuple[npt.NDArray[np.float32], ...]) -> TrackBlock:
    """Trajectories given one array each as one block: each row's last points are its own."""
    lengths = np.array([tr.shape[0] for tr in tracks], np.intp)
    w = int(lengths.max()) if lengths.size else 0
    positions = np.zeros((len(tracks), w, 2), np.float32)
    for k, tr in enumerate(tracks):
        positions[k, w - tr.shape[0] :] = tr
    return TrackBlock(lengths, positions)


def _matched_pieces(result: DetectorResult, timestamp: int) -> list[bytes]:
    """The POINTS annotation of the matched keypoints (none without matches), in pieces."""
    overlay = result.overlay
    if overlay is None or not overlay.matched.shape[0]:
        return []
    head = _head(PointsAnnotation.POINTS, timestamp)
    points = _point_rows(overlay.matched.astype(np.float64)).tobytes()
    entries = np.frombuffer(_INLIER_ENTRY + _OUTLIER_ENTRY, np.uint8).reshape(2, -1)
    colours = entries[np.where(overlay.inlier, 0, 1)].tobytes()
    body = len(head) + len(points) + len(colours) + len(_POINTS_TAIL)
    return [_wrapped(body), head, points, colours, _POINTS_TAIL]


def _encode_with_block(
    result: DetectorResult, block: TrackBlock, box: bytes, timestamp: int
) -> bytes:
    """:func:`encode_result_annotations` from the trajectories as one array.

    The same bytes as protobuf's, without a Python step per trajectory.
    """
    overlay = result.overlay
    assert overlay is not None
    lengths, positions = block
    strips = lengths >= 2
    lengths, positions = lengths[strips], positions[strips]
    w = positions.shape[1] if positions.ndim == 3 else 0
    filled = np.arange(w) >= (w - lengths)[:, None]
    if not (np.all(overlay.matched) and np.all(positions[filled])):
        return result_annotations(result, timestamp=timestamp).SerializeToString()
    pieces = [box, *_matched_pieces(result, timestamp)]
    if lengths.shape[0]:
        pieces.append(_encode_block(lengths, positions, timestamp))
    return b"".join(pieces)


def _encode_block(
    lengths: npt.NDArray[np.intp], positions: npt.NDArray[np.float32], timestamp: int
) -> bytes:
    """The LINE_STRIP annotations of a block's rows (each its last ``lengths[k]`` positions).

    Every strip of one length encodes to the same bytes but its points, so each strip is
    a row of one table (prefix, points, tail, then padding to the longest) and each
    length's rows are written at once; the rows without their padding are the encoding.
    """
    head = _head(PointsAnnotation.LINE_STRIP, timestamp)
    tail = np.frombuffer(_TRACK_TAIL, np.uint8)
    w = positions.shape[1]
    rows = _point_rows(positions.astype(np.float64))  # n x w x 20
    unique = np.unique(lengths).tolist()
    prefixes = {
        n: np.frombuffer(_wrapped(len(head) + n * _POINT_BYTES + tail.size) + head, np.uint8)
        for n in unique
    }
    sizes = {n: prefix.size + n * _POINT_BYTES + tail.size for n, prefix in prefixes.items()}
    table = np.empty((lengths.shape[0], max(sizes.values())), np.uint8)
    for n, prefix in prefixes.items():
        idx = np.flatnonzero(lengths == n) if len(unique) > 1 else slice(None)
        p, q = prefix.size, prefix.size + n * _POINT_BYTES
        table[idx, :p] = prefix
        table[idx, p:q] = rows[idx, w - n :].reshape(-1, n * _POINT_BYTES)
        table[idx, q : sizes[n]] = tail
    if len(unique) == 1:
        return table.tobytes()
    size = np.array([sizes[n] for n in unique], np.int64)[np.searchsorted(unique, lengths)]
    return table[np.arange(table.shape[1]) < size[:, None]].tobytes()
