"""Bags fleets record with ROS (ROS 1 ``.bag``, rosbag2 MCAP and ``.db3``), read without ROS."""

from zsd_replay.sources.ros.bag import (
    BAG_FORMATS,
    BagCanFrame,
    BagImage,
    BagRecord,
    BagSpeed,
    BagTopic,
    RosBag,
    is_bag,
    is_ros_bag,
)
from zsd_replay.sources.ros.topic_map import (
    SpeedField,
    TimeSource,
    TopicMap,
    load_topic_map,
    parse_topic_map,
)

__all__ = [
    "BAG_FORMATS",
    "BagCanFrame",
    "BagImage",
    "BagRecord",
    "BagSpeed",
    "BagTopic",
    "RosBag",
    "SpeedField",
    "TimeSource",
    "TopicMap",
    "is_bag",
    "is_ros_bag",
    "load_topic_map",
    "parse_topic_map",
]
