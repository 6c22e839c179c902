"""The shipped Foxglove layout: what its generator writes, and it shows only live channels."""

from __future__ import annotations

import json
import runpy
from pathlib import Path

import pytest

pytest.importorskip('foxglove')
from ppc_ros.live.view import CHANNELS, JSON_FIELDS  # noqa: E402

DIR = Path(__file__).resolve().parents[2] / 'config' / 'foxglove'


def _leaves(node):
    if isinstance(node, str):
        yield node
    else:
        assert node['direction'] in ('row', 'column') and 0 < node['splitPercentage'] < 100
        yield from _leaves(node['first'])
        yield from _leaves(node['second'])


def test_layout_file_is_what_the_generator_writes():
    render = runpy.run_path(str(DIR / 'make_layout.py'))['render']
    assert (DIR / 'ppc.json').read_text(encoding='utf-8') == render()


def test_layout_panels_show_the_live_channels():
    layout = json.loads((DIR / 'ppc.json').read_text(encoding='utf-8'))
    panels = layout['configById']
    assert sorted(_leaves(layout['layout'])) == sorted(panels)
    assert {p.split('!')[0] for p in panels} == {'3D', 'Plot', 'RawMessages'}
    three_d = panels['3D!ppc']
    assert three_d['followTf'] == 'base_link'
    scene = {t for t, (kind, _) in CHANNELS.items() if kind in ('SceneUpdate', 'Grid')}
    assert set(three_d['topics']) == scene
    plotted = [s['value'] for pid, cfg in panels.items() if pid.startswith('Plot!')
               for s in cfg['paths']]
    for value in plotted:
        topic, _, field = value.partition('.')
        assert field in JSON_FIELDS[topic], value
    for topic in ('/live/velocity', '/live/torque', '/live/planner'):
        assert any(v.startswith(topic + '.') for v in plotted), topic
    assert panels['RawMessages!diagnostics']['topicPath'] == '/live/diagnostics'
