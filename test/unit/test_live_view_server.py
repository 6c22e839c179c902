"""The live view's own WebSocket server (no ROS): a late subscriber gets the latched footprint."""

from __future__ import annotations

import time

from live_client import LiveClient

from ppc_ros.live.view import LiveSettings, LiveView


def test_a_late_subscriber_of_a_latched_channel_gets_its_message_again():
    view = LiveView(LiveSettings(port=0, robot_radius=0.4))
    try:
        view.odometry(0, (1.0, 2.0, 0.5), (0.0, 0.0, 0.0))  # latches /live/robot, no sink yet
        client = LiveClient(f'ws://127.0.0.1:{view.port}')
        try:
            client.subscribe(['/live/robot'])
            got: dict = {}
            deadline = time.monotonic() + 30.0
            while '/live/robot' not in got and time.monotonic() < deadline:
                view.flush()  # resends what the listener queued for the new subscriber
                got = client.receive(lambda m: '/live/robot' in m, timeout_s=0.2)
        finally:
            client.close()
    finally:
        view.close()
    ((log_ns, scene),) = got['/live/robot']
    assert log_ns == 0
    assert [e.id for e in scene.entities] == ['robot']
