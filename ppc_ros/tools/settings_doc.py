"""The settings tables of the docs, generated from the settings declarations.

Each table sits between ``<!-- settings-table ID -->`` and ``<!-- end settings-table -->``
and is rebuilt from :data:`TABLES`: per node parameter (prefix + field, as
``ppc_ros.nodes.settings_params`` declares it) the field's declaration, and the value the
shipped ``config/<node>.yaml`` sets where it differs from the default.

    ./dev python -m ppc_ros.tools.settings_doc           # rewrite the tables in DOCS
    ./dev python -m ppc_ros.tools.settings_doc --check   # exit 1 when a table is stale
"""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ppc_ros.bags.play_options import PlayOptions
from ppc_ros.control.settings import ControllerSettings
from ppc_ros.control.tuning import EvolutionSettings
from ppc_ros.global_planning.costmap import CostLayer
from ppc_ros.global_planning.route import RouteSettings
from ppc_ros.live.view import LiveSettings
from ppc_ros.model import VehicleParams
from ppc_ros.planning import PlannerSettings
from ppc_ros.planning_supervisor import PlanningPolicy
from ppc_ros.plant.disturbance import parameter_groups
from ppc_ros.plant.velocity_plant import VelocityBaseSettings
from ppc_ros.settings import Setting, declarations, kind_of, number_text, plain_value
from ppc_ros.shipped_config import shipped_parameters
from ppc_ros.sim import SimOptions
from ppc_ros.stress import StressSettings
from ppc_ros.tools.graph.budget import DeliveryBudget
from ppc_ros.tools.supervise import SupervisionPolicy
from ppc_ros.tracking_supervisor import SupervisorSettings

_DOCS_DIR = Path(__file__).resolve().parents[2] / 'docs'
DOCS = tuple(_DOCS_DIR / f'{name}.md' for name in ('reference', 'planner', 'global_planner',
                                                     'model', 'stress', 'controller', 'system',
                                                     'bags'))
HEADER = ('| parameter | type | default | shipped | unit | range | read-only | meaning |\n'
          '|---|---|---|---|---|---|---|---|\n')
FIELD_HEADER = ('| field | type | default | unit | range | read-only | meaning |\n'
                '|---|---|---|---|---|---|---|\n')
_BLOCK = re.compile(r'(<!-- settings-table (\S+) -->\n)(.*?)(<!-- end settings-table -->)',
                    re.S)


@dataclass(frozen=True)
class Table:
    """One generated table: a node's parameters from (class, prefix, fields) parts.

    ``node``: whose ``config/<node>.yaml`` fills the shipped column (None: no column values).
    """

    node: str | None
    parts: tuple[tuple[type, str, tuple[str, ...] | None], ...]

    def entries(self) -> list[tuple[str, Any, Setting]]:
        """(parameter name, default, declaration) per parameter of the table, in order."""
        return [(prefix + name, default, meta) for cls, prefix, only in self.parts
                for name, default, meta in declarations(cls) if only is None or name in only]


TABLES = {
    'plant.vehicle': Table('plant', (
        (VehicleParams, '', ('tau_max',)),
        (VehicleParams, 'vehicle.', ('b', 'r', 'd', 'm', 'm_w', 'J_c', 'J', 'J_m')),
        (VelocityBaseSettings, 'velocity_base.', None))),
    'plant.disturbance': Table('plant', tuple(parameter_groups())),
    'planner.policy': Table('planner', (
        (PlanningPolicy, '', None),
        (RouteSettings, 'route.', ('lookahead', 'corridor', 'heading_window')))),
    'planner.settings': Table('planner', ((PlannerSettings, '', None),)),
    'controller.supervisor': Table('controller', ((SupervisorSettings, '', None),)),
    'controller.settings': Table('controller', ((ControllerSettings, '', None),)),
    'global_planner.route': Table('global_planner', (
        (CostLayer, '', ('robot_radius',)),
        (CostLayer, 'cost_layer.', ('margin', 'wall_weight', 'wall_decay')),
        (RouteSettings, 'route.', None))),
    # the classes' own fields, for the topic docs
    'fields.CostLayer': Table(None, ((CostLayer, '', None),)),
    'fields.RouteSettings': Table(None, ((RouteSettings, '', None),)),
    'fields.VelocityBaseSettings': Table(None, ((VelocityBaseSettings, '', None),)),
    'fields.LiveSettings': Table(None, ((LiveSettings, '', None),)),
    'fields.SimOptions': Table(None, ((SimOptions, 'sim.', None),)),
    'fields.StressSettings': Table(None, ((StressSettings, '', None),)),
    # the tools' option classes
    'fields.EvolutionSettings': Table(None, ((EvolutionSettings, '', None),)),
    'fields.SupervisionPolicy': Table(None, ((SupervisionPolicy, '', None),)),
    'fields.DeliveryBudget': Table(None, ((DeliveryBudget, '', None),)),
    'fields.PlayOptions': Table(None, ((PlayOptions, '', None),)),
}


def _type(default: Any, meta: Setting) -> str:
    if meta.length is not None:
        entry = 'int' if meta.integer else 'double'
        return f'{entry}[{meta.length}]' if meta.length else f'{entry}[]'
    return {'bool': 'bool', 'int': 'int', 'float': 'double', 'str': 'string'}[
        kind_of(default, meta)]


def value_text(value: Any) -> str:
    """A parameter value for the table: short numbers, ``[a, b]`` vectors, ``true``."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return number_text(value)
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(value_text(float(v)) for v in value) + ']'
    return str(value)


def range_cell(meta: Setting) -> str:
    """The declared range; a vector's holds for each entry (rclpy checks none)."""
    rng = meta.range_text()
    return f'{rng} each' if rng and meta.length is not None else rng


def row(name: str, default: Any, meta: Setting, shipped: dict[str, Any] | None) -> str:
    """One table row; ``shipped``: the node's shipped params file (None: a field table)."""
    value = plain_value(default)
    cells = [f'`{name}`', _type(default, meta), f'`{value_text(value)}`']
    if shipped is not None:
        ship = shipped.get(name, default)
        cells.append('' if plain_value(ship) == value else f'`{value_text(plain_value(ship))}`')
    cells += [meta.unit, range_cell(meta), '' if meta.runtime else 'yes',
              meta.doc.replace('|', '\\|')]
    return '| ' + ' | '.join(cells) + ' |'


def render_table(table: Table) -> str:
    """The markdown of one table (header, one row per parameter or field)."""
    entries = table.entries()
    if table.node is None:
        return FIELD_HEADER + ''.join(row(*entry, None) + '\n' for entry in entries)
    shipped = shipped_parameters(table.node, {name for name, _, _ in entries})
    return HEADER + ''.join(row(*entry, shipped) + '\n' for entry in entries)


def regenerate(text: str) -> str:
    """``text`` with every settings table rebuilt; an unknown table id raises KeyError."""
    return _BLOCK.sub(lambda m: m.group(1) + render_table(TABLES[m.group(2)]) + m.group(4),
                      text)


def table_ids(text: str) -> list[str]:
    """The ids of the settings tables in ``text``, in order."""
    return [m.group(2) for m in _BLOCK.finditer(text)]


def main(argv: Sequence[str] | None = None) -> int:
    """Rewrite (or ``--check``) the settings tables of the docs; returns the exit code."""
    ap = argparse.ArgumentParser(prog='settings_doc', description=__doc__.splitlines()[0])
    ap.add_argument('--doc', type=Path, action='append',
                    help='markdown file (repeatable; default: docs/reference.md, planner.md, '
                         'global_planner.md, model.md, stress.md, controller.md, system.md, '
                         'bags.md)')
    ap.add_argument('--check', action='store_true', help='exit 1 if a table is stale')
    args = ap.parse_args(argv)
    stale = []
    for doc in args.doc or DOCS:
        text = doc.read_text(encoding='utf-8')
        new = regenerate(text)
        if new == text:
            continue
        stale.append(doc)
        if not args.check:
            doc.write_text(new, encoding='utf-8')
    if args.check and stale:
        print(f'stale settings tables in {", ".join(map(str, stale))}; run '
              f'./dev python -m ppc_ros.tools.settings_doc', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
