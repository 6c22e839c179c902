"""PPQ-Dijkstra benchmark on the paper's campus map size (§IV-B: 1350 × 600 m at 1 m).

A seeded synthetic campus (rectangular buildings, 1 m cells, inflated by ``--inflation``
cells) with three destinations, two cost fields: ``binary`` (free 1, buildings inf) and
``graded`` (1 + 9·exp(−d/5 m) near buildings, like a soft inflation layer). Per case and
bucket width Δ: median / min wall time of ``ppq_dijkstra`` over ``--repeats`` runs (after a
compile/warm-up call), next to ``scipy.sparse.csgraph.dijkstra`` on the same 8-connected
graph (graph build time reported apart), their ratio and the largest relative difference.

    .venv/bin/python bench/ppq_bench.py                    # 1350 x 600, 5 repeats
    .venv/bin/python bench/ppq_bench.py --size 600 300 --repeats 3

Results go to ``bench/results/ppq_bench.json``.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from scipy.ndimage import distance_transform_edt
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ppc_ros.global_planning import ppq_dijkstra  # noqa: E402


def campus(h: int, w: int, seed: int = 7, n_buildings: int = 120) -> np.ndarray:
    """Boolean (H, W) building mask: random rectangles 10–60 m, a 5 m wall-free border."""
    rng = np.random.default_rng(seed)
    occ = np.zeros((h, w), bool)
    for _ in range(n_buildings):
        bh, bw = rng.integers(10, 60, size=2)
        r, c = rng.integers(5, h - bh - 5), rng.integers(5, w - bw - 5)
        occ[r : r + bh, c : c + bw] = True
    return occ


def graph(cost: np.ndarray):
    """The 8-connected graph of ``ppq_dijkstra`` as a CSR matrix (vectorised build)."""
    h, w = cost.shape
    idx = np.arange(h * w).reshape(h, w)
    rows, cols, vals = [], [], []
    for dr, dc in [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]:
        r0, r1 = max(0, -dr), h - max(0, dr)
        c0, c1 = max(0, -dc), w - max(0, dc)
        a = cost[r0:r1, c0:c1]
        b = cost[r0 + dr : r1 + dr, c0 + dc : c1 + dc]
        ok = np.isfinite(a) & np.isfinite(b)
        step = math.sqrt(2.0) if dr and dc else 1.0
        rows.append(idx[r0:r1, c0:c1][ok])
        cols.append(idx[r0 + dr : r1 + dr, c0 + dc : c1 + dc][ok])
        vals.append(step * (0.5 * (a[ok] + b[ok])))
    return coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(h * w, h * w)).tocsr()


def timed(fn, repeats: int) -> tuple[list[float], object]:
    out = None
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return times, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--size', type=int, nargs=2, default=(1350, 600), metavar=('W', 'H'))
    ap.add_argument('--repeats', type=int, default=5)
    ap.add_argument('--inflation', type=float, default=2.0, help='cells')
    ap.add_argument('--out', default=str(ROOT / 'bench' / 'results' / 'ppq_bench.json'))
    args = ap.parse_args()
    w, h = args.size
    occ = campus(h, w)
    d_obs = distance_transform_edt(~occ)  # m (1 m cells)
    binary = np.ones((h, w))
    binary[d_obs <= args.inflation] = np.inf
    graded = 1.0 + 9.0 * np.exp(-d_obs / 5.0)
    graded[d_obs <= args.inflation] = np.inf
    free = np.argwhere(np.isfinite(binary))
    goals = [tuple(int(v) for v in free[i]) for i in (0, len(free) // 2, len(free) - 1)]
    ppq_dijkstra(np.ones((8, 8)), [(0, 0)])  # compile / load the numba cache
    results = {'grid': f'{w}x{h}', 'cells': h * w, 'goals': goals,
               'free_fraction': float(np.isfinite(binary).mean()), 'cases': []}
    for name, cost in (('binary', binary), ('graded', graded)):
        t0 = time.perf_counter()
        g = graph(cost)
        build_s = time.perf_counter() - t0
        flat = [r * w + c for r, c in goals]
        sp_times, sp = timed(lambda g=g, f=flat: dijkstra(g, indices=f, min_only=True),
                             args.repeats)
        sp = sp.reshape(h, w)
        fin = np.isfinite(sp)
        for width in (None, 5.0, 50.0):
            times, d = timed(lambda c=cost, wd=width: ppq_dijkstra(c, goals, wd), args.repeats)
            assert np.array_equal(np.isfinite(d), fin)
            rel = float(np.max(np.abs(d[fin] - sp[fin]) / np.maximum(sp[fin], 1e-300)))
            row = {
                'cost': name, 'bucket_width': width if width is not None else 'min cost',
                'ppq_median_ms': 1e3 * statistics.median(times), 'ppq_min_ms': 1e3 * min(times),
                'scipy_median_ms': 1e3 * statistics.median(sp_times),
                'scipy_graph_build_ms': 1e3 * build_s,
                'ratio_scipy_over_ppq': statistics.median(sp_times) / statistics.median(times),
                'max_rel_diff': rel,
            }
            results['cases'].append(row)
            print(f"{name:7s} Δ={str(row['bucket_width']):9s} ppq {row['ppq_median_ms']:7.1f} ms"
                  f" (min {row['ppq_min_ms']:.1f})  scipy {row['scipy_median_ms']:7.1f} ms "
                  f"(+{row['scipy_graph_build_ms']:.0f} ms graph)  scipy/ppq "
                  f"{row['ratio_scipy_over_ppq']:.2f}  max rel diff {rel:.1e}")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(results, indent=2) + '\n')
    print(f'wrote {args.out}')


if __name__ == '__main__':
    main()
