"""``ppc-bag export``: CSV per topic (flattened field names) or one time-aligned CSV.

Per topic: one row per message; columns ``log_time_ns`` then every scalar field flattened
with dots (``pose.pose.position.x``); numeric arrays expand to ``name.0``, ``name.1``, ...;
sequences of messages expand per element (``points.3.transforms.0.translation.x``), so a
topic's column set is the union over its messages (missing cells empty). Byte blobs
(``PointCloud2.data``, ``OccupancyGrid.data``) are written as hex strings.

Aligned: one CSV on the /odom time base (sim time, s) with the main signals: pose, body
twist, wheel-derived Ω, applied torques, reference pose and Ω, clearance, disturbance and
its estimate (last value at or before each odom stamp), planner solve time.
"""

from __future__ import annotations

import csv
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from ppc_ros.bags.reader import bag_summary, read_messages
from ppc_ros.bags.series import load_bag_data
from ppc_ros.metrics import clearances


def flatten(msg: Any, prefix: str = '') -> dict[str, Any]:
    """A rosbags message → ``{dotted.field: scalar}``."""
    out: dict[str, Any] = {}
    fields = getattr(msg, '__dataclass_fields__', None)
    if fields is not None:
        for name in fields:
            if name == '__msgtype__':
                continue
            out.update(flatten(getattr(msg, name), f'{prefix}{name}.'))
        return out
    key = prefix[:-1]
    if isinstance(msg, np.ndarray):
        if msg.dtype == np.uint8 or msg.dtype == np.int8:
            out[key] = msg.tobytes().hex()
        else:
            for i, v in enumerate(msg.reshape(-1).tolist()):
                out[f'{key}.{i}'] = v
        return out
    if isinstance(msg, (list, tuple)):
        for i, v in enumerate(msg):
            out.update(flatten(v, f'{key}.{i}.'))
        return out
    out[key] = msg
    return out


def _topic_file(out: Path, topic: str) -> Path:
    return out / (topic.strip('/').replace('/', '__') + '.csv')


def export_topics(
    bag: str | Path, out: str | Path | None = None, topics: Iterable[str] | None = None
) -> list[Path]:
    """Write one CSV per topic; return the files.

    Raises:
        BagError: not a bag, corrupt, or empty.

    """
    summary = bag_summary(bag)
    out = Path(out) if out is not None else _default_out(summary.path, 'csv')
    out.mkdir(parents=True, exist_ok=True)
    wanted = list(topics) if topics else list(summary.topics)
    rows: dict[str, list[dict]] = {t: [] for t in wanted}
    columns: dict[str, dict[str, None]] = {t: {} for t in wanted}
    for topic, msg, t_ns in read_messages(summary.path, topics=wanted):
        row = {'log_time_ns': t_ns, **flatten(msg)}
        rows[topic].append(row)
        columns[topic].update(dict.fromkeys(row))
    files = []
    for topic in wanted:
        if not rows.get(topic):
            continue
        path = _topic_file(out, topic)
        with path.open('w', newline='') as f:
            writer = csv.DictWriter(f, fieldnames=list(columns[topic]), restval='')
            writer.writeheader()
            writer.writerows(rows[topic])
        files.append(path)
    return files


def _default_out(path: Path, name: str) -> Path:
    return path / name if path.is_dir() else path.with_suffix('') / name


def _hold(t_src: np.ndarray, values: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Last value at or before each t (NaN before the first)."""
    out = np.full((t.shape[0], values.shape[1]), np.nan)
    if t_src.shape[0] == 0:
        return out
    idx = np.searchsorted(t_src, t, side='right') - 1
    ok = idx >= 0
    out[ok] = values[idx[ok]]
    return out


def export_aligned(bag: str | Path, out: str | Path | None = None) -> Path:
    """Write ``aligned.csv`` (main signals on the /odom time base); return its path."""
    data = load_bag_data(bag)
    out = Path(out) if out is not None else _default_out(data.path, 'csv')
    out.mkdir(parents=True, exist_ok=True)
    t = data.odom_t
    series = data.run_series()
    ref_pose = series.ref_pose
    _, ref_vel = data.reference_at(t)
    clr = clearances(series)
    min_clr = np.full(t.shape[0], np.nan)
    finite = np.isfinite(clr).any(axis=1) if clr.shape[1] else np.zeros(t.shape[0], bool)
    min_clr[finite] = np.nanmin(clr[finite], axis=1)
    blocks = [
        (['t_s'], t[:, None]),
        (['x_m', 'y_m', 'theta_rad'], data.pose),
        (['vx_mps', 'vy_mps', 'wz_radps'], data.twist),
        (['v_wheel_mps', 'w_wheel_radps'], _hold(data.wheel_t, data.wheel_velocity, t)),
        (['tau_r_Nm', 'tau_l_Nm'], _hold(data.wheel_t, data.applied_torque, t)),
        (['x_ref_m', 'y_ref_m', 'theta_ref_rad'], ref_pose),
        (['v_ref_mps', 'w_ref_radps'], ref_vel),
        (['min_clearance_m'], min_clr[:, None]),
        (['dist_force_N', 'dist_torque_Nm'], _hold(data.dist_t, data.dist, t)),
        (['dist_est_force_N', 'dist_est_torque_Nm'], _hold(data.dist_est_t, data.dist_est, t)),
        (['planner_solve_ms'], 1e3 * _hold(data.solve_t, data.solve_time_s[:, None], t)),
    ]
    header = [name for names, _ in blocks for name in names]
    table = np.hstack([v.reshape(t.shape[0], -1) for _, v in blocks])
    path = out / 'aligned.csv'
    with path.open('w', newline='') as f:
        w = csv.writer(f)
        w.writerow(header)
        for row in table:
            w.writerow(['' if np.isnan(v) else repr(float(v)) for v in row])
    return path
