"""docs/benchmarks.md is bench/benchmarks_doc.py's output on the committed bench/results/."""

import importlib.util
import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / 'docs' / 'benchmarks.md'
RESULTS = ROOT / 'bench' / 'results'


def _script():
    spec = importlib.util.spec_from_file_location('benchmarks_doc',
                                                  ROOT / 'bench' / 'benchmarks_doc.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_committed_doc_equals_regenerated(tmp_path):
    bd = _script()
    date = bd.committed_date(DOC)
    assert date, f'{DOC} has no "{bd.DATE_PREFIX}<date>" line'
    out = tmp_path / 'benchmarks.md'
    assert bd.main(['--out', str(out), '--date', date]) == 0
    assert out.read_text() == DOC.read_text(), (
        'docs/benchmarks.md is stale: run ./dev python bench/benchmarks_doc.py')


def test_every_results_file_has_a_section_with_its_command():
    text = DOC.read_text()
    files = sorted(RESULTS.glob('*.json'))
    assert files
    for path in files:
        assert f'\n## {path.stem}\n' in text, path.name
        assert f'File `bench/results/{path.name}`; produced by `' in text, path.name
        data = json.loads(path.read_text())
        if isinstance(data, dict) and data.get('command'):
            assert f'`{data["command"]}`' in text


def test_unknown_results_get_the_generic_table(tmp_path):
    bd = _script()
    (tmp_path / 'results').mkdir()
    (tmp_path / 'results' / 'new_bench.json').write_text(json.dumps(
        {'command': 'bench/new_bench.py --fast', 'timestamp': '2026-01-02T03:04:05',
         'median_ms': 1.23456, 'nested': {'ok': True}, 'series': list(range(100))}))
    text = bd.render(tmp_path / 'results', '2026-01-02', bench_dir=tmp_path)
    assert '## new_bench' in text and '`bench/new_bench.py --fast`' in text
    assert 'Recorded 2026-01-02T03:04:05.' in text
    assert '| median_ms | 1.235 |' in text and '| nested.ok | yes |' in text
    assert 'series' not in text  # long arrays are left out
