"""``ppc-tune``: tune the EPKC gains (k̂x, k̂y, k̂θ) by evolutionary programming.

The fitness is the weighted ISE of in-process closed-loop runs (plant + controller, no
planner, no ROS) tracking pure-rolling references (``--reference``) under a disturbance
(the paper's profile, or the ``disturbance`` of each ``--scenario``, whose ``controller``
overrides also apply). The search starts from the :class:`ControllerSettings` default gains
(or the file's, with ``--warm-start``), so the same seed and options give the same gains.
The gains are written into ``controller: ros__parameters:`` of ``--output`` in place: only
the ``k_x``, ``k_y``, ``k_theta`` lines change; other keys and comments are kept.

Examples::

    ppc-tune --reference straight,circle,figure_eight,reversing --seed 0
    ppc-tune --scenario paper_linear --generations 5 --dry-run
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from ppc_ros.control.settings import ControllerSettings
from ppc_ros.control.trajectories import PROFILES, reference_profile
from ppc_ros.control.tuning import EvolutionSettings, TrackingFitness, tune_gains
from ppc_ros.errors import ConfigError
from ppc_ros.params_yaml import update_parameters
from ppc_ros.tools.options import option_help

DEFAULT_REFERENCES = ('straight', 'circle', 'figure_eight', 'reversing')
DEFAULT_OUTPUT = Path('config/controller.yaml')
GAIN_KEYS = ('k_x', 'k_y', 'k_theta')


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='ppc-tune', description=__doc__.split('\n\n')[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--reference', default=','.join(DEFAULT_REFERENCES),
                   help=f'comma-separated reference profiles, of {sorted(PROFILES)} '
                        '(default: %(default)s)')
    p.add_argument('--scenario', action='append', default=[],
                   help='scenario name or YAML path whose disturbance (and controller '
                        'overrides) to tune under; repeatable (default: the paper profile)')
    p.add_argument('--seed', type=int, default=0, help=option_help(EvolutionSettings, 'seed'))
    p.add_argument('--generations', type=int, default=15,
                   help=option_help(EvolutionSettings, 'generations'))
    p.add_argument('--population', type=int, default=10,
                   help=option_help(EvolutionSettings, 'population'))
    p.add_argument('--tournament', type=int, default=5,
                   help=option_help(EvolutionSettings, 'tournament_size'))
    p.add_argument('--stagnation', type=int, default=6,
                   help=option_help(EvolutionSettings, 'stagnation_generations'))
    p.add_argument('--weights', default='1,1,0.25',
                   help='ISE weights W1,W2,W3 of (e1, e2, e3) (default: %(default)s)')
    p.add_argument('--output', type=Path, default=DEFAULT_OUTPUT,
                   help='params YAML to write the gains into (default: %(default)s)')
    p.add_argument('--warm-start', action='store_true',
                   help="start from the output file's gains instead of the defaults")
    p.add_argument('--dry-run', action='store_true', help='tune and print, write nothing')
    p.add_argument('--no-progress', action='store_true', help='no progress bar')
    return p


def _number_list(text: str, n: int, what: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(',')]
    except ValueError as exc:
        raise ConfigError(f'{what}: expected {n} comma-separated numbers, got {text!r}') from exc
    if len(values) != n:
        raise ConfigError(f'{what}: expected {n} comma-separated numbers, got {text!r}')
    return values


def write_gains(path: Path, gains, note: str) -> None:
    """Set k_x, k_y, k_theta under ``controller: ros__parameters:`` of ``path`` in place.

    Through :func:`ppc_ros.params_yaml.update_parameters`: other keys, comments and layout
    are kept, ``note`` replaces (or adds) the ``# ppc-tune: ...`` line before the gains; a
    missing file is created with the full settings.
    """
    values = dict(zip(GAIN_KEYS, (float(g) for g in gains), strict=True))
    if not path.exists():
        values = {**ControllerSettings().to_dict(), **values}
    update_parameters(path, 'controller', values, note=('ppc-tune', note))


def _fitnesses(args, base: ControllerSettings, weights) -> list[tuple[str, TrackingFitness]]:
    names = [n.strip() for n in args.reference.split(',') if n.strip()]
    refs = [reference_profile(n) for n in names]
    if not args.scenario:
        return [('paper disturbance', TrackingFitness(refs, base, weights))]
    from ppc_ros.plant.disturbance import disturbance_from_spec
    from ppc_ros.scenario import load_scenario

    out = []
    for name in args.scenario:
        sc = load_scenario(name)
        settings = base.replace(**sc.controller) if sc.controller else base
        out.append((f'scenario {sc.name}', TrackingFitness(
            refs, settings, weights, disturbance_from_spec(sc.disturbance))))
    return out


class _Sum:
    """Fitness = sum over several (scenario) fitnesses, each with its own settings."""

    def __init__(self, parts: list[TrackingFitness]) -> None:
        self.parts = parts
        self.settings = parts[0].settings

    def __call__(self, gains) -> float:
        return float(sum(p(gains) for p in self.parts))


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit code (0 ok, 2 bad arguments/config)."""
    args = _parser().parse_args(argv)
    try:
        weights = _number_list(args.weights, 3, '--weights')
        evo = EvolutionSettings(population=args.population, generations=args.generations,
                                tournament_size=args.tournament,
                                stagnation_generations=args.stagnation, seed=args.seed)
        base = ControllerSettings()
        if args.output.exists():
            from_file = ControllerSettings.from_yaml(args.output)
            base = from_file if args.warm_start else from_file.with_gains(base.gains)
        parts = _fitnesses(args, base, weights)
    except (ConfigError, OSError) as exc:
        print(f'ppc-tune: {exc}', file=sys.stderr)
        return 2
    fitness = parts[0][1] if len(parts) == 1 else _Sum([f for _, f in parts])

    bar = None
    if not args.no_progress:
        from tqdm import tqdm

        bar = tqdm(total=evo.max_evaluations, desc='ppc-tune', unit='eval', file=sys.stderr)

    def progress(generation: int, best: float, evaluations: int) -> None:
        if bar is not None:
            bar.update(evaluations - bar.n)
            bar.set_postfix(gen=generation, best_ise=f'{best:.5g}')

    t_start = time.perf_counter()
    result = tune_gains(fitness, evo, progress=progress)
    if bar is not None:
        bar.close()
    wall = time.perf_counter() - t_start
    ev = result.evolution
    print(f'references: {args.reference}; under: {", ".join(n for n, _ in parts)}')
    print(f'seed: {args.seed}  population: {evo.population}  generations: {ev.generations} '
          f'({ev.stop_reason})  evaluations: {ev.evaluations}  wall: {wall:.1f} s')
    print('gains before: k_x={:.6g} k_y={:.6g} k_theta={:.6g}'.format(*result.initial_gains))
    print('gains after:  k_x={:.6g} k_y={:.6g} k_theta={:.6g}'.format(*result.gains))
    print(f'ISE before: {result.ise_before:.6g}  after: {result.ise_after:.6g}  '
          f'(weights {weights})')
    if args.dry_run:
        print('dry run: nothing written')
        return 0
    note = (f'seed {args.seed}, references {args.reference}, '
            f'{"scenarios " + ",".join(args.scenario) if args.scenario else "paper disturbance"}'
            f', ISE {result.ise_before:.4g} -> {result.ise_after:.4g}')
    try:
        write_gains(args.output, result.gains, note)
    except (ConfigError, OSError) as exc:
        print(f'ppc-tune: {exc}', file=sys.stderr)
        return 2
    print(f'wrote {args.output}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
