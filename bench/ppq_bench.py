"""PPQ-Dijkstra benchmark on the large map (paper §IV-B: 1350 × 600 m at 1 m, 3 destinations).

Map: the shipped campus ``config/maps/campus.yaml`` (``--map campus``, the default; a
``--size W H`` smaller than the map takes its lower-left W × H cells) or the older seeded
rectangles (``--map synthetic``). Two cost fields on it: ``binary`` (free 1, inflated walls
inf) and ``graded`` (the global planner's cost layer, 1 + 9·exp(−d/5 m), inflated by
robot radius + margin: ``ppc_ros.global_planning.costmap.layered_cost``). Destinations: the
``large_map`` scenario's three when they lie on the grid, else three spread free cells.

Per cost field, the cost-to-go to the nearest of the three destinations by

* ``ppq_dijkstra`` for bucket widths Δ = min cost, 5, 50;
* ``scipy.sparse.csgraph.dijkstra`` (``min_only``) on the same 8-connected graph, on a
  prebuilt CSR graph and *including* building it (what a scipy user pays per map);
* ``skimage.graph.MCP_Geometric`` (``pip install .[bench]``; skipped with a note when
  scikit-image is missing), including its set-up; it uses the same edge cost
  s·(c_u + c_v)/2 as ``ppq_dijkstra`` (s = 1 or √2), so its field is compared exactly too;

and the three single-destination fields the route follower needs (``per_destination``:
three ``ppq_dijkstra`` runs against one scipy call with three sources and three MCP runs).
Median / min wall time over ``--repeats`` runs after a warm-up (numba compile) call, every
baseline's time over PPQ's (Δ = min cost) and the largest relative difference to PPQ.

    .venv/bin/python bench/ppq_bench.py                     # the whole map, 5 repeats
    .venv/bin/python bench/ppq_bench.py --size 300 150 --repeats 1   # a quick check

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
from ppc_ros.global_planning.costmap import CostLayer, layered_cost  # noqa: E402
from ppc_ros.global_planning.grid import OCCUPIED, OccupancyMap, load_map  # noqa: E402

try:
    from skimage.graph import MCP_Geometric
except ImportError:  # the bench extra is optional
    MCP_Geometric = None


def synthetic_campus(h: int, w: int, seed: int = 7, n_buildings: int = 120) -> np.ndarray:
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


def max_rel_diff(a: np.ndarray, ref: np.ndarray) -> float:
    """max |a − ref| / ref over the cells finite in ref (inf if the finite sets differ)."""
    fin = np.isfinite(ref)
    if not np.array_equal(np.isfinite(a), fin):
        return math.inf
    return float(np.max(np.abs(a[fin] - ref[fin]) / np.maximum(ref[fin], 1e-300)))


def load_grid(kind: str, w: int, h: int) -> OccupancyMap:
    """The campus map's lower-left W × H cells, or the synthetic rectangles at 1 m."""
    if kind == 'synthetic':
        occ = np.where(synthetic_campus(h, w), OCCUPIED, 0).astype(np.int8)
        return OccupancyMap(occ, 1.0, (0.0, 0.0), 'synthetic')
    full = load_map(ROOT / 'config' / 'maps' / 'campus.yaml')
    fh, fw = full.shape
    if w > fw or h > fh:
        raise SystemExit(f'--size {w} {h}: larger than the campus map {fw} x {fh}')
    return OccupancyMap(np.ascontiguousarray(full.occupancy[:h, :w]), full.resolution,
                        full.origin, f'{full.source}[:{h}, :{w}]')


def destinations(grid: OccupancyMap, cost: np.ndarray) -> list[tuple[int, int]]:
    """The large_map scenario's destinations when on passable cells, else spread free cells."""
    import yaml

    sc = yaml.safe_load((ROOT / 'config' / 'scenarios' / 'large_map.yaml').read_text())
    cells = [grid.world_to_cell(d['x'], d['y']) for d in sc['destinations']]
    if all(grid.contains(*rc) and math.isfinite(cost[rc]) for rc in cells):
        return cells
    free = np.argwhere(np.isfinite(cost))
    return [tuple(int(v) for v in free[i]) for i in (0, len(free) // 2, len(free) - 1)]


def row(case: str, method: str, times: list[float], ref_ms: float | None, rel: float,
        **extra) -> dict:
    med = 1e3 * statistics.median(times)
    out = {'cost': case, 'method': method, 'median_ms': med, 'min_ms': 1e3 * min(times),
           'ratio_over_ppq': (med / ref_ms) if ref_ms else 1.0, 'max_rel_diff': rel, **extra}
    print(f"{case:16s} {method:37s} {med:9.1f} ms (min {out['min_ms']:8.1f})  "
          f"x{out['ratio_over_ppq']:5.2f} of PPQ  max rel diff {rel:.1e}", flush=True)
    return out


def bench_case(name: str, cost: np.ndarray, goals, repeats: int, per_destination: bool):
    h, w = cost.shape
    flat = [r * w + c for r, c in goals]
    rows = []
    if per_destination:
        def ppq_fn():
            return np.stack([ppq_dijkstra(cost, [g]) for g in goals])
    else:
        def ppq_fn():
            return ppq_dijkstra(cost, goals)
    ppq_times, ref = timed(ppq_fn, repeats)
    ref_ms = 1e3 * statistics.median(ppq_times)
    rows.append(row(name, 'ppq_dijkstra (Δ = min cost)', ppq_times, None, 0.0))
    if not per_destination:
        for width in (5.0, 50.0):
            times, d = timed(lambda wd=width: ppq_dijkstra(cost, goals, wd), repeats)
            rows.append(row(name, f'ppq_dijkstra (Δ = {width:g})', times, ref_ms,
                            max_rel_diff(d, ref)))
    t0 = time.perf_counter()
    g = graph(cost)
    build_ms = 1e3 * (time.perf_counter() - t0)

    def sp_fn(gr=g):
        out = dijkstra(gr, indices=flat, min_only=not per_destination)
        return out.reshape((len(goals), h, w) if per_destination else (h, w))

    times, d = timed(sp_fn, repeats)
    rows.append(row(name, 'scipy dijkstra (graph prebuilt)', times, ref_ms,
                    max_rel_diff(d, ref), graph_build_ms=build_ms))
    times, d = timed(lambda: sp_fn(graph(cost)), repeats)
    rows.append(row(name, 'scipy dijkstra (incl. graph build)', times, ref_ms,
                    max_rel_diff(d, ref)))
    if MCP_Geometric is not None:
        def mcp_fn():
            if per_destination:
                return np.stack([MCP_Geometric(cost).find_costs([gl])[0] for gl in goals])
            return MCP_Geometric(cost).find_costs(goals)[0]

        times, d = timed(mcp_fn, repeats)
        rows.append(row(name, 'skimage MCP_Geometric (incl. set-up)', times, ref_ms,
                        max_rel_diff(d, ref)))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--size', type=int, nargs=2, default=(1350, 600), metavar=('W', 'H'))
    ap.add_argument('--map', choices=('campus', 'synthetic'), default='campus')
    ap.add_argument('--repeats', type=int, default=5)
    ap.add_argument('--out', default=str(ROOT / 'bench' / 'results' / 'ppq_bench.json'))
    args = ap.parse_args()
    w, h = args.size
    grid = load_grid(args.map, w, h)
    layer = CostLayer()  # robot 0.3 m + margin 0.5 m; 1 + 9·exp(−d / 5 m)
    graded = layered_cost(grid, layer)
    binary = layered_cost(grid, CostLayer(wall_weight=0.0))
    goals = destinations(grid, binary)
    ppq_dijkstra(np.ones((8, 8)), [(0, 0)])  # compile / load the numba cache
    if MCP_Geometric is None:
        print('scikit-image not installed (pip install .[bench]): MCP_Geometric skipped')
    d_obs = distance_transform_edt(grid.occupancy != OCCUPIED)
    results = {
        'map': grid.source, 'grid': f'{w}x{h}', 'cells': h * w, 'goals': goals,
        'free_fraction': float(np.isfinite(binary).mean()),
        'cost_layer': {'robot_radius': layer.robot_radius, 'margin': layer.margin,
                       'wall_weight': layer.wall_weight, 'wall_decay': layer.wall_decay},
        'max_wall_distance_m': float(d_obs.max()) * grid.resolution,
        'skimage': MCP_Geometric is not None, 'repeats': args.repeats, 'cases': [],
    }
    for name, cost in (('binary', binary), ('graded', graded)):
        results['cases'] += bench_case(name, cost, goals, args.repeats, False)
    results['cases'] += bench_case('graded per-dest.', graded, goals, args.repeats, True)
    worst = max(r['max_rel_diff'] for r in results['cases'])
    slowest_rival = min((r['ratio_over_ppq'] for r in results['cases']
                         if not r['method'].startswith('ppq')), default=math.nan)
    results['max_rel_diff'] = worst
    results['min_ratio_rival_over_ppq'] = slowest_rival
    print(f'largest relative difference {worst:.1e}; fastest rival at x{slowest_rival:.2f} '
          'of PPQ (> 1: PPQ is faster than every rival)')
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(results, indent=2) + '\n')
    print(f'wrote {args.out}')


if __name__ == '__main__':
    main()
