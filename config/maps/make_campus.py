"""Generate ``campus.pgm`` + ``campus.yaml``: a seeded synthetic campus, 1350 m × 600 m at 1 m.

The paper's large-map experiment (§IV-B) runs on a 1350 m × 600 m campus; this is a
synthetic stand-in of that size (no real map is shipped). Layout, all seeded:

* a 2 m wall around the map;
* a road grid: three east–west avenues (14 m wide) and north–south streets (12 m) every
  150–190 m, plus 6 m footpaths through some blocks;
* each block between roads is one of: a building block (a 1 m hedge along its edge with
  8 m gates, 2–3 × 2 lots, each lot a rectangular, L-shaped or courtyard building set back
  6–12 m), an open lawn with scattered 2 m trees, or a paved plaza with a few 3 m kiosks.

Pixels: 0 occupied, 254 free (map_server ``trinary``, negate 0). Run from anywhere:

    .venv/bin/python config/maps/make_campus.py            # writes next to this file
    .venv/bin/python config/maps/make_campus.py --seed 3 --out /tmp/campus

The shipped files are the output of the first command (seed 19); the script is the source.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

WIDTH_M = 1350
HEIGHT_M = 600
RESOLUTION = 1.0
FREE, OCCUPIED = 254, 0
SEED = 19


def _rect(occ: np.ndarray, x0: int, y0: int, x1: int, y1: int, value: bool = True) -> None:
    """Fill [x0, x1) × [y0, y1) (cells, y up) clipped to the grid."""
    h, w = occ.shape
    occ[max(0, y0):min(h, y1), max(0, x0):min(w, x1)] = value


def _building(occ, rng, x0, y0, x1, y1) -> None:
    """One building in the lot [x0, x1) × [y0, y1): rectangle, L or courtyard."""
    sb = int(rng.integers(6, 13))
    bx0, by0, bx1, by1 = x0 + sb, y0 + sb, x1 - sb, y1 - sb
    if bx1 - bx0 < 8 or by1 - by0 < 8:
        return
    kind = rng.choice(['rect', 'L', 'court'], p=[0.5, 0.3, 0.2])
    _rect(occ, bx0, by0, bx1, by1)
    if kind == 'L':  # cut one corner quadrant out
        cx = bx0 + (bx1 - bx0) // 2
        cy = by0 + (by1 - by0) // 2
        qx = (bx0, cx) if rng.random() < 0.5 else (cx, bx1)
        qy = (by0, cy) if rng.random() < 0.5 else (cy, by1)
        _rect(occ, qx[0], qy[0], qx[1], qy[1], False)
    elif kind == 'court' and bx1 - bx0 > 24 and by1 - by0 > 24:
        t = 6  # wing depth; a gate on the south side opens the courtyard
        _rect(occ, bx0 + t, by0 + t, bx1 - t, by1 - t, False)
        gx = bx0 + (bx1 - bx0) // 2
        _rect(occ, gx - 3, by0, gx + 3, by0 + t, False)


def _building_block(occ, rng, x0, y0, x1, y1) -> None:
    # hedge along the block edge, two gates of 8 m per side
    for side in range(4):
        if side in (0, 1):  # south / north
            y = y0 if side == 0 else y1 - 1
            _rect(occ, x0, y, x1, y + 1)
            for _ in range(2):
                g = int(rng.integers(x0 + 4, max(x0 + 5, x1 - 12)))
                _rect(occ, g, y, g + 8, y + 1, False)
        else:  # west / east
            x = x0 if side == 2 else x1 - 1
            _rect(occ, x, y0, x + 1, y1)
            for _ in range(2):
                g = int(rng.integers(y0 + 4, max(y0 + 5, y1 - 12)))
                _rect(occ, x, g, x + 1, g + 8, False)
    nx = int(rng.integers(2, 4))
    ny = 2
    xs = np.linspace(x0 + 1, x1 - 1, nx + 1).astype(int)
    ys = np.linspace(y0 + 1, y1 - 1, ny + 1).astype(int)
    for i in range(nx):
        for j in range(ny):
            _building(occ, rng, xs[i], ys[j], xs[i + 1], ys[j + 1])


def _lawn(occ, rng, x0, y0, x1, y1) -> None:
    area = (x1 - x0) * (y1 - y0)
    for _ in range(area // 900):
        tx = int(rng.integers(x0 + 6, x1 - 8))
        ty = int(rng.integers(y0 + 6, y1 - 8))
        _rect(occ, tx, ty, tx + 2, ty + 2)


def _plaza(occ, rng, x0, y0, x1, y1) -> None:
    for _ in range(int(rng.integers(3, 7))):
        kx = int(rng.integers(x0 + 10, x1 - 13))
        ky = int(rng.integers(y0 + 10, y1 - 13))
        _rect(occ, kx, ky, kx + 3, ky + 3)


def campus(seed: int = SEED) -> np.ndarray:
    """Occupancy (H, W) bool, row 0 = south edge (y = 0), 1 m cells."""
    rng = np.random.default_rng(seed)
    w, h = int(WIDTH_M / RESOLUTION), int(HEIGHT_M / RESOLUTION)
    occ = np.zeros((h, w), dtype=bool)
    avenues = [(100, 14), (300, 14), (500, 14)]  # (centre y, width)
    streets = []
    x = int(rng.integers(60, 100))
    while x < w - 60:
        streets.append((x, 12))
        x += int(rng.integers(150, 191))
    # block edges along x and y: between consecutive roads (and the border)
    xe = [2] + [v for c, wd in streets for v in (c - wd // 2, c + wd // 2)] + [w - 2]
    ye = [2] + [v for c, wd in avenues for v in (c - wd // 2, c + wd // 2)] + [h - 2]
    for i in range(0, len(xe), 2):
        for j in range(0, len(ye), 2):
            bx0, bx1, by0, by1 = xe[i], xe[i + 1], ye[j], ye[j + 1]
            if bx1 - bx0 < 40 or by1 - by0 < 40:
                continue
            kind = rng.choice(['buildings', 'lawn', 'plaza'], p=[0.6, 0.25, 0.15])
            if kind == 'buildings':
                _building_block(occ, rng, bx0, by0, bx1, by1)
                if rng.random() < 0.5:  # a 6 m footpath across the block
                    cx = int(rng.integers(bx0 + 30, bx1 - 30))
                    _rect(occ, cx - 3, by0, cx + 3, by1, False)
            elif kind == 'lawn':
                _lawn(occ, rng, bx0, by0, bx1, by1)
            else:
                _plaza(occ, rng, bx0, by0, bx1, by1)
    # the border wall last, so nothing cuts it
    occ[:2, :] = occ[-2:, :] = True
    occ[:, :2] = occ[:, -2:] = True
    return occ


YAML = """\
# Synthetic campus for the large_map scenario (paper §IV-B size): {w} x {h} cells at {res} m,
# x in [0, {wm}] m, y in [0, {hm}] m of the map frame. GENERATED by config/maps/make_campus.py
# (seed {seed}): edit the script, not the image. Roads, hedged building blocks, lawns with
# trees and plazas; docs/global_planner.md describes it.
image: {image}
resolution: {res}
origin: [0.0, 0.0, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
mode: trinary
"""


def main(argv: list[str] | None = None) -> None:
    """Write ``<out>.pgm`` and ``<out>.yaml`` (default: ``campus`` next to this script)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seed', type=int, default=SEED)
    ap.add_argument('--out', default=str(Path(__file__).resolve().parent / 'campus'),
                    help='output path without extension')
    args = ap.parse_args(argv)
    occ = campus(args.seed)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    pixels = np.where(occ[::-1], OCCUPIED, FREE).astype(np.uint8)  # PGM: top row first
    h, w = pixels.shape
    out.with_suffix('.pgm').write_bytes(f'P5\n{w} {h}\n255\n'.encode() + pixels.tobytes())
    out.with_suffix('.yaml').write_text(YAML.format(
        w=w, h=h, res=RESOLUTION, wm=WIDTH_M, hm=HEIGHT_M, seed=args.seed,
        image=out.with_suffix('.pgm').name))
    print(f'wrote {out}.pgm ({w}x{h}, {occ.mean():.1%} occupied) and {out}.yaml')


if __name__ == '__main__':
    main()
