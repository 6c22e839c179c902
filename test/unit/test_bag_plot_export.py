"""``ppc-bag plot`` writes every figure as a non-empty PNG of the expected size; ``export``."""

from __future__ import annotations

import csv
import struct
from pathlib import Path

import numpy as np
import pytest

from ppc_ros.bags.cli import main as cli_main
from ppc_ros.bags.export import export_aligned, export_topics, flatten
from ppc_ros.bags.plot import DPI, FIGSIZE, FIGURES, REPORT_SIZE, plot_bag
from ppc_ros.bags.reader import bag_summary, read_messages

FIXTURE = Path(__file__).resolve().parents[1] / 'bags' / 'tiny'


def _png_size(path: Path) -> tuple[int, int]:
    head = path.read_bytes()[:24]
    assert head[:8] == b'\x89PNG\r\n\x1a\n', f'{path} is not a PNG'
    return struct.unpack('>II', head[16:24])


def _pixels(path: Path) -> np.ndarray:
    import matplotlib.image as mpimg

    return mpimg.imread(path)


@pytest.fixture(scope='module')
def plots(tmp_path_factory) -> list[Path]:
    return plot_bag(FIXTURE, tmp_path_factory.mktemp('plots'))


def test_every_figure_and_the_report_are_written(plots):
    names = [p.stem for p in plots]
    assert names == [*FIGURES, 'report']
    for p in plots:
        expect = REPORT_SIZE if p.stem == 'report' else FIGSIZE
        assert _png_size(p) == (round(expect[0] * DPI), round(expect[1] * DPI)), p.name


def test_figures_are_not_blank(plots):
    for p in plots:
        img = _pixels(p)[..., :3]
        # far more than a frame: a real plot has many non-white pixels and several colours
        non_white = np.mean(img.min(axis=2) < 0.9)
        assert non_white > 0.02, f'{p.name} looks empty ({non_white:.3f} non-white)'
        colours = np.unique((img.reshape(-1, 3) * 8).astype(int), axis=0).shape[0]
        assert colours > 10, p.name


def test_missing_topics_give_a_labelled_empty_panel(tmp_path):
    from ppc_ros.bags.writer import BagWriter

    src = bag_summary(FIXTURE)
    path = tmp_path / 'odom_only'
    with BagWriter(path) as bag:
        bag.add_topic('/odom', src.topics['/odom'].msgtype)
        for topic, data, t in read_messages(FIXTURE, topics=['/odom'], raw=True):
            bag.write(topic, data, t)
    files = plot_bag(path, tmp_path / 'p')
    assert len(files) == len(FIGURES) + 1 and all(f.stat().st_size > 0 for f in files)


def test_plot_cli_default_output_dir(tmp_path, capsys):
    import shutil

    bag = tmp_path / 'bag'
    shutil.copytree(FIXTURE, bag)
    assert cli_main(['plot', str(bag)]) == 0
    out = capsys.readouterr().out.split()
    assert out[-1] == str(bag / 'plots' / 'report.png')


def test_flatten_names_fields_with_dots():
    msg = next(m for _, m, _ in read_messages(FIXTURE, topics=['/odom']))
    flat = flatten(msg)
    assert flat['pose.pose.position.x'] == msg.pose.pose.position.x
    assert flat['header.frame_id'] == 'odom'
    assert 'pose.covariance.35' in flat and 'pose.covariance.36' not in flat


def test_export_per_topic_counts_and_values(tmp_path):
    files = export_topics(FIXTURE, tmp_path)
    src = bag_summary(FIXTURE)
    assert sorted(f.stem for f in files) == sorted(t.strip('/') for t in src.topics)
    for f in files:
        with f.open() as fh:
            rows = list(csv.DictReader(fh))
        assert len(rows) == src.topics['/' + f.stem].count
    with (tmp_path / 'odom.csv').open() as fh:
        rows = list(csv.DictReader(fh))
    odom = [m for _, m, _ in read_messages(FIXTURE, topics=['/odom'])]
    assert [float(r['pose.pose.position.y']) for r in rows] == [
        m.pose.pose.position.y for m in odom]
    with (tmp_path / 'reference_trajectory.csv').open() as fh:
        header = next(csv.reader(fh))
    assert 'points.15.transforms.0.translation.x' in header


def test_export_aligned_is_on_the_odom_time_base(tmp_path):
    path = export_aligned(FIXTURE, tmp_path)
    with path.open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == bag_summary(FIXTURE).topics['/odom'].count
    t = np.array([float(r['t_s']) for r in rows])
    np.testing.assert_allclose(np.diff(t), 0.01, atol=1e-12)
    last = rows[-1]
    assert float(last['x_m']) == pytest.approx(1.2) and float(last['y_m']) == pytest.approx(0.6)
    assert all(r['min_clearance_m'] for r in rows)
    assert {'x_ref_m', 'v_ref_mps', 'dist_est_force_N', 'planner_solve_ms'} <= set(rows[0])
