"""Write ``config/foxglove/ppc.json``, the Foxglove layout of the live view (``--live``).

Run: ``./dev python config/foxglove/make_layout.py [OUT]`` (default: next to this script).
The file is the layout format the Foxglove app exports and imports ("Import from file"):
``configById`` (panel id → panel config), ``layout`` (the mosaic tree of panel ids),
``globalVariables``, ``userNodes``, ``playbackConfig``. Each panel config is built with the
foxglove-sdk's typed layout classes (``foxglove.layouts``), which name the app's fields.
Panels: a 3-D view following ``base_link`` with every scene channel, plots of the velocities,
wheel torques, disturbance (true and estimated) and planner solve times, and the raw
diagnostics. ``test/unit/test_live_layout.py`` checks that the file is what this script
writes and that every path it plots is a field of a live channel.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import foxglove.layouts as fl

HERE = Path(__file__).resolve().parent


def _plot(title: str, series: list[tuple[str, str]], unit: str) -> dict:
    config = fl.PlotConfig(
        paths=[fl.PlotSeries(value=value, label=label, enabled=True,
                             timestamp_method='receiveTime') for value, label in series],
        show_legend=True, legend_display='top', y_axis_label=unit,
        time_window_mode='sliding', following_view_width=20.0, is_synced=True)
    return {**_config(config), 'foxglovePanelTitle': title}


def _config(obj) -> dict:
    return json.loads(obj.to_json())


def layout() -> dict:
    """The layout as a JSON-ready dict."""
    scene = {topic: fl.BaseRendererSceneUpdateTopicSettings(visible=True)
             for topic in ('/live/robot', '/live/obstacles', '/live/plan', '/live/global_plan')}
    three_d = fl.ThreeDeeConfig(
        follow_tf='base_link', fixed_frame='odom', follow_mode='follow-position',
        camera_state=fl.ThreeDeeCameraState(distance=8.0, perspective=False, phi=0.0,
                                            theta_offset=0.0),
        topics={**scene, '/live/map': fl.BaseRendererGridTopicSettings(
            visible=True, color_mode='gradient', color_field='occupancy',
            gradient=('#ffffffff', '#000000ff'), min_value=0.0, max_value=100.0)})
    panels = {
        '3D!ppc': {**_config(three_d), 'foxglovePanelTitle': 'robot, obstacles, plan'},
        'Plot!velocity': _plot('velocities', [('/live/velocity.vx', 'vx (m/s)'),
                                              ('/live/velocity.vy', 'vy (m/s)'),
                                              ('/live/velocity.wz', 'ωz (rad/s)')], 'm/s, rad/s'),
        'Plot!torque': _plot('wheel torques', [('/live/torque.right', 'τR'),
                                               ('/live/torque.left', 'τL')], 'N·m'),
        'Plot!disturbance': _plot('disturbance and ESO estimate', [
            ('/live/disturbance.force', 'F'), ('/live/disturbance_estimate.force', 'F est'),
            ('/live/disturbance.torque', 'T'), ('/live/disturbance_estimate.torque', 'T est')],
            'N, N·m'),
        'Plot!solver': _plot('planner solve time', [('/live/planner.solve_time_ms',
                                                     'solve (ms)')], 'ms'),
        'RawMessages!diagnostics': {
            **_config(fl.RawMessagesConfig(topic_path='/live/diagnostics', expansion='all')),
            'foxglovePanelTitle': 'diagnostics'},
    }
    plots = {'first': {'first': 'Plot!velocity', 'second': 'Plot!torque', 'direction': 'column',
                       'splitPercentage': 50},
             'second': {'first': 'Plot!disturbance', 'second': 'Plot!solver',
                        'direction': 'column', 'splitPercentage': 50},
             'direction': 'column', 'splitPercentage': 50}
    mosaic = {'first': {'first': '3D!ppc', 'second': 'RawMessages!diagnostics',
                        'direction': 'column', 'splitPercentage': 70},
              'second': plots, 'direction': 'row', 'splitPercentage': 55}
    return {'configById': panels, 'layout': mosaic, 'globalVariables': {}, 'userNodes': {},
            'playbackConfig': {'speed': 1.0}}


def render() -> str:
    """The file's text."""
    return json.dumps(layout(), indent=2, ensure_ascii=False, sort_keys=True) + '\n'


if __name__ == '__main__':
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else HERE / 'ppc.json'
    out.write_text(render(), encoding='utf-8')
    print(out)
