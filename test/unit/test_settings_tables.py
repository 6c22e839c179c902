"""Node descriptors, ``--help``, docs/reference.md tables and the validator agree per setting.

Every settings class is declared once (``ppc_ros.settings.setting``); this holds the four
places that show or enforce it to the declaration: the node's ParamSpecs (and so its rclpy
descriptors and ``--help`` lines), the committed tables of docs/reference.md (rebuilt by
``./dev python -m ppc_ros.tools.settings_doc``) and the validator (bounds accepted, just
outside rejected naming the parameter).
"""

import math

import pytest

from ppc_ros.errors import ConfigError
from ppc_ros.nodes import controller_node, global_planner_node, planner_node
from ppc_ros.nodes.common import descriptor_for
from ppc_ros.settings import coerce, declarations, plain_value
from ppc_ros.tools import settings_doc
from sim_node import plant_node

NODE_SPECS = {'planner': planner_node.SPECS, 'controller': controller_node.SPECS,
              'global_planner': global_planner_node.SPECS, 'plant': plant_node.SPECS}
# declared fields that are no node parameter (the scenario sets them, or nothing does)
NOT_PARAMETERS = {('CostLayer', 'unknown_cost')}


def _doc_rows(table_id: str) -> dict[str, list[str]]:
    """name -> cells of the committed table ``table_id`` (in whichever doc holds it)."""
    marker = f'<!-- settings-table {table_id} -->\n'
    text = next(t for t in (d.read_text(encoding='utf-8') for d in settings_doc.DOCS)
                if marker in t)
    block = text.split(marker, 1)[1].split('<!-- end settings-table -->', 1)[0]
    rows = {}
    for line in block.splitlines()[2:]:
        cells = [c.strip() for c in line.strip('|').replace('\\|', '\x00').split('|')]
        cells = [c.replace('\x00', '|') for c in cells]
        rows[cells[0].strip('`')] = cells
    return rows


def test_committed_tables_equal_the_generated_ones():
    ids = []
    for doc in settings_doc.DOCS:
        text = doc.read_text(encoding='utf-8')
        assert settings_doc.regenerate(text) == text, (
            f'{doc.name}: settings tables are stale: run '
            './dev python -m ppc_ros.tools.settings_doc')
        ids += settings_doc.table_ids(text)
    assert set(ids) == set(settings_doc.TABLES)
    assert settings_doc.main(['--check']) == 0


def test_a_stale_table_is_found(tmp_path):
    doc = tmp_path / 'reference.md'
    doc.write_text('x\n<!-- settings-table controller.supervisor -->\n| old |\n'
                   '<!-- end settings-table -->\n', encoding='utf-8')
    assert settings_doc.main(['--doc', str(doc), '--check']) == 1
    assert settings_doc.main(['--doc', str(doc)]) == 0
    assert '`reference_timeout`' in doc.read_text(encoding='utf-8')
    assert settings_doc.main(['--doc', str(doc), '--check']) == 0


NODE_TABLES = sorted(k for k, t in settings_doc.TABLES.items() if t.node is not None)
FIELD_TABLES = sorted(k for k, t in settings_doc.TABLES.items() if t.node is None)


@pytest.mark.parametrize('table_id', FIELD_TABLES)
def test_field_tables_show_the_declarations(table_id):
    table = settings_doc.TABLES[table_id]
    rows = _doc_rows(table_id)
    assert list(rows) == [name for name, _, _ in table.entries()]
    for name, default, meta in table.entries():
        _, _, default_cell, unit, rng_cell, read_only, meaning = rows[name]
        assert default_cell == f'`{settings_doc.value_text(plain_value(default))}`'
        assert (unit, meaning) == (meta.unit, meta.doc)
        assert rng_cell.removesuffix(' each') == meta.range_text()
        assert read_only == ('' if meta.runtime else 'yes')


@pytest.mark.parametrize('table_id', NODE_TABLES)
def test_node_descriptors_help_and_doc_rows_agree(table_id):
    table = settings_doc.TABLES[table_id]
    declared = {s.name: s for s in NODE_SPECS[table.node]}
    rows = _doc_rows(table_id)
    assert list(rows) == [name for name, _, _ in table.entries()]
    for name, default, meta in table.entries():
        spec = declared[name]  # what the node declares
        numeric = meta.length is None and isinstance(default, (int, float)) \
            and not isinstance(default, bool)
        assert spec.default == plain_value(default), name
        assert (spec.description, spec.unit, spec.choices) == (meta.doc, meta.unit, meta.choices)
        assert spec.read_only == (not meta.runtime), name
        want = (meta.low, meta.high, meta.low_open, meta.high_open) if numeric else \
            (None, None, False, False)
        assert (spec.low, spec.high, spec.low_open, spec.high_open) == want, name
        desc = descriptor_for(spec)
        assert desc.read_only == spec.read_only and desc.description.startswith(meta.doc)
        rng = desc.floating_point_range or desc.integer_range
        if numeric and meta.low is not None and meta.high is not None:
            assert (rng[0].from_value, rng[0].to_value) == (meta.low, meta.high), name
        else:
            assert not rng, name
        _, _, default_cell, _, unit, rng_cell, read_only, meaning = rows[name]
        assert default_cell == f'`{settings_doc.value_text(spec.default)}`'
        assert unit == spec.unit and meaning == spec.description
        assert rng_cell.removesuffix(' each') == meta.range_text()
        if numeric:
            assert rng_cell == spec.range_text()
        assert read_only == ('yes' if spec.read_only else '')
        help_line = spec.help_line()
        assert f'  {name} (' in help_line and meta.doc in help_line
        assert not numeric or spec.range_text() in help_line


def _outside(meta, integer):
    """Values just outside the declared range, and the bounds that must be accepted."""
    step = (lambda x: 1) if integer else (lambda x: max(abs(x) * 1e-6, 1e-12))
    bad, good = [], []
    if meta.low is not None:
        (bad if meta.low_open else good).append(meta.low)
        bad.append(meta.low - step(meta.low))
    if meta.high is not None:
        (bad if meta.high_open else good).append(meta.high)
        bad.append(meta.high + step(meta.high))
    return bad, good


CLASSES = sorted({cls for t in settings_doc.TABLES.values() for cls, _, _ in t.parts},
                 key=lambda c: c.__name__)


@pytest.mark.parametrize('cls', CLASSES, ids=lambda c: c.__name__)
def test_the_validator_enforces_the_declared_ranges(cls):
    cls()  # the defaults are valid
    for name, default, meta in declarations(cls):
        label = cls.label(name) if hasattr(cls, 'label') else f'{cls.__name__}.{name}'
        label = label.replace('.', r'\.').replace('[', r'\[')
        if isinstance(default, bool):
            with pytest.raises(ConfigError, match=label):
                cls(**{name: 1})
            continue
        if isinstance(default, str):  # a free string (a frame, a host) is any string
            with pytest.raises(ConfigError, match=label):
                cls(**{name: 'no such choice' if meta.choices else 5})
            continue
        integer = isinstance(default, int) or meta.integer
        bad, good = _outside(meta, integer)
        # entries: the declared length; any (0): as many as the default, at least one
        n = 0 if meta.length is None else meta.length or max(len(default), 1)

        def arg(value, n=n):
            return (value,) * n if n else value

        for value in good:
            assert coerce(name, default, meta, arg(value)) == arg(value)
        for value in bad + [True, math.nan]:
            with pytest.raises(ConfigError, match=label):
                cls(**{name: arg(value)})


@pytest.mark.parametrize('cls', CLASSES, ids=lambda c: c.__name__)
def test_every_declared_field_is_a_parameter_of_a_table(cls):
    shown = {(c.__name__, f) for t in settings_doc.TABLES.values() for c, _, only in t.parts
             for f in (only or [n for n, _, _ in declarations(c)])}
    for name, _, _ in declarations(cls):  # an inherited field: shown with a base class
        assert any((c.__name__, name) in shown | NOT_PARAMETERS for c in cls.__mro__), \
            f'{cls.__name__}.{name}'


def test_unknown_keys_are_named_with_the_class():
    from ppc_ros.planning import PlannerSettings
    from ppc_ros.planning_supervisor import PlanningPolicy

    with pytest.raises(ConfigError, match=r'PlannerSettings: unknown key\(s\) horizn'):
        PlannerSettings.from_dict({'horizn': 3})
    with pytest.raises(ConfigError, match=r'PlanningPolicy: unknown key\(s\) odom_timeout_s'):
        PlanningPolicy.from_dict({'odom_timeout_s': 0.2})
