"""Overlay geometry of a detector result as ``foxglove.ImageAnnotations``."""

from __future__ import annotations

from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.ImageAnnotations_pb2 import ImageAnnotations
from foxglove_schemas_protobuf.Point2_pb2 import Point2
from foxglove_schemas_protobuf.PointsAnnotation_pb2 import PointsAnnotation

from zsd_replay.detector.result import DetectorResult

__all__ = ["INLIER_RGBA", "OUTLIER_RGBA", "ROI_RGBA", "TRACK_RGBA", "result_annotations"]

ROI_RGBA = (1.0, 0.85, 0.0, 1.0)
INLIER_RGBA = (0.1, 0.9, 0.2, 1.0)
OUTLIER_RGBA = (0.95, 0.2, 0.2, 1.0)
KEYPOINT_RGBA = (0.6, 0.6, 0.6, 0.8)
TRACK_RGBA = (0.2, 0.6, 1.0, 1.0)


def _color(rgba: tuple[float, float, float, float]) -> Color:
    return Color(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])


def result_annotations(result: DetectorResult, *, timestamp: int) -> ImageAnnotations:
    """The ROI box, matched keypoints (green inlier, red outlier) and trajectories."""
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
