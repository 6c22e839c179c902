"""The rosbags typestore of ROS 2 Jazzy: message definitions for CDR bytes without rclpy.

``ppc_ros.bags`` reads and writes recorded messages with it, and the live view decodes the
point cloud, path and map it draws with it (``conversions.live``).
"""

from __future__ import annotations

from rosbags.typesys import Stores, get_typestore

__all__ = ['jazzy_typestore']

_TYPESTORE = None


def jazzy_typestore():
    """The rosbags typestore of ROS 2 Jazzy's message definitions (built once)."""
    global _TYPESTORE
    if _TYPESTORE is None:
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE
