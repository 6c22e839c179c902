"""``ppc-sim``: run a scenario in the in-process closed loop and print the SPEC §6 summary.

Usage::

    ppc-sim --scenario paper_linear [--json] [--base velocity]
            [--set planner.horizon=30 --set time_limit_s=60]

Exit code 0 only when the goal was reached without collision; 1 otherwise; 2 on a usage
or configuration error (unknown scenario, unknown ``--set`` key, value out of range).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Mapping, Sequence
from typing import Any

import yaml

from ppc_ros.errors import ConfigError

__all__ = [
    'main',
    'parse_set',
    'format_summary',
    'print_summary',
    'jsonable',
    'summary_exit_code',
    'add_common_arguments',
    'overrides_from_args',
    'set_keys_help',
]


def parse_set(items: Sequence[str]) -> dict[str, Any]:
    """``['planner.horizon=30', 'controller.use_eso=false']`` → ``{key: value}``.

    Values are parsed as YAML scalars/lists (``30`` → int, ``false`` → bool,
    ``[1, 2, 3]`` → list), so they arrive with the type the settings expect.

    Raises:
        ConfigError: an item without ``=`` or an empty key.

    """
    out: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition('=')
        key = key.strip()
        if not sep or not key:
            raise ConfigError(f'--set expects key=value, got {item!r}')
        try:
            value = yaml.safe_load(text) if text.strip() else ''
        except yaml.YAMLError as exc:
            raise ConfigError(f'--set {key}: cannot parse value {text!r}: {exc}') from None
        out[key] = value
    return out


class _ListScenarios(argparse.Action):
    """``--list``: print the shipped scenario names and exit 0."""

    def __init__(self, option_strings, dest, **kwargs) -> None:
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        from ppc_ros.scenario import list_scenarios

        print('\n'.join(list_scenarios()))
        parser.exit(0)


def set_keys_help() -> str:
    """The ``--help`` epilog: the ``sim.*`` and ``planner.*`` keys, from their declarations."""
    from ppc_ros.planning.settings import PlannerSettings
    from ppc_ros.settings import help_lines
    from ppc_ros.shipped_config import shipped_settings
    from ppc_ros.sim import DETERMINISTIC_BUDGET_S, SimOptions

    return '\n'.join([
        '--set sim.<option> (the loop itself):',
        *help_lines(SimOptions, 'sim.'),
        '',
        "--set planner.<field> (over config/planner.yaml, then the scenario's planner section;",
        '  robot_radius and workspace come from the scenario; sim.deterministic sets '
        f'time_budget_s to {DETERMINISTIC_BUDGET_S:g} s):',
        *help_lines(PlannerSettings, 'planner.', shipped_settings('planner', PlannerSettings)),
        '',
        'planning.*, controller.*, plant.*, disturbance.*, goal_tolerance.*: docs/reference.md',
    ])


def add_common_arguments(parser: argparse.ArgumentParser) -> None:
    """The options ``ppc-sim`` and ``ppc-graph`` share (and the ``--set`` keys' epilog)."""
    parser.epilog = set_keys_help()
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.add_argument('--list', action=_ListScenarios,
                        help='print the shipped scenario names and exit')
    parser.add_argument(
        '--scenario', required=True, help='shipped scenario name (see --list) or a YAML path'
    )
    parser.add_argument('--json', action='store_true', help='print the summary as JSON')
    parser.add_argument(
        '--base', choices=('torque', 'velocity'), default=None,
        help='what the robot base takes: torque (wheel torques from the torque loop, the '
        'default) or velocity (a unicycle base with its own velocity loop, commanded on '
        '/cmd_vel); the same as --set sim.base=...',
    )
    parser.add_argument(
        '--set',
        dest='overrides',
        action='append',
        default=[],
        metavar='KEY=VALUE',
        help='override a setting: planner.<field>, planning.<key>, controller.<field>, '
        'plant.<key>, disturbance.<key>, goal_tolerance.<key>, sim.<option>, time_limit_s, '
        'start, goal, robot_radius, workspace (repeatable; sim.* and planner.* below)',
    )


def overrides_from_args(args: argparse.Namespace) -> dict[str, Any]:
    """The ``--set`` overrides, with ``--base`` as ``sim.base``."""
    overrides = parse_set(args.overrides)
    if args.base is not None:
        overrides['sim.base'] = args.base
    return overrides


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return 'nan' if math.isnan(value) else f'{value:.4g}'
    if isinstance(value, Mapping):
        return ', '.join(f'{k} {_fmt(v)}' for k, v in value.items())
    return str(value)


def format_summary(summary: Mapping[str, Any]) -> str:
    """Human-readable summary, one key per line in SPEC §6 order."""
    width = max(len(k) for k in summary)
    return '\n'.join(f'{k:<{width}}  {_fmt(v)}' for k, v in summary.items())


def summary_exit_code(summary: Mapping[str, Any]) -> int:
    """0 when the goal was reached without collision, else 1."""
    return 0 if summary.get('reached_goal') and not summary.get('collision') else 1


def jsonable(value: Any) -> Any:
    """Summary values as plain JSON types: NumPy scalars → float/int/bool, NaN/inf → None."""
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, (bool, str, type(None))):
        return value
    if hasattr(value, 'item'):  # NumPy scalar
        value = value.item()
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, (int, bool)):
        return value
    return str(value)


def print_summary(summary: Mapping[str, Any], as_json: bool) -> None:
    """Print the summary as text or as JSON (NaN → null)."""
    if as_json:
        print(json.dumps(jsonable(summary), indent=2))
    else:
        print(format_summary(summary))


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``ppc-sim``; returns the exit code."""
    parser = argparse.ArgumentParser(
        prog='ppc-sim',
        description='Run a scenario in the in-process closed loop (no DDS) and print the '
        'summary. Exit code 0 only if the goal was reached without collision.',
    )
    add_common_arguments(parser)
    args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
    from ppc_ros.sim import simulate

    try:
        result = simulate(args.scenario, overrides_from_args(args))
    except ConfigError as exc:
        print(f'ppc-sim: error: {exc}', file=sys.stderr)
        return 2
    print_summary(result.summary, args.json)
    return summary_exit_code(result.summary)


if __name__ == '__main__':
    raise SystemExit(main())
