"""ppc_ros.params_yaml: the one reader and writer of parameter files.

Also the duplicate-key check the scenario loader shares.
"""

import os
from pathlib import Path

import pytest
import yaml

from ppc_ros.control import ControllerSettings
from ppc_ros.errors import ConfigError
from ppc_ros.params_yaml import (
    dump_parameters,
    load_parameters,
    load_yaml,
    node_parameters,
    update_parameters,
    value_text,
)
from ppc_ros.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = sorted((ROOT / 'config').glob('*.yaml'))


def _write(tmp_path, text, name='params.yaml'):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_every_shipped_parameter_file_loads_and_matches_pyyaml():
    assert len(SHIPPED) >= 6
    for path in SHIPPED:
        params = load_parameters(path)
        assert params == {node: section['ros__parameters']
                          for node, section in yaml.safe_load(path.read_text()).items()}
        # config/<node>.yaml, or a variant config/<node>_<variant>.yaml
        assert path.stem in params or path.stem.split('_')[0] in params


def test_duplicate_key_names_file_line_and_key(tmp_path):
    path = _write(tmp_path, 'planner:\n  ros__parameters:\n    rate: 10.0\n    horizon: 30\n'
                            '    rate: 20.0\n', 'dup.yaml')
    with pytest.raises(ConfigError, match=r"dup\.yaml: line 5: duplicate key 'rate'"):
        load_parameters(path)
    with pytest.raises(ConfigError, match=r"dup\.yaml: line 5: duplicate key 'rate'"):
        ControllerSettings.from_yaml(path, node_name='planner')


def test_duplicate_node_is_rejected(tmp_path):
    path = _write(tmp_path, 'a:\n  ros__parameters: {x: 1}\na:\n  ros__parameters: {x: 2}\n')
    with pytest.raises(ConfigError, match=r"params\.yaml: line 3: duplicate key 'a'"):
        load_parameters(path)


@pytest.mark.parametrize(('text', 'match'), [
    ('- 1\n- 2\n', r'params\.yaml: expected a mapping of node names, got list'),
    ('just text\n', r'params\.yaml: expected a mapping of node names, got str'),
    ('planner: 3\n', r'params\.yaml: planner: expected "ros__parameters:" as its only key'),
    ('planner:\n  rate: 1\n', r'planner: expected "ros__parameters:" as its only key'),
    ('planner:\n  ros__parameters: [1, 2]\n',
     r'params\.yaml: planner\.ros__parameters: expected a mapping, got list'),
    ('planner: {ros__parameters: {a: 1}, extra: 2}\n', r'as its only key'),
    ('planner:\n  ros__parameters:\n    a: [1\n', r'params\.yaml: not valid YAML'),
])
def test_malformed_files_are_rejected_naming_the_file(tmp_path, text, match):
    path = _write(tmp_path, text)
    with pytest.raises(ConfigError, match=match):
        load_parameters(path)


def test_missing_file_and_missing_node(tmp_path):
    with pytest.raises(ConfigError, match=r'nope\.yaml: cannot read'):
        load_parameters(tmp_path / 'nope.yaml')
    path = _write(tmp_path, 'planner:\n  ros__parameters:\n    rate: 1.0\n')
    with pytest.raises(ConfigError, match=r'no "controller: ros__parameters:" section '
                                          r'\(nodes: planner\)'):
        node_parameters(path, 'controller')
    assert node_parameters(path, 'planner') == {'rate': 1.0}
    assert load_parameters(_write(tmp_path, '', 'empty.yaml')) == {}
    assert load_parameters(_write(tmp_path, 'n:\n  ros__parameters:\n', 'n.yaml')) == {'n': {}}


def test_edited_file_is_read_again_and_callers_get_copies(tmp_path):
    path = _write(tmp_path, 'n:\n  ros__parameters:\n    a: 1\n')
    first = load_parameters(path)
    first['n']['a'] = 99
    assert load_parameters(path) == {'n': {'a': 1}}
    path.write_text('n:\n  ros__parameters:\n    a: 2   \n')
    os.utime(path, ns=(1, 1))  # a different mtime even on a coarse clock
    assert load_parameters(path) == {'n': {'a': 2}}


def test_scenario_loader_shares_the_duplicate_key_check(tmp_path):
    src = (ROOT / 'config' / 'scenarios' / 'paper_linear.yaml').read_text()
    path = _write(tmp_path, src + 'time_limit_s: 12.0\n', 'twice.yaml')
    with pytest.raises(ConfigError, match=r"twice\.yaml: line \d+: duplicate key "
                                          r"'time_limit_s'"):
        load_scenario(path)
    with pytest.raises(ConfigError, match=r"twice\.yaml: line \d+: duplicate key"):
        load_yaml(path)


CONTROLLER = '''\
# header comment
controller:
  ros__parameters:
    mode: realtime   # kept
    # ppc-tune: old note
    k_x: 1.0           # gain comment
    k_y: 2.0
    nested:
      a: 1
    k_theta: 3.0
other:
  ros__parameters:
    k_x: 7.0
'''


def test_update_keeps_every_other_byte_and_replaces_the_note(tmp_path):
    path = _write(tmp_path, CONTROLLER)
    update_parameters(path, 'controller', {'k_x': 8.41505448491715, 'k_theta': 0.5},
                      note=('ppc-tune', 'new note'))
    assert path.read_text() == CONTROLLER.replace('old note', 'new note').replace(
        'k_x: 1.0 ', 'k_x: 8.41505448491715 ').replace('k_theta: 3.0', 'k_theta: 0.5')
    assert load_parameters(path)['other'] == {'k_x': 7.0}


def test_update_adds_missing_keys_before_the_first_key(tmp_path):
    path = _write(tmp_path, CONTROLLER)
    update_parameters(path, 'controller', {'k_y': True, 'new_list': (1.0, 2.5)})
    text = path.read_text()
    assert '    new_list: [1.0, 2.5]\n    mode: realtime   # kept\n' in text
    assert '    k_y: true\n' in text
    params = load_parameters(path)['controller']
    assert params['new_list'] == [1.0, 2.5] and params['k_y'] is True
    assert params['nested'] == {'a': 1}


def test_update_refuses_what_it_cannot_splice(tmp_path):
    path = _write(tmp_path, CONTROLLER)
    with pytest.raises(ConfigError, match=r'controller\.ros__parameters\.nested: a block '
                                          r'collection cannot be replaced in place'):
        update_parameters(path, 'controller', {'nested': 3})
    with pytest.raises(ConfigError, match=r'no "planner: ros__parameters:" section'):
        update_parameters(path, 'planner', {'a': 1})
    flow = _write(tmp_path, 'controller: {ros__parameters: {k_x: 1.0}}\n', 'flow.yaml')
    with pytest.raises(ConfigError, match=r'non-empty block mapping'):
        update_parameters(flow, 'controller', {'k_x': 2.0})
    dup = _write(tmp_path, CONTROLLER + '    k_x: 9.0\n', 'dup.yaml')
    with pytest.raises(ConfigError, match=r"dup\.yaml: line 14: duplicate key 'k_x'"):
        update_parameters(dup, 'other', {'k_x': 1.0})
    assert path.read_text() == CONTROLLER


def test_update_creates_a_missing_file(tmp_path):
    path = tmp_path / 'sub' / 'new.yaml'
    update_parameters(path, 'controller', {'k_x': 1.5, 'use_eso': True}, note=('t', 'made'))
    assert path.read_text() == ('controller:\n  ros__parameters:\n    # t: made\n'
                                '    k_x: 1.5\n    use_eso: true\n')


def test_dump_round_trips_and_values_are_yaml_scalars():
    params = {'b': {'z': 1.0, 'a': [1, 2], 'v': {'m': 2.5}}, 'a': {'s': 'x: y', 'n': None}}
    text = dump_parameters(params, sort_keys=True)
    assert text.index('a:') < text.index('b:')
    assert yaml.safe_load(text) == {n: {'ros__parameters': v} for n, v in params.items()}
    for value in (8.41505448491715, 1e-05, -0.0, True, 'realtime', 'a: b', '', None, 3):
        assert yaml.safe_load(f'k: {value_text(value)}')['k'] == value
    with pytest.raises(ConfigError, match=r'cannot write parameter value'):
        value_text(object())
