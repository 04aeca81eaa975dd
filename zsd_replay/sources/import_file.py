"""``import`` from files: a video, a CAN log and labels, or a ROS bag, by path into a recording."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING

from zsd_replay.atomic import atomic_binary
from zsd_replay.errors import SourceError
from zsd_replay.sources.importer import CsvLabel, ImportReport, import_recording, read_label_csv
from zsd_replay.sources.ros.kind import is_bag
from zsd_replay.vehicle import load_dbc

if TYPE_CHECKING:
    import cantools.database

__all__ = ["import_file"]


def import_file(
    video: Path,
    output: Path,
    *,
    can_log: Path | None = None,
    labels: Path | None = None,
    dbc: Path | None = None,
    can_offset_s: float = 0.0,
    topic_map: Path | None = None,
    camera_topic: str | None = None,
    vehicle_id: str = "imported",
    strict: bool = False,
    on_frame: Callable[[int], None] | None = None,
) -> ImportReport:
    """``import_recording`` of the files at these paths into a new recording at ``output``.

    Every input is checked before ``output`` is written. It is written under a temporary
    name and renamed when whole (``atomic_binary``): a failed or interrupted import leaves
    no partial recording behind, and ``output`` keeps what it held. ``strict``: see
    ``import_recording``.

    A ROS bag (ROS 1 ``.bag``, rosbag2 ``.mcap``, ``.db3`` or folder) in place of the video
    goes through ``import_bag`` with its own times, camera and ``can_msgs/msg/Frame``
    topics, the ``topic_map`` TOML (kept in the recording) and ``camera_topic``; it takes
    no ``can_log`` or ``can_offset_s``.
    """
    bag = is_bag(video)
    if video.is_dir() and not bag:
        raise SourceError(f"{video}: a folder, but not a rosbag2 bag (no metadata.yaml)")
    if not bag and not video.is_file():
        raise SourceError(f"{video}: no such file")
    if bag and (can_log is not None or can_offset_s != 0.0):
        raise SourceError(
            f"{video}: a bag's CAN comes from its can_msgs/msg/Frame topics, not --can"
        )
    if not bag and (topic_map is not None or camera_topic is not None):
        raise SourceError(f"{video}: --topic-map and --camera-topic are for ROS bags")
    parsed = None
    if labels is not None:
        try:
            # utf-8-sig: Excel's "CSV UTF-8" begins with a byte-order mark.
            with labels.open(encoding="utf-8-sig", newline="") as stream:
                parsed = read_label_csv(stream, source=str(labels))
        except (OSError, UnicodeDecodeError) as err:
            raise SourceError(f"{labels}: cannot read labels: {err}") from err
    db = load_dbc(dbc) if dbc is not None else None
    if bag:
        return _import_bag_file(
            video,
            output,
            labels=parsed,
            dbc=db,
            topic_map=topic_map,
            camera_topic=camera_topic,
            vehicle_id=vehicle_id,
            on_frame=on_frame,
        )
    with atomic_binary(output) as out:
        return import_recording(
            str(video),
            out,
            can_log=str(can_log) if can_log is not None else None,
            labels=parsed,
            can_offset_s=can_offset_s,
            dbc=db,
            vehicle_id=vehicle_id,
            strict=strict,
            on_frame=on_frame,
        )


def _import_bag_file(
    bag: Path,
    output: Path,
    *,
    labels: Mapping[int, CsvLabel] | None,
    dbc: cantools.database.Database | None,
    topic_map: Path | None,
    camera_topic: str | None,
    vehicle_id: str,
    on_frame: Callable[[int], None] | None = None,
) -> ImportReport:
    # rosbags and its storage readers are loaded only when a bag is imported.
    from zsd_replay.sources.bag_importer import import_bag
    from zsd_replay.sources.ros.topic_map import load_topic_map

    mapping = load_topic_map(topic_map) if topic_map is not None else None
    # Read again only once it parsed: kept in the recording beside the data it mapped.
    mapping_toml = topic_map.read_text(encoding="utf-8") if topic_map is not None else None
    with atomic_binary(output) as out:
        return import_bag(
            bag,
            out,
            topic_map=mapping,
            topic_map_toml=mapping_toml,
            camera_topic=camera_topic,
            labels=labels,
            dbc=dbc,
            vehicle_id=vehicle_id,
            on_frame=on_frame,
        )
