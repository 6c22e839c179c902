"""Occupancy maps in the ROS ``map_server`` format (YAML + PGM) and their cost grids.

Map YAML keys (as ``nav2_map_server``): ``image`` (path relative to the YAML), ``resolution``
(m/cell), ``origin`` [x, y, yaw] (m, m, rad: the pose of the lower-left pixel's outer corner
in the map frame; only yaw = 0 is supported), ``occupied_thresh``, ``free_thresh`` and
``negate`` (0/1). ``mode`` must be ``trinary`` (the default). A pixel value v of maximum M has
occupancy probability p = (M − v)/M (v/M when ``negate``); p > occupied_thresh is occupied
(100), p < free_thresh free (0), otherwise unknown (−1), like ``nav_msgs/OccupancyGrid``.

Grid layout: row r, column c is the cell whose centre is at
x = origin_x + (c + ½)·res, y = origin_y + (r + ½)·res, so row 0 is the image's *bottom*
row (the PGM is stored top row first) and the arrays read like ``OccupancyGrid.data``.
The image is read as binary PGM (P5, 8 or 16 bit) with NumPy; no image library is needed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from numpy.typing import NDArray

from ppc_ros.errors import ConfigError, InputError

FREE = 0
OCCUPIED = 100
UNKNOWN = -1


@dataclass(frozen=True)
class OccupancyMap:
    """An occupancy grid in the map frame.

    Attributes:
        occupancy: (H, W) int8, 0 free, 100 occupied, −1 unknown; row 0 at ``origin`` y.
        resolution: cell edge (m).
        origin: (x, y) of the grid's lower-left corner in the map frame (m).
        source: file the map came from ('' when built in memory).

    """

    occupancy: NDArray[np.int8]
    resolution: float
    origin: tuple[float, float]
    source: str = ''

    @property
    def shape(self) -> tuple[int, int]:
        """(H, W) cells."""
        return self.occupancy.shape

    def world_to_cell(self, x: float, y: float) -> tuple[int, int]:
        """(row, col) of the cell containing map-frame point (x, y) m (may be off the grid)."""
        col = int(math.floor((x - self.origin[0]) / self.resolution))
        row = int(math.floor((y - self.origin[1]) / self.resolution))
        return row, col

    def cell_to_world(self, rows, cols) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Map-frame (x, y) of cell centres (m)."""
        x = self.origin[0] + (np.asarray(cols, dtype=np.float64) + 0.5) * self.resolution
        y = self.origin[1] + (np.asarray(rows, dtype=np.float64) + 0.5) * self.resolution
        return x, y

    def contains(self, row: int, col: int) -> bool:
        """Whether (row, col) is on the grid."""
        h, w = self.shape
        return 0 <= row < h and 0 <= col < w


def read_pgm(path: str | Path) -> NDArray[np.int64]:
    """Pixel values (H, W) of a binary PGM (P5), top row first, and nothing else.

    Raises:
        ConfigError: not a P5 file, a bad header, or fewer bytes than the header promises.

    """
    data = Path(path).read_bytes()
    tokens: list[bytes] = []
    i = 0
    while len(tokens) < 4:
        while i < len(data) and data[i : i + 1].isspace():
            i += 1
        if i < len(data) and data[i : i + 1] == b'#':
            while i < len(data) and data[i : i + 1] not in (b'\n', b'\r'):
                i += 1
            continue
        j = i
        while j < len(data) and not data[j : j + 1].isspace() and data[j : j + 1] != b'#':
            j += 1
        if j == i:
            raise ConfigError(f'{path}: truncated PGM header')
        tokens.append(data[i:j])
        i = j
    if tokens[0] != b'P5':
        raise ConfigError(f'{path}: expected a binary PGM (magic P5), got {tokens[0]!r}')
    try:
        w, h, maxval = (int(t) for t in tokens[1:])
    except ValueError:
        raise ConfigError(f'{path}: bad PGM header {tokens[1:]!r}') from None
    if w < 1 or h < 1 or not 0 < maxval < 65536:
        raise ConfigError(f'{path}: bad PGM size {w}x{h} or maxval {maxval}')
    i += 1  # the single whitespace byte after maxval
    dtype = np.dtype('u1') if maxval < 256 else np.dtype('>u2')
    need = w * h * dtype.itemsize
    if len(data) - i < need:
        raise ConfigError(f'{path}: {len(data) - i} pixel bytes, expected {need} ({w}x{h})')
    return np.frombuffer(data, dtype=dtype, count=w * h, offset=i).reshape(h, w).astype(
        np.int64)


def write_pgm(path: str | Path, pixels: NDArray) -> None:
    """Write 8-bit pixels (H, W), top row first, as binary PGM (P5, maxval 255)."""
    px = np.asarray(pixels)
    if px.ndim != 2 or px.min() < 0 or px.max() > 255:
        raise InputError(f'pixels: expected (H, W) values in 0..255, got shape {px.shape}')
    header = f'P5\n{px.shape[1]} {px.shape[0]}\n255\n'.encode()
    Path(path).write_bytes(header + px.astype(np.uint8).tobytes())


def _number(meta: dict, key: str, path: Path, default=None) -> float:
    value = meta.get(key, default)
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f'{path}: {key} must be a number, got {value!r}') from None
    if not math.isfinite(out):
        raise ConfigError(f'{path}: {key} must be finite, got {value!r}')
    return out


def load_map(path: str | Path) -> OccupancyMap:
    """Load a ``map_server`` YAML and its PGM image (see the module docstring).

    Raises:
        ConfigError: missing file or key, a value out of range (naming file, key, value).

    """
    path = Path(path)
    try:
        meta = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise ConfigError(f'map: cannot read {path}: {exc.strerror}') from None
    except yaml.YAMLError as exc:
        raise ConfigError(f'map: {path} is not valid YAML: {exc}') from None
    if not isinstance(meta, dict):
        raise ConfigError(f'map: {path} must be a mapping of map_server keys')
    for key in ('image', 'resolution', 'origin'):
        if key not in meta:
            raise ConfigError(f'{path}: missing key {key!r}')
    res = _number(meta, 'resolution', path)
    if res <= 0:
        raise ConfigError(f'{path}: resolution must be > 0 m, got {res!r}')
    origin = meta['origin']
    if not isinstance(origin, (list, tuple)) or len(origin) != 3:
        raise ConfigError(f'{path}: origin must be [x, y, yaw], got {origin!r}')
    ox, oy, oyaw = (_number({'origin': v}, 'origin', path) for v in origin)
    if oyaw != 0.0:
        raise ConfigError(f'{path}: origin yaw must be 0 (rotated maps unsupported), got {oyaw}')
    occ_t = _number(meta, 'occupied_thresh', path, 0.65)
    free_t = _number(meta, 'free_thresh', path, 0.196)
    if not 0.0 <= free_t <= occ_t <= 1.0:
        raise ConfigError(f'{path}: need 0 <= free_thresh ({free_t}) <= occupied_thresh '
                          f'({occ_t}) <= 1')
    negate = meta.get('negate', 0)
    if negate not in (0, 1, True, False):
        raise ConfigError(f'{path}: negate must be 0 or 1, got {negate!r}')
    mode = meta.get('mode', 'trinary')
    if mode != 'trinary':
        raise ConfigError(f'{path}: mode {mode!r} unsupported (only trinary)')
    image = path.parent / str(meta['image'])
    if not image.is_file():
        raise ConfigError(f'{path}: image {str(image)!r} not found')
    px = read_pgm(image)
    maxval = 255.0 if px.max(initial=0) <= 255 else 65535.0
    p = px / maxval if negate else (maxval - px) / maxval
    occ = np.full(px.shape, UNKNOWN, dtype=np.int8)
    occ[p > occ_t] = OCCUPIED
    occ[p < free_t] = FREE
    return OccupancyMap(np.ascontiguousarray(occ[::-1]), res, (ox, oy), str(path))


def cost_grid(
    grid: OccupancyMap,
    inflation_radius: float = 0.0,
    unknown_cost: float = math.inf,
) -> NDArray[np.float64]:
    """Traversal cost (H, W) for :func:`~ppc_ros.global_planning.ppq_dijkstra`.

    Free cells cost 1, occupied cells ``inf``, unknown cells ``unknown_cost``; every cell
    whose centre is within ``inflation_radius`` (m, Euclidean, centre to centre) of an
    occupied cell's centre is ``inf`` too, so a robot of that radius at a finite cell's
    centre clears every obstacle cell centre.

    Raises:
        ConfigError: negative/NaN radius or ``unknown_cost`` < 1.

    """
    if not (math.isfinite(inflation_radius) and inflation_radius >= 0.0):
        raise ConfigError(f'inflation_radius: must be >= 0 m, got {inflation_radius!r}')
    if not unknown_cost >= 1.0:
        raise ConfigError(f'unknown_cost: must be >= 1 (or inf), got {unknown_cost!r}')
    occ = grid.occupancy
    cost = np.ones(occ.shape)
    cost[occ == UNKNOWN] = unknown_cost
    blocked = occ == OCCUPIED
    if inflation_radius > 0.0 and blocked.any():
        from scipy.ndimage import distance_transform_edt  # here: keeps it out of node start-up

        dist_cells = distance_transform_edt(~blocked)
        # in cells, with a 1e-9 cell margin so a radius of exactly k cells includes them
        blocked = dist_cells <= inflation_radius / grid.resolution + 1e-9
    cost[blocked] = math.inf
    return cost
