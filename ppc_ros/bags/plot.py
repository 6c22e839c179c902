"""``ppc-bag plot``: the paper's figures from a recording, as PNG (matplotlib, headless).

One file per figure plus ``report.png`` (all of them and the metrics on one page):

* ``trajectory.png`` — XY path, obstacle tracks, robot/obstacle discs and the planned
  prediction at a few instants, start and goal (paper Fig. 3/5/6).
* ``torques.png`` — commanded wheel torques τR, τL with the ±τ_max limits (Fig. 4a).
* ``velocities.png`` — reference vs actual (wheel-derived) v and ω, plus û_c (Fig. 4b).
* ``accelerations.png`` — first-stage a_v, a_ω and the run's box limits, if known (Fig. 4c).
* ``tracking_error.png`` — box plots of the x, y, θ tracking errors (Fig. 4d).
* ``disturbance.png`` — ESO estimate vs true lumped disturbance (force, torque).
* ``solve_time.png`` — planner solve time over time and its histogram.
* with a recorded ``/map`` (Fig. 6): ``map_route.png``, ``avoidance.png`` (``mission_plot``).

Figures are ``matplotlib.figure.Figure`` objects (no pyplot state, no display needed).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from ppc_ros.bags.mission_plot import draw_avoidance, draw_map_route, load_mission
from ppc_ros.bags.series import BagData, load_bag_data
from ppc_ros.metrics import compute_summary, goal_time, tracking_errors

DPI = 100
FIGSIZE = (9.0, 6.0)  # inches → 900 × 600 px per figure
REPORT_SIZE = (24.0, 12.0)  # → 2400 × 1200 px
# custom_data keys of the planner's acceleration box (m/s², rad/s²), when the run stored them
LIMIT_KEYS = ('ppc_ros.planner.a_v_max', 'ppc_ros.planner.a_omega_max')
_LIMIT_FIELDS = ('a_v_max', 'a_omega_max')  # their PlannerSettings fields / planner parameters
ROBOT_COLOR = 'tab:blue'
REF_COLOR = 'tab:orange'


def _missing(fig, what: str) -> None:
    ax = fig.add_subplot(1, 1, 1)
    ax.text(0.5, 0.5, f'no data: {what}', ha='center', va='center', transform=ax.transAxes)
    ax.set_axis_off()


def _instants(data: BagData, n: int) -> np.ndarray:
    """Odom indices of ``n`` instants evenly spaced from the start to the goal arrival.

    The last sample stands in for the arrival when the goal is never reached.
    """
    k = data.odom_t.shape[0]
    if k == 0 or n <= 0:
        return np.zeros(0, dtype=int)
    t_end = goal_time(data.run_series()) or data.odom_t[-1]
    times = np.linspace(data.odom_t[0], t_end, n)
    return np.unique(np.clip(np.searchsorted(data.odom_t, times), 0, k - 1))


def draw_trajectory(fig, data: BagData, instants: int = 4) -> None:
    """XY plot: path, obstacle tracks, discs and predictions at a few instants, goal."""
    if data.pose.shape[0] == 0:
        _missing(fig, '/odom')
        return
    ax = fig.add_subplot(1, 1, 1)
    radius = float(data.custom.get('ppc_ros.robot_radius', 0.3))
    ax.plot(data.pose[:, 0], data.pose[:, 1], color=ROBOT_COLOR, lw=2, label='robot (actual)')
    for j in range(data.obstacles.shape[1]):
        track = data.obstacles[:, j, :2]
        ax.plot(track[:, 0], track[:, 1], color='tab:red', lw=1, ls=':',
                label='obstacle tracks' if j == 0 else None)
    idx = _instants(data, instants)
    colors = [f'C{k % 10}' for k in range(len(idx))]
    stamps = np.array([p.t for p in data.plans])
    shown = [data.pose[:, :2]]  # what the axes must frame
    for c, i in zip(colors, idx, strict=True):
        t = data.odom_t[i]
        x, y, th = data.pose[i]
        ax.add_patch(Circle((x, y), radius, fill=False, color=c, lw=1.5))
        ax.plot([x, x + radius * math.cos(th)], [y, y + radius * math.sin(th)], color=c, lw=1.5)
        ax.annotate(f't={t:.1f}s', (x, y), textcoords='offset points', xytext=(4, 4),
                    fontsize=8, color=c)
        if data.obstacle_t.shape[0]:
            j = int(np.searchsorted(data.obstacle_t, t, side='right') - 1)
            if j >= 0:
                dt = t - data.obstacle_t[j]
                for ob in data.obstacles[j]:
                    if np.isnan(ob).any():
                        continue
                    centre = np.array([ob[0] + ob[2] * dt, ob[1] + ob[3] * dt])
                    ax.add_patch(Circle(tuple(centre), ob[4], color=c, alpha=0.25))
                    shown.append(np.array([centre - ob[4], centre + ob[4]]))
        if stamps.shape[0]:
            j = int(np.searchsorted(stamps, t, side='right') - 1)
            if j >= 0:
                st = data.plans[j].states
                ax.plot(st[:, 0], st[:, 1], color=c, ls='--', lw=1, marker='.', ms=3)
    ax.plot([], [], color='gray', ls='--', marker='.', label='planned prediction')
    ax.plot([], [], color='gray', marker='o', ls='', alpha=0.3, label='obstacle at instant')
    ax.plot(*data.pose[0, :2], 'ks', label='start')
    if data.goal is not None:
        gx, gy, gth = data.goal
        ax.plot(gx, gy, marker='*', color='gold', mec='k', ms=16, ls='', label='goal')
        ax.arrow(gx, gy, 0.5 * radius * math.cos(gth), 0.5 * radius * math.sin(gth),
                 width=0.01, color='k')
    # frame the path, the goal and the obstacles drawn at the instants; far tracks are clipped
    pts = shown + ([data.goal[None, :2]] if data.goal is not None else [])
    lo, hi = np.min([p.min(axis=0) for p in pts], axis=0), np.max([p.max(axis=0) for p in pts],
                                                                   axis=0)
    margin = max(0.5, 0.1 * float(np.max(hi - lo)))
    ax.set_xlim(lo[0] - margin, hi[0] + margin)
    ax.set_ylim(lo[1] - margin, hi[1] + margin)
    ax.set_aspect('equal', adjustable='box')
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    ax.set_title('Trajectory with obstacles and planned predictions')
    ax.grid(True, alpha=0.3)
    ax.legend(loc='best', fontsize=8)


def draw_torques(fig, data: BagData) -> None:
    """Commanded (saturated) wheel torques with ±τ_max."""
    t, tau, what = data.torque_cmd_t, data.torque_cmd, '/wheel_torque'
    if t.shape[0] == 0:
        t, tau, what = data.wheel_t, data.applied_torque, '/joint_states effort'
    if t.shape[0] == 0:
        _missing(fig, '/wheel_torque or /joint_states')
        return
    ax = fig.add_subplot(1, 1, 1)
    ax.plot(t, tau[:, 0], label='τR (right)')
    ax.plot(t, tau[:, 1], label='τL (left)')
    tau_max = float(data.custom.get('ppc_ros.tau_max', 10.0))
    for s in (1, -1):
        ax.axhline(s * tau_max, color='k', ls='--', lw=1,
                   label=f'±{tau_max:g} N·m limit' if s == 1 else None)
    ax.set_ylim(-1.25 * tau_max, 1.25 * tau_max)
    ax.set_xlabel('time [s]')
    ax.set_ylabel('torque [N·m]')
    ax.set_title(f'Wheel torques ({what})')
    ax.grid(True, alpha=0.3)
    ax.legend(loc='upper right', fontsize=8)


def draw_velocities(fig, data: BagData) -> None:
    """Reference vs actual (wheel-derived) v and ω, with the kinematic command û_c."""
    t, vel, label = data.wheel_t, data.wheel_velocity, 'actual (wheel encoders)'
    if t.shape[0] == 0:
        t, vel, label = data.odom_t, data.twist[:, [0, 2]], 'actual (/odom body twist)'
    if t.shape[0] == 0:
        _missing(fig, '/joint_states or /odom')
        return
    _, ref = data.reference_at(t)
    axes = fig.subplots(2, 1, sharex=True)
    for k, (ax, name, unit) in enumerate(zip(axes, ('v', 'ω'), ('m/s', 'rad/s'), strict=True)):
        ax.plot(t, ref[:, k], color=REF_COLOR, lw=2, label=f'{name} reference')
        ax.plot(t, vel[:, k], color=ROBOT_COLOR, lw=1, label=f'{name} {label}')
        if data.cmd_vel_t.shape[0]:
            ax.plot(data.cmd_vel_t, data.cmd_vel[:, k], color='tab:green', lw=0.8, alpha=0.7,
                    label=f'{name} command û_c (/cmd_vel)')
        ax.set_ylabel(f'{name} [{unit}]')
        ax.grid(True, alpha=0.3)
        ax.legend(loc='upper right', fontsize=8)
    axes[0].set_title('Reference vs actual velocities')
    axes[1].set_xlabel('time [s]')


@functools.lru_cache(maxsize=8)
def _scenario_limits(name: str) -> tuple[float, float] | None:
    """(a_v_max, a_ω_max) a run of scenario ``name`` without overrides plans with.

    The shipped ``config/planner.yaml`` under the scenario's ``planner`` section: the layers
    ``ppc_ros.sim.build`` gives the planner, read from the files without building the run.
    None when the scenario cannot be loaded or a limit is set in neither.
    """
    from ppc_ros.errors import ConfigError
    from ppc_ros.scenario import load_scenario
    from ppc_ros.shipped_config import shipped_parameters

    try:
        scenario = load_scenario(name)
    except (ConfigError, OSError):
        return None
    values = shipped_parameters('planner', _LIMIT_FIELDS)
    values.update({k: v for k, v in scenario.planner.items() if k in _LIMIT_FIELDS})
    try:
        a_v, a_w = (float(values[k]) for k in _LIMIT_FIELDS)
    except (KeyError, TypeError, ValueError):
        return None
    return a_v, a_w


def acceleration_limits(data: BagData) -> tuple[tuple[float, float] | None, str]:
    """The planner's acceleration box (a_v_max m/s², a_ω_max rad/s²) of the run, and its source.

    In order: the run's values in ``custom_data`` (:data:`LIMIT_KEYS`); else the scenario's
    (``ppc_ros.scenario``, :func:`_scenario_limits`, which cannot see run overrides). The
    planner enforces the box exactly (projection), so a limit some recorded plan exceeds is
    not the run's: then, or without any source, the limits are None and the text says why.
    """
    custom = data.custom
    limits, source = None, 'limits not recorded in the bag'
    try:
        if all(k in custom for k in LIMIT_KEYS):
            limits = (float(custom[LIMIT_KEYS[0]]), float(custom[LIMIT_KEYS[1]]))
            source = 'recorded'
    except ValueError:
        limits = None
    name = custom.get('ppc_ros.scenario')
    if limits is None and name:
        limits = _scenario_limits(name)
        source = (f'scenario {name}, shipped planner.yaml' if limits is not None
                  else f'limits unknown: scenario {name} not found')
    if limits is not None and data.plans:
        peak = np.max(np.abs(np.concatenate([p.accelerations for p in data.plans])), axis=0)
        if np.any(peak > np.asarray(limits) * (1.0 + 1e-9)):
            return None, f'limits unknown: plans exceed the {source} box'
    return limits, source


def draw_accelerations(fig, data: BagData) -> None:
    """First-stage planned accelerations of every plan with the run's box limits."""
    if not data.plans:
        _missing(fig, '/reference_trajectory')
        return
    t = np.array([p.t for p in data.plans])
    acc = np.array([p.accelerations[0] for p in data.plans])
    axes = fig.subplots(2, 1, sharex=True)
    limits, source = acceleration_limits(data)
    for k, (ax, name, unit) in enumerate(
        zip(axes, ('a_v', 'a_ω'), ('m/s²', 'rad/s²'), strict=True)
    ):
        ax.step(t, acc[:, k], where='post', color=REF_COLOR, label=f'planned {name}')
        if limits is None:
            ax.plot([], [], ' ', label=f'no limit line ({source})')
        else:
            for s in (1, -1):
                ax.axhline(s * limits[k], color='k', ls='--', lw=1,
                           label=f'±{limits[k]:.3g} {unit} limit ({source})' if s == 1 else None)
        ax.set_ylabel(f'{name} [{unit}]')
        ax.grid(True, alpha=0.3)
        ax.legend(loc='upper right', fontsize=8)
    axes[0].set_title('Planned accelerations (first stage of each plan)')
    axes[1].set_xlabel('time [s]')


def draw_tracking_error(fig, data: BagData) -> None:
    """Box plots of x, y (cm) and θ (rad) tracking errors against the tracked reference."""
    err = tracking_errors(data.run_series())
    if err.shape[0] == 0:
        _missing(fig, 'reference (/controller/reference or /reference_trajectory)')
        return
    ax_xy, ax_th = fig.subplots(1, 2, gridspec_kw={'width_ratios': [2, 1]})
    ax_xy.boxplot([100 * err[:, 0], 100 * err[:, 1]], tick_labels=['x', 'y'], showfliers=True)
    ax_xy.set_ylabel('error [cm]')
    ax_xy.set_title('Position tracking error')
    ax_th.boxplot([err[:, 2]], tick_labels=['θ'], showfliers=True)
    ax_th.set_ylabel('error [rad]')
    ax_th.set_title('Heading tracking error')
    for ax in (ax_xy, ax_th):
        ax.grid(True, axis='y', alpha=0.3)
    std = err.std(axis=0)
    fig.suptitle(f'Tracking errors (std x {100 * std[0]:.2f} cm, y {100 * std[1]:.2f} cm, '
                 f'θ {std[2]:.4f} rad)', fontsize=10)


def draw_disturbance(fig, data: BagData) -> None:
    """ESO estimate vs the plant's true lumped disturbance (body force and torque)."""
    if data.dist_t.shape[0] == 0 and data.dist_est_t.shape[0] == 0:
        _missing(fig, '/disturbance and /disturbance_estimate')
        return
    axes = fig.subplots(2, 1, sharex=True)
    for k, (ax, name, unit) in enumerate(zip(axes, ('force', 'torque'), ('N', 'N·m'),
                                             strict=True)):
        if data.dist_t.shape[0]:
            ax.plot(data.dist_t, data.dist[:, k], color='k', lw=1.5, label=f'true {name}')
        if data.dist_est_t.shape[0]:
            ax.plot(data.dist_est_t, data.dist_est[:, k], color='tab:red', lw=1, ls='--',
                    label=f'ESO estimate {name}')
        ax.set_ylabel(f'{name} [{unit}]')
        ax.grid(True, alpha=0.3)
        ax.legend(loc='upper right', fontsize=8)
    axes[0].set_title('Lumped disturbance: ESO estimate vs truth')
    axes[1].set_xlabel('time [s]')


def draw_solve_time(fig, data: BagData) -> None:
    """Planner solve time over time and its histogram (ms)."""
    if data.solve_t.shape[0] == 0:
        _missing(fig, 'planner solve times in /diagnostics')
        return
    ms = 1e3 * data.solve_time_s
    ax_t, ax_h = fig.subplots(1, 2, gridspec_kw={'width_ratios': [2, 1]})
    ax_t.plot(data.solve_t, ms, '.', ms=3, color='tab:purple')
    ax_t.axhline(np.median(ms), color='k', ls='--', lw=1, label=f'median {np.median(ms):.2f} ms')
    ax_t.set_xlabel('time [s]')
    ax_t.set_ylabel('solve time [ms]')
    ax_t.set_title('Planner solve time')
    ax_t.grid(True, alpha=0.3)
    ax_t.legend(loc='upper right', fontsize=8)
    ax_h.hist(ms, bins=min(50, max(5, ms.shape[0] // 5)), color='tab:purple', alpha=0.8)
    ax_h.set_xlabel('solve time [ms]')
    ax_h.set_ylabel('count')
    ax_h.set_title('Histogram')
    ax_h.grid(True, alpha=0.3)


def draw_metrics(fig, data: BagData) -> None:
    """The SPEC §6 summary as a text panel."""
    ax = fig.add_subplot(1, 1, 1)
    ax.set_axis_off()
    if data.odom_t.shape[0] == 0:
        ax.text(0.5, 0.5, 'no /odom: no metrics', ha='center', va='center')
        return
    summary = compute_summary(data.run_series())
    lines = []
    for key, value in summary.items():
        if key == 'bag':
            continue
        if isinstance(value, dict):
            value = ', '.join(f'{k} {v:.4g}' if isinstance(v, float) else f'{k} {v}'
                              for k, v in value.items())
        elif isinstance(value, float):
            value = f'{value:.4g}'
        lines.append(f'{key}: {value}')
    ax.text(0.02, 0.98, '\n'.join(lines), va='top', ha='left', family='monospace', fontsize=10,
            transform=ax.transAxes)
    ax.set_title('Run metrics (SPEC §6)')


FIGURES: dict[str, Callable] = {
    'trajectory': draw_trajectory,
    'torques': draw_torques,
    'velocities': draw_velocities,
    'accelerations': draw_accelerations,
    'tracking_error': draw_tracking_error,
    'disturbance': draw_disturbance,
    'solve_time': draw_solve_time,
}


def _save(fig: Figure, path: Path) -> Path:
    fig.savefig(path, dpi=DPI)
    return path


def plot_bag(bag: str | Path, out: str | Path | None = None, instants: int = 4) -> list[Path]:
    """Write every figure and ``report.png`` for ``bag``; return the files (report last).

    Raises:
        BagError: not a bag, corrupt, or empty.

    """
    data = load_bag_data(bag)
    mission = load_mission(data.path)
    if mission is not None and data.goal is None:
        data.goal = mission.destination  # a route mission has no /goal_pose
    figures = dict(FIGURES)
    if mission is not None:
        figures['map_route'] = functools.partial(draw_map_route, mission=mission)
        figures['avoidance'] = functools.partial(draw_avoidance, mission=mission)
    out = Path(out) if out is not None else (
        data.path / 'plots' if data.path.is_dir() else data.path.with_suffix('') / 'plots'
    )
    out.mkdir(parents=True, exist_ok=True)
    files = []
    for name, draw in figures.items():
        fig = Figure(figsize=FIGSIZE, layout='constrained')
        if name == 'trajectory':
            draw(fig, data, instants)
        else:
            draw(fig, data)
        files.append(_save(fig, out / f'{name}.png'))
    cols = (len(figures) + 2) // 2  # every figure and the metrics panel
    report = Figure(figsize=(REPORT_SIZE[0] * cols / 4, REPORT_SIZE[1]), layout='constrained')
    subs = report.subfigures(2, cols).ravel()
    for sub, (name, draw) in zip(subs, figures.items(), strict=False):
        if name == 'trajectory':
            draw(sub, data, instants)
        else:
            draw(sub, data)
    draw_metrics(subs[-1], data)
    title = data.custom.get('ppc_ros.scenario') or data.path.name
    report.suptitle(f'ppc_ros run report: {title}', fontsize=16)
    files.append(_save(report, out / 'report.png'))
    return files
