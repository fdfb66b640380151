"""Shortest paths on the traversable grid: scipy.sparse.csgraph Dijkstra over an 8-connected
cell graph whose edge cost grows near walls, path extraction and line-of-sight shortcutting.

One Dijkstra from the robot gives the distance field to every cell: path costs for target
choice (GNT gaps, frontiers) and predecessors for the path to any goal.
"""

from __future__ import annotations

import logging

import numpy as np
from scipy import sparse
from scipy.sparse.csgraph import dijkstra

from gnt_slam.config import PlanningConfig
from gnt_slam.planning.occupancy import OccupancyGrid

log = logging.getLogger(__name__)

# half of the 8-neighbourhood; the graph gets both directions of each edge
_OFFSETS_RC = np.array([[0, 1], [1, 0], [1, 1], [1, -1]])


def cost_factor(grid: OccupancyGrid, config: PlanningConfig) -> np.ndarray:
    """Per-cell multiplier >= 1: 1 + wall_penalty at the inflation boundary, fading linearly
    to 1 at wall_penalty_distance_m beyond it, so paths keep a little away from walls."""
    if config.wall_penalty_distance_m <= 0.0:
        return np.ones(grid.shape)
    excess_m = grid.clearance_m - grid.inflation_m
    closeness = np.clip(1.0 - excess_m / config.wall_penalty_distance_m, 0.0, 1.0)
    return 1.0 + config.wall_penalty * closeness


def grid_graph(grid: OccupancyGrid, config: PlanningConfig) -> sparse.csr_matrix:
    """Directed CSR graph over flat cell indices; edges join 8-adjacent traversable cells,
    weight = step length [m] x mean cost factor of the two cells."""
    h, w = grid.shape
    trav = grid.traversable
    factor = cost_factor(grid, config)
    rows, cols = np.nonzero(trav)
    src_all, dst_all, wt_all = [], [], []
    for dr, dc in _OFFSETS_RC:
        r2, c2 = rows + dr, cols + dc
        ok = (r2 < h) & (c2 >= 0) & (c2 < w)
        r1, c1, r2, c2 = rows[ok], cols[ok], r2[ok], c2[ok]
        ok = trav[r2, c2]
        r1, c1, r2, c2 = r1[ok], c1[ok], r2[ok], c2[ok]
        step_m = grid.resolution_m * np.hypot(dr, dc)
        wt = step_m * 0.5 * (factor[r1, c1] + factor[r2, c2])
        a, b = r1 * w + c1, r2 * w + c2
        src_all += [a, b]
        dst_all += [b, a]
        wt_all += [wt, wt]
    src, dst, wt = np.concatenate(src_all), np.concatenate(dst_all), np.concatenate(wt_all)
    return sparse.csr_matrix((wt, (src, dst)), shape=(h * w, h * w))


def _tree_lengths_m(pred: np.ndarray, w: int, resolution_m: float) -> np.ndarray:
    """Geometric length from the source along the shortest-path tree, by pointer jumping
    (log2(depth) vectorised passes): len[i] = step(i) + len[pred[i]]."""
    has_pred = pred >= 0
    idx = np.nonzero(has_pred)[0]
    step = np.zeros(len(pred))
    parent = pred[idx]
    dr = np.abs(idx // w - parent // w)
    dc = np.abs(idx % w - parent % w)
    step[idx] = resolution_m * np.hypot(dr, dc)
    ptr = np.where(has_pred, pred, -1)
    while True:
        active = np.nonzero(ptr >= 0)[0]
        if len(active) == 0:
            return step
        up = ptr[active]
        step[active] += step[up]
        ptr[active] = ptr[up]


class DistanceField:
    """Dijkstra from one start: path length [m] to every cell (inf if unreachable)."""

    def __init__(self, grid: OccupancyGrid, config: PlanningConfig, start_xy: np.ndarray,
                 graph: sparse.csr_matrix | None = None):
        self.grid = grid
        self.start_xy = np.asarray(start_xy, dtype=float).reshape(2)
        h, w = grid.shape
        self.length_m = np.full(grid.shape, np.inf)
        self.cost = np.full(grid.shape, np.inf)
        self._pred = np.full(h * w, -9999, dtype=np.int64)
        self.start_rc = _escape_cell(grid, config, self.start_xy)
        if self.start_rc is None:
            log.debug("no traversable cell within %.2f m of %s", config.escape_radius_m,
                      self.start_xy)
            return
        graph = grid_graph(grid, config) if graph is None else graph
        source = int(self.start_rc[0] * w + self.start_rc[1])
        cost, pred = dijkstra(graph, directed=True, indices=source, return_predecessors=True)
        self._pred = pred.astype(np.int64)
        escape_m = float(np.hypot(*(grid.cell_to_world(self.start_rc)[0] - self.start_xy)))
        lengths = _tree_lengths_m(self._pred, w, grid.resolution_m) + escape_m
        lengths[~np.isfinite(cost)] = np.inf
        self.cost = cost.reshape(grid.shape)
        self.length_m = lengths.reshape(grid.shape)

    @property
    def valid(self) -> bool:
        return self.start_rc is not None

    def at(self, points_xy: np.ndarray) -> np.ndarray:
        """Path length [m] to the cells of (N, 2) points; inf if unreachable or off the grid."""
        cells = self.grid.world_to_cell(points_xy)
        inside = self.grid.in_bounds(cells)
        out = np.full(len(cells), np.inf)
        out[inside] = self.length_m[cells[inside, 0], cells[inside, 1]]
        return out

    def snap_goal(self, goal_xy: np.ndarray, radius_m: float) -> np.ndarray | None:
        """The reachable cell [row, col] nearest goal_xy within radius_m (None if none)."""
        grid = self.grid
        n = int(np.ceil(radius_m / grid.resolution_m))
        centre = grid.world_to_cell(goal_xy)[0]
        dr, dc = np.mgrid[-n:n + 1, -n:n + 1]
        cells = np.column_stack([dr.ravel(), dc.ravel()]) + centre
        cells = cells[grid.in_bounds(cells)]
        if len(cells) == 0:
            return None
        gap_m = np.hypot(*(grid.cell_to_world(cells) - np.asarray(goal_xy)).T)
        ok = np.isfinite(self.length_m[cells[:, 0], cells[:, 1]]) & (gap_m <= radius_m + 1e-9)
        if not ok.any():
            return None
        return cells[ok][np.argmin(gap_m[ok])]

    def path_to_cell(self, goal_rc: np.ndarray) -> np.ndarray:
        """(K, 2) map-frame path: start point, escape cell, ..., goal cell centre."""
        w = self.grid.shape[1]
        node = int(goal_rc[0] * w + goal_rc[1])
        if not np.isfinite(self.length_m.flat[node]):
            return np.zeros((0, 2))
        chain = [node]
        while self._pred[node] >= 0:  # walk the predecessor tree (path cells only)
            node = int(self._pred[node])
            chain.append(node)
        flat = np.array(chain[::-1])
        cells = np.column_stack([flat // w, flat % w])
        return np.vstack([self.start_xy, self.grid.cell_to_world(cells)])


def _escape_cell(grid: OccupancyGrid, config: PlanningConfig, start_xy: np.ndarray):
    """The start's cell if traversable, else the nearest traversable cell within the escape
    radius (the robot may sit slightly inside the inflation)."""
    cell = grid.world_to_cell(start_xy)[0]
    if not grid.in_bounds(cell)[0]:
        return None
    if grid.traversable[cell[0], cell[1]]:
        return cell
    near = grid.nearest_traversable_rc[:, cell[0], cell[1]]
    if near[0] < 0:
        return None
    gap_m = np.hypot(*(grid.cell_to_world(near)[0] - start_xy))
    return near if gap_m <= config.escape_radius_m + grid.resolution_m else None


def simplify_path(path_xy: np.ndarray, grid: OccupancyGrid, config: PlanningConfig) -> np.ndarray:
    """Greedy line-of-sight shortcutting. A shortcut must stay on traversable cells and keep at
    least the clearance the original path had over the part it replaces (up to the comfortable
    clearance), so shortcuts do not pull the path onto the inflation boundary. The first
    point (the robot, possibly inside the inflation) is kept as is."""
    if len(path_xy) <= 2:
        return path_xy
    clear_m = grid.clearance_at(path_xy)
    comfortable_m = grid.inflation_m + config.wall_penalty_distance_m
    step_m = 0.5 * grid.resolution_m
    keep = [0, 1]
    i = 1
    while i < len(path_xy) - 1:
        j = _farthest_visible(path_xy, clear_m, i, grid, comfortable_m, step_m)
        keep.append(j)
        i = j
    return path_xy[keep]


def _farthest_visible(path_xy, clear_m, i, grid, comfortable_m, step_m) -> int:
    """Largest j > i whose straight segment i -> j passes the clearance test (vectorised over
    every candidate j and every sample along it)."""
    ends = path_xy[i + 1:]
    seg = ends - path_xy[i]
    n = int(np.ceil(np.hypot(*seg.T).max() / step_m)) + 1
    frac = np.linspace(0.0, 1.0, n)
    samples = path_xy[i] + seg[:, None, :] * frac[None, :, None]  # (J, n, 2)
    seg_clear = grid.clearance_at(samples.reshape(-1, 2)).reshape(len(ends), n)
    seg_trav = grid.traversable_mask(samples.reshape(-1, 2)).reshape(len(ends), n)
    orig_min = np.minimum.accumulate(clear_m[i + 1:])
    need = np.minimum(np.minimum(orig_min, clear_m[i]), comfortable_m) - 0.5 * grid.resolution_m
    ok = seg_trav.all(axis=1) & (seg_clear.min(axis=1) >= need)
    ok[0] = True  # neighbouring path cells are always connected
    return i + 1 + int(np.nonzero(ok)[0].max())
