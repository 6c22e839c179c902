"""``ppc-bag info``: what ``ros2 bag info`` shows, plus the run's SPEC §6 metrics."""

from __future__ import annotations

import datetime as _dt
import json
from pathlib import Path
from typing import Any

from ppc_ros.bags.reader import BagSummary, bag_summary

_NS = 1_000_000_000


def _qos_short(qos: list[dict]) -> str:
    if not qos:
        return '-'
    parts = {f"{q.get('reliability', '?')}/{q.get('durability', '?')}" for q in qos}
    return ', '.join(sorted(parts))


def _time(t_ns: int) -> str:
    dt = _dt.datetime.fromtimestamp(t_ns // _NS, tz=_dt.timezone.utc)
    return f'{dt:%b %d %Y %H:%M:%S}.{t_ns % _NS:09d} ({t_ns // _NS}.{t_ns % _NS:09d})'


def _size(n: int) -> str:
    for unit in ('B', 'KiB', 'MiB', 'GiB'):
        if n < 1024 or unit == 'GiB':
            return f'{n:.1f} {unit}' if unit != 'B' else f'{n} B'
        n /= 1024.0
    return f'{n} B'


def info_dict(path: str | Path, metrics: bool = True) -> dict[str, Any]:
    """The bag's metadata and (when it holds /odom) its metrics, as a JSON-ready dict.

    Keys: ``path``, ``files``, ``storage``, ``size_bytes``, ``duration_s``, ``start_ns``,
    ``end_ns``, ``message_count``, ``topics`` (list of {name, type, count, rate_hz,
    serialization_format, type_hash, qos}), ``custom_data``, ``metrics`` (SPEC §6 summary or
    None).

    Raises:
        BagError: not a bag, corrupt, or empty.

    """
    s: BagSummary = bag_summary(path)
    dur = s.duration_ns / _NS
    topics = []
    for meta in s.topics.values():
        rate = (meta.count - 1) / dur if dur > 0 and meta.count > 1 else None
        topics.append(
            {
                'name': meta.name,
                'type': meta.msgtype,
                'count': meta.count,
                'rate_hz': rate,
                'serialization_format': meta.serialization_format,
                'type_hash': meta.type_hash,
                'qos': meta.qos,
            }
        )
    summary = None
    if metrics and '/odom' in s.topics:
        from ppc_ros.bags.series import summary_from_bag

        summary = summary_from_bag(s.path)
    return {
        'path': str(s.path),
        'files': [str(f) for f in s.files],
        'storage': s.storage,
        'size_bytes': s.size_bytes,
        'duration_s': dur,
        'start_ns': s.start_ns,
        'end_ns': s.end_ns,
        'message_count': s.message_count,
        'topics': topics,
        'custom_data': s.custom_data,
        'metrics': summary,
    }


def _fmt(v: Any) -> str:
    if v is None:
        return '-'
    if isinstance(v, float):
        return f'{v:.4g}'
    return str(v)


def format_info(d: dict[str, Any]) -> str:
    """Human-readable ``info`` text (``ros2 bag info`` layout, then the metrics)."""
    lines = [
        f"Files:             {', '.join(Path(f).name for f in d['files'])}",
        f"Bag size:          {_size(d['size_bytes'])}",
        f"Storage id:        {d['storage']}",
        f"Duration:          {d['duration_s']:.9f}s",
        f"Start:             {_time(d['start_ns'])}",
        f"End:               {_time(d['end_ns'])}",
        f"Messages:          {d['message_count']}",
        'Topic information:',
    ]
    width = max(len(t['name']) for t in d['topics'])
    twidth = max(len(t['type']) for t in d['topics'])
    for t in d['topics']:
        rate = '-' if t['rate_hz'] is None else f"{t['rate_hz']:.1f} Hz"
        lines.append(
            f"  Topic: {t['name']:<{width}} | Type: {t['type']:<{twidth}} | "
            f"Count: {t['count']:>7} | Rate: {rate:>9} | "
            f"Serialization Format: {t['serialization_format']} | QoS: {_qos_short(t['qos'])}"
        )
    m = d.get('metrics')
    if m:
        lines.append('Run metrics (SPEC §6):')
        for key, value in m.items():
            if isinstance(value, dict):
                value = ', '.join(f'{k} {_fmt(v)}' for k, v in value.items())
            else:
                value = _fmt(value)
            lines.append(f'  {key + ":":<28} {value}')
    return '\n'.join(lines)


def run_info(path: str, as_json: bool = False, metrics: bool = True) -> str:
    """The text ``ppc-bag info`` prints."""
    d = info_dict(path, metrics=metrics)
    return json.dumps(d, indent=2) if as_json else format_info(d)
