"""Import rclpy message classes by ROS 2 type name (``pkg/msg/Name``) without rosidl_runtime_py."""

from __future__ import annotations

import importlib


def import_message(msgtype: str):
    """``'nav_msgs/msg/Odometry'`` → the rclpy class ``nav_msgs.msg.Odometry``.

    Raises:
        ImportError: the package is not installed or has no such message.
        ValueError: the name is not ``pkg/msg/Name``.

    """
    parts = msgtype.split('/')
    if len(parts) != 3 or parts[1] != 'msg' or not all(parts):
        raise ValueError(f'expected a message type "pkg/msg/Name", got {msgtype!r}')
    module = importlib.import_module(f'{parts[0]}.msg')
    try:
        return getattr(module, parts[2])
    except AttributeError:
        raise ImportError(f'{parts[0]}.msg has no message {parts[2]!r}') from None
