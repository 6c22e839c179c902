"""The SPEC §6 summary of a graph run, computed from its bag and cut where ``ppc-sim`` stops."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ppc_ros.tools.graph.layout import has_mission
from ppc_ros.tools.graph.watcher import Watcher


def summary_from_bag(c, bag: Path, wall_time_s: float, stop_t_ns: int | None) -> dict:
    """SPEC §6 summary of the recorded bag, cut at the run's end event like ``ppc-sim``.

    The plant keeps stepping for the moment the watcher needs to notice the end and stop it;
    the series is cut at the first recorded sample where the in-process loop would have
    stopped (goal reached and parked, collision, time limit), so both summaries describe
    the same run.
    """
    from ppc_ros.bags.series import METRIC_TOPICS, load_bag_data
    from ppc_ros.sim import summarise

    sc = c.scenario
    data = load_bag_data(bag, topics=METRIC_TOPICS)
    series = data.run_series(float(sc.robot_radius))
    series = cut_at_end(series, c)
    series.wall_time_s = wall_time_s
    series.scenario = sc.name
    series.bag = str(bag)
    mission = has_mission(sc) and series.t.shape[0] > 0
    if mission:  # judged against the destination the robot ended at (nearest to it)
        from dataclasses import replace

        end = series.pose[-1]
        dest = min(Watcher(c).goals, key=lambda g: math.hypot(g[0] - end[0], g[1] - end[1]))
        sc = replace(sc, goal=np.asarray(dest, dtype=float))
        series.goal = np.asarray(dest, dtype=float)
    if series.goal is None:
        series.goal = np.asarray(sc.goal, dtype=float)
    summary = summarise(sc, series)
    if mission:
        summary['route'] = _route_summary(sc, series)
        summary['collision'] = bool(summary['collision']
                                    or summary['route']['map_clearance_m'] < 0.0)
    return summary


def _route_summary(sc, series) -> dict[str, Any]:
    """Destination reached and the robot disc's clearance to the map's walls over the run."""
    from ppc_ros.global_planning.costmap import disc_clearance
    from ppc_ros.global_planning.grid import load_map

    grid = load_map(sc.map)
    clearance = disc_clearance(grid, series.pose[:, :2], float(sc.robot_radius), reach=10.0)
    index = min(range(len(sc.destinations)), key=lambda i: float(np.hypot(
        *(np.asarray(sc.destinations[i])[:2] - series.goal[:2]))))
    return {'destination': index,
            'destination_pose': [float(v) for v in series.goal],
            'map_clearance_m': float(clearance.min()) if len(clearance) else math.inf}


def cut_at_end(series, c):
    """The RunSeries up to the first sample where the sim loop ends (goal, collision, limit)."""
    from ppc_ros.metrics import RunSeries, clearances

    sc = c.scenario
    t = series.t
    if t.shape[0] == 0:
        return series
    w = Watcher(c)
    end = t.shape[0] - 1
    clr = clearances(series)
    hit = np.zeros(t.shape[0], dtype=bool)
    if clr.size and w.stop_on_collision:
        hit |= np.nan_to_num(clr, nan=np.inf).min(axis=1) < 0.0
    limit = np.flatnonzero(np.rint(t * 1e9) >= w.limit_ns)
    for k in range(t.shape[0]):
        if hit[k] or (w.stop_at_goal
                      and w.parked_at(series.pose[k], series.twist[k]) is not None):
            end = k
            break
    if limit.size:
        end = min(end, int(limit[0]))
    t_end = t[end]
    keep_obs = series.obstacle_t <= t_end + 1e-12
    keep_tq = series.torque_t <= t_end + 1e-12
    keep_solve = series.solve_t <= t_end + 1e-12
    return RunSeries(
        t=t[: end + 1], pose=series.pose[: end + 1], twist=series.twist[: end + 1],
        # the in-process loop stops at t_end before its controller step: nothing is tracked
        ref_pose=np.vstack([series.ref_pose[:end], np.full((1, 3), np.nan)]),
        robot_radius=series.robot_radius,
        goal=series.goal, obstacle_t=series.obstacle_t[keep_obs],
        obstacles=series.obstacles[keep_obs], torque_t=series.torque_t[keep_tq],
        torque=series.torque[keep_tq], solve_t=series.solve_t[keep_solve],
        solve_time_s=series.solve_time_s[keep_solve], tau_max=float(sc.plant.get(
            'params', {}).get('tau_max', series.tau_max)),
        scenario=series.scenario, wall_time_s=series.wall_time_s, bag=series.bag,
    )
