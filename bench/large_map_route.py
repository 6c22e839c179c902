"""Route-coupling alternatives on the ``large_map`` mission (in-process loop, outcomes only).

Each variant runs ``ppc_ros.sim.simulate('large_map')`` once (deterministic) with one change
to how the global route becomes the NMPC's goal, and records whether it reached the
destination, the clearances to the scenario's obstacles and to the map's walls (which the
NMPC does not see), the time to the goal, how much of the run the robot drove backwards,
its mean speed and the re-plans. Variants:

* ``distance L=…``: the shipped follower (goal at arc length s* + L), L = 2, 2.85
  (N·dt·v_max), 4 (default), 6, 8 m;
* ``time T=…``: L = max(L_min, T·v̂) with v̂ the robot's speed over the last tick;
* ``pursuit L=4``: the goal is the first path vertex beyond the progress point that is at
  least L from the robot (pure-pursuit style: distance from the robot, not along the path);
* ``sigma=0.1``: the default follower with the shipped heading_weight_radius (0.1 m);
* ``no blocking re-plan``: the default follower without drawing static obstacles in;
* ``no route``: goal = the destination itself (no global planner).

``--delays`` repeats every variant with the moving obstacles delayed (the encounters then
happen differently); the last lines count the runs that reached the destination without
touching an obstacle or a wall.

    .venv/bin/python bench/large_map_route.py      # writes bench/results/large_map_route.json
    .venv/bin/python bench/large_map_route.py --delays -4 -2 0 2 4

Timing is not the point here (wall times are printed but depend on the machine).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ppc_ros.global_planning import route as route_mod  # noqa: E402
from ppc_ros.global_planning.costmap import disc_clearance  # noqa: E402
from ppc_ros.global_planning.grid import load_map  # noqa: E402
from ppc_ros.global_planning.route import RouteFollower, RouteStep  # noqa: E402
from ppc_ros.scenario import Scenario, load_scenario  # noqa: E402
from ppc_ros.sim import simulate  # noqa: E402


@dataclasses.dataclass(frozen=True, eq=False)
class _WithRoute(Scenario):
    """A Scenario carrying ``route`` settings (the loop reads ``sc.route`` when present)."""

    route: dict = dataclasses.field(default_factory=dict)


class _TimeLookahead(RouteFollower):
    """L = max(L_min, T·v̂), v̂ from the progress point's advance over one 0.1 s tick."""

    horizon_s = 1.9
    tick_s = 0.1

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._l_min = self.settings.lookahead
        self._last_xy = None

    def step(self, pose):
        p = np.asarray(pose, dtype=np.float64)
        v = 0.0 if self._last_xy is None else math.dist(p[:2], self._last_xy) / self.tick_s
        self._last_xy = p[:2].copy()
        la = max(self._l_min, self.horizon_s * v)
        self.settings = dataclasses.replace(self.settings, lookahead=la)
        return super().step(pose)


class _Pursuit(RouteFollower):
    """Goal: the first vertex after the progress point at least L (Euclidean) from the robot."""

    def step(self, pose):
        out = super().step(pose)
        if out.final:
            return out
        p = np.asarray(pose, dtype=np.float64)[:2]
        i0 = int(np.searchsorted(self.s_cum, self.progress))
        far = np.hypot(*(self.path[i0:] - p).T) >= self.settings.lookahead
        if not far.any():
            return RouteStep(self.destination.copy(), out.progress, out.cross_track, True,
                             out.replan)
        j = i0 + int(np.argmax(far))
        th = route_mod.heading_at(self.path, self.s_cum, float(self.s_cum[j]),
                                  self.settings.heading_window)
        goal = np.array([self.path[j, 0], self.path[j, 1], th])
        return RouteStep(goal, out.progress, out.cross_track, False, out.replan)


def shifted(base: Scenario, delay_s: float) -> Scenario:
    """The scenario with every moving (linear) obstacle ``delay_s`` later on its line."""
    obstacles = []
    for spec in base.obstacles:
        spec = {**spec, 'motion': dict(spec['motion'])}
        m = spec['motion']
        if m['type'] == 'linear':
            h, v = m['heading_rad'], m['speed']
            m['start'] = (m['start'][0] - delay_s * v * math.cos(h),
                          m['start'][1] - delay_s * v * math.sin(h))
        obstacles.append(spec)
    return dataclasses.replace(base, obstacles=obstacles)


def run(name: str, base: Scenario, follower=RouteFollower, route: dict | None = None,
        overrides: dict | None = None, no_route: bool = False, delay_s: float = 0.0) -> dict:
    base = shifted(base, delay_s) if delay_s else base
    sc = _WithRoute(**{f.name: getattr(base, f.name) for f in dataclasses.fields(Scenario)},
                    route=dict(route or {}))
    if no_route:
        sc = dataclasses.replace(sc, map=None)
    route_mod.RouteFollower = follower  # GlobalRoute.replan builds this class
    try:
        r = simulate(sc, overrides or {})
    finally:
        route_mod.RouteFollower = RouteFollower
    s = r.summary
    pose = r.arrays['pose']
    v = r.arrays['body_twist'][:, 0]
    grid = load_map(base.map)
    wall = float(disc_clearance(grid, pose[:, :2], base.robot_radius, reach=10.0).min())
    out = {
        'variant': name, 'obstacle_delay_s': delay_s, 'reached_goal': s['reached_goal'],
        'obstacle_collision': bool(s['min_clearance_m'] is not None
                                   and s['min_clearance_m'] < 0.0),
        'min_obstacle_clearance_m': s['min_clearance_m'], 'map_clearance_m': wall,
        'time_to_goal_s': s['time_to_goal_s'], 'sim_time_s': s['sim_time_s'],
        'reverse_fraction': float(np.mean(v < -0.1)), 'mean_speed_mps': float(np.mean(np.abs(v))),
        'replans': s.get('route', {}).get('replans'), 'wall_time_s': s['wall_time_s'],
    }
    print(json.dumps(out), flush=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--out', default=str(ROOT / 'bench' / 'results' / 'large_map_route.json'))
    ap.add_argument('--delays', type=float, nargs='+', default=[0.0], metavar='S',
                    help='run every variant with the moving obstacles delayed by each of '
                    'these (s; negative: earlier)')
    args = ap.parse_args()
    base = load_scenario('large_map')
    rows = []
    for dl in args.delays:
        for la in (2.0, 2.85, 4.0, 6.0, 8.0):
            rows.append(run(f'distance L={la:g}', base, route={'lookahead': la}, delay_s=dl))
        rows.append(run('time T=1.9 s, L_min=2', base, _TimeLookahead, {'lookahead': 2.0},
                        delay_s=dl))
        rows.append(run('time T=1.9 s, L_min=3', base, _TimeLookahead, {'lookahead': 3.0},
                        delay_s=dl))
        rows.append(run('pursuit L=4', base, _Pursuit, {'lookahead': 4.0}, delay_s=dl))
        rows.append(run('distance L=4, sigma=0.1', base, delay_s=dl, overrides={
            'planner.heading_weight_radius': 0.1}))
        rows.append(run('distance L=4, no blocking re-plan', base, delay_s=dl,
                        route={'block_range': 0.0}))
        rows.append(run('no route (goal = destination)', base, no_route=True, delay_s=dl))
    print('variant: reached without collision / runs')
    for name in dict.fromkeys(r['variant'] for r in rows):
        mine = [r for r in rows if r['variant'] == name]
        ok = sum(r['reached_goal'] and not r['obstacle_collision'] and r['map_clearance_m'] > 0
                 for r in mine)
        print(f'  {name:36s} {ok}/{len(mine)}')
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(rows, indent=2) + '\n')
    print(f'wrote {args.out}')


if __name__ == '__main__':
    main()
