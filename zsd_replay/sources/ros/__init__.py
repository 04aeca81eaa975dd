"""Bags fleets record with ROS (ROS 1 ``.bag``, rosbag2 MCAP and ``.db3``), read without ROS.

Nothing is imported here: ``kind`` (is this a bag?) is asked by every command and must stay
light, while ``bag`` brings rosbags, cv2 and python-can. Import the submodules directly.
"""

__all__: list[str] = []
