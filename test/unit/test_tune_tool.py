"""``ppc-tune`` end to end with tiny settings into a temp copy of the params file."""

import shutil
from pathlib import Path

import yaml

from ppc_ros.control import ControllerSettings
from ppc_ros.tools.tune import main

CONFIG = Path(__file__).resolve().parents[2] / 'config' / 'controller.yaml'
ARGS = ['--reference', 'straight', '--population', '3', '--generations', '1', '--seed', '7',
        '--no-progress']


def test_writes_only_the_gain_lines_and_is_reproducible(tmp_path, capsys):
    out = tmp_path / 'controller.yaml'
    shutil.copy(CONFIG, out)
    before = out.read_text().splitlines()
    assert main(ARGS + ['--output', str(out)]) == 0
    printed = capsys.readouterr().out
    assert 'ISE before' in printed and 'seed: 7' in printed
    first = out.read_text()
    after = first.splitlines()
    changed = [ln for ln in after if ln not in before]
    assert {ln.split(':')[0].strip() for ln in changed} <= {'k_x', 'k_y', 'k_theta',
                                                            '# ppc-tune'}
    params = yaml.safe_load(first)['controller']['ros__parameters']
    old = yaml.safe_load('\n'.join(before))['controller']['ros__parameters']
    assert set(params) == set(old)
    assert {k: v for k, v in params.items() if k not in ('k_x', 'k_y', 'k_theta')} == {
        k: v for k, v in old.items() if k not in ('k_x', 'k_y', 'k_theta')}
    ControllerSettings.from_yaml(out)
    # same seed, same gains (the search starts from the defaults, not the file's gains)
    assert main(ARGS + ['--output', str(out)]) == 0
    assert out.read_text() == first


def test_dry_run_writes_nothing_and_bad_reference_is_rejected(tmp_path, capsys):
    out = tmp_path / 'controller.yaml'
    assert main(ARGS + ['--output', str(out), '--dry-run']) == 0
    assert not out.exists()
    assert main(['--reference', 'zigzag', '--output', str(out)]) == 2
    assert 'zigzag' in capsys.readouterr().err


def test_creates_a_missing_file(tmp_path):
    out = tmp_path / 'new' / 'controller.yaml'
    assert main(ARGS + ['--output', str(out)]) == 0
    s = ControllerSettings.from_yaml(out)
    assert s.k_v == ControllerSettings().k_v


def test_scenario_disturbance(tmp_path, capsys):
    out = tmp_path / 'controller.yaml'
    assert main(ARGS + ['--scenario', 'paper_linear', '--output', str(out), '--dry-run']) == 0
    assert 'scenario paper_linear' in capsys.readouterr().out
