"""Shortest paths on the traversable grid: scipy.sparse.csgraph Dijkstra over an 8-connected
cell graph whose edge cost grows near walls, path extraction and line-of-sight shortcutting.

One Dijkstra from the robot gives the distance field to every cell: path costs for target
choice (GNT gaps, frontiers) and predecessors for the path to any goal.
"""

from __future__ import annotations

import logging
from functools import cached_property

import numpy as np
from scipy import ndimage, sparse
from scipy.sparse.csgraph import dijkstra

from gnt_slam.config import PlanningConfig
from gnt_slam.planning.occupancy import OccupancyGrid

log = logging.getLogger(__name__)

# more cells than this are priced from the whole length field rather than path by path
FEW_CELLS = 8
_OFF_EDGE = 1e-6  # [cells] a goal this far inside its cell is off its edges
_NEIGHBOURS_RC = np.array([[-1, -1], [-1, 0], [-1, 1], [0, -1], [0, 1], [1, -1], [1, 0], [1, 1]])


def cost_factor(grid: OccupancyGrid, config: PlanningConfig,
                cells_rc: np.ndarray | None = None) -> np.ndarray:
    """Per-cell multiplier >= 1: 1 + wall_penalty at the inflation boundary, fading linearly
    to 1 at wall_penalty_distance_m beyond it, so paths keep a little away from walls; narrow
    passage cells (inside the inflation but clear of the lethal radius) add narrow_penalty, so
    a path squeezes through a tight doorway only when there is no comfortable way round
    (costmap_2d's inflation cost decaying outward from the inscribed radius, Marder-Eppstein
    et al., "The Office Marathon", ICRA 2010); cells where the bumper touched something add
    contact_penalty. With ``cells_rc`` (N, 2) only at those cells (N,)."""
    at = np.s_[:] if cells_rc is None else (cells_rc[:, 0], cells_rc[:, 1])
    clearance_m = grid.clearance_m[at]
    factor = np.ones(clearance_m.shape)
    if config.wall_penalty_distance_m > 0.0:
        excess_m = clearance_m - grid.inflation_m
        closeness = np.clip(1.0 - excess_m / config.wall_penalty_distance_m, 0.0, 1.0)
        factor += config.wall_penalty * closeness
    return (factor + config.narrow_penalty * grid.narrow[at]
            + config.contact_penalty * grid.contact[at])


class GridGraph:
    """8-connected graph over the traversable cells (compact node ids), CSR built directly:
    node i's edges are row i of an (N, 8) neighbour table, so no COO sort is needed.
    Edge weight = step length [m] x mean cost factor of the two cells."""

    def __init__(self, grid: OccupancyGrid, config: PlanningConfig):
        h, w = grid.shape
        self.shape = (h, w)
        rows, cols = np.divmod(np.flatnonzero(grid.traversable), w)  # argwhere's order
        self.cells_rc = np.column_stack([rows, cols])  # node id -> cell
        n = len(self.cells_rc)
        # node id of every cell of the grid padded by a one-cell border of -1 (flat)
        self._stride = w + 2
        self.node_of = np.full((h + 2) * (w + 2), -1, dtype=np.int32)
        flat = (self.cells_rc[:, 0] + 1) * self._stride + self.cells_rc[:, 1] + 1
        self.node_of[flat] = np.arange(n, dtype=np.int32)
        offsets = _NEIGHBOURS_RC[:, 0] * self._stride + _NEIGHBOURS_RC[:, 1]
        nb = self.node_of[flat[:, None] + offsets[None, :]]  # (N, 8)
        # a missing neighbour becomes a self-loop: harmless to Dijkstra, and every row keeps
        # exactly 8 entries, so the CSR arrays are the (N, 8) table itself
        own = np.broadcast_to(np.arange(n, dtype=np.int32)[:, None], nb.shape)
        np.copyto(nb, own, where=nb < 0)
        factor = cost_factor(grid, config, self.cells_rc)
        step_m = grid.resolution_m * np.hypot(*_NEIGHBOURS_RC.T)
        wt = factor[nb]  # in place: (step_m / 2) (f_i + f_j), one (N, 8) array
        wt += factor[:, None]
        wt *= step_m[None, :] * 0.5
        indptr = np.arange(0, 8 * n + 1, 8, dtype=np.int32)
        self.csr = sparse.csr_matrix((wt.ravel(), nb.ravel(), indptr), shape=(n, n))

    def node(self, cell_rc) -> int:
        return int(self.nodes(np.reshape(cell_rc, (1, 2)))[0])

    def nodes(self, cells_rc: np.ndarray) -> np.ndarray:
        """Node ids of cells [row, col] (N, 2); -1 where a cell is not traversable."""
        return self.node_of[(cells_rc[:, 0] + 1) * self._stride + cells_rc[:, 1] + 1]


def _tree_lengths_m(pred: np.ndarray, cells_rc: np.ndarray, resolution_m: float) -> np.ndarray:
    """Geometric length from the source along the shortest-path tree, by pointer jumping
    (log2(depth) vectorised passes over whole arrays): len[i] = step(i) + len[pred[i]]. The
    source and unreached nodes point to themselves with step 0, so no pass needs a mask."""
    n = len(pred)
    own = np.arange(n, dtype=np.int32)
    ptr = np.where(pred >= 0, pred, own).astype(np.int32)
    d_rc = cells_rc - cells_rc[ptr]
    length = np.where((d_rc != 0).all(axis=1), resolution_m * np.sqrt(2.0), resolution_m)
    length[ptr == own] = 0.0
    while True:
        up = ptr[ptr]
        length += length[ptr]  # the old lengths on the right: one doubling step
        if np.array_equal(up, ptr):
            return length
        ptr = up


class DistanceField:
    """Dijkstra from one start: cost and (lazily) path length [m] to every cell, inf where
    unreachable; predecessors give the path to any reached cell."""

    def __init__(self, grid: OccupancyGrid, config: PlanningConfig, start_xy: np.ndarray,
                 graph: GridGraph | None = None, limit: float = np.inf):
        self.grid = grid
        self.limit = float(limit)  # Dijkstra stops at this cost: cells beyond it read inf
        self.start_xy = np.asarray(start_xy, dtype=float).reshape(2)
        self.cost = np.full(grid.shape, np.inf)  # what Dijkstra minimised (wall penalty)
        sources_rc = escape_cells(grid, config, self.start_xy)
        self.start_rc = sources_rc[0] if len(sources_rc) else None
        self._graph = graph
        self._pred = np.zeros(0, dtype=np.int32)
        self._escape_m = np.zeros(0)  # per graph node: start -> the source it grew from [m]
        self._leads: dict[float, np.ndarray] = {}  # per lead_m: each node's lead node
        if self.start_rc is None:
            log.debug("no traversable cell within %.2f m of %s", config.escape_radius_m,
                      self.start_xy)
            return
        self._graph = graph = GridGraph(grid, config) if graph is None else graph
        nodes = np.array([graph.node(rc) for rc in sources_rc])
        cost, pred, source = dijkstra(graph.csr, directed=True, indices=nodes, min_only=True,
                                      return_predecessors=True, limit=self.limit)
        self._pred = pred.astype(np.int32)
        escape_m = np.zeros(graph.csr.shape[0])
        escape_m[nodes] = np.hypot(*(grid.cell_to_world(sources_rc) - start_xy).T)
        self._escape_m = np.where(source >= 0, escape_m[np.maximum(source, 0)], 0.0)
        self.cost[graph.cells_rc[:, 0], graph.cells_rc[:, 1]] = cost

    @cached_property
    def length_m(self) -> np.ndarray:
        """(H, W) geometric length [m] of the least-cost path to each cell (inf unreached)."""
        out = np.full(self.grid.shape, np.inf)
        if self.start_rc is None:
            return out
        cells_rc = self._graph.cells_rc
        reached = np.isfinite(self.cost[cells_rc[:, 0], cells_rc[:, 1]])
        out[cells_rc[reached, 0], cells_rc[reached, 1]] = self._node_length_m[reached]
        return out

    @cached_property
    def _node_length_m(self) -> np.ndarray:
        """Per graph node: the geometric length [m] from the start along the path tree."""
        return (_tree_lengths_m(self._pred, self._graph.cells_rc, self.grid.resolution_m)
                + self._escape_m)

    def headings(self, cells_rc: np.ndarray, lead_m: float) -> np.ndarray:
        """(N, 2) unit directions in which the paths to reached cells [row, col] (N, 2) leave
        the start: towards the path's last cell within ``lead_m`` of it along the path (the
        cell itself when nearer; zero when that cell is the start's own). All nodes' lead cells
        come from one pointer-jumping pass over the path tree (cached per ``lead_m``)."""
        cells_rc = np.asarray(cells_rc).reshape(-1, 2)
        out = np.zeros((len(cells_rc), 2))
        if self.start_rc is None or len(cells_rc) == 0:
            return out
        leads = self._leads
        if lead_m not in leads:
            n = len(self._pred)
            own = np.arange(n, dtype=np.int32)
            ptr = np.where((self._node_length_m > lead_m) & (self._pred >= 0), self._pred, own)
            while True:  # a node beyond lead_m points up its path until it is within it
                up = ptr[ptr]
                if np.array_equal(up, ptr):
                    break
                ptr = up
            leads[lead_m] = ptr
        nodes = self._graph.nodes(cells_rc)
        lead_xy = self.grid.cell_to_world(self._graph.cells_rc[leads[lead_m][nodes]])
        d_xy = lead_xy - self.start_xy
        norm = np.hypot(d_xy[:, 0], d_xy[:, 1])
        moving = norm > 1e-9
        out[moving] = d_xy[moving] / norm[moving, None]
        return out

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
        """The reachable cell [row, col] nearest goal_xy within radius_m (None if none); a
        comfortable cell is preferred to a narrow-passage one (a goal hugging a wall is where
        a robot dithers), unless only narrow cells are within half the radius."""
        cells, found = self.snap_goals(np.asarray(goal_xy, float).reshape(1, 2), radius_m)
        return cells[0] if found[0] else None

    def snap_goals(self, goals_xy: np.ndarray, radius_m: float
                   ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`snap_goal` of (N, 2) goals at once: their cells (N, 2) and which were found
        (N,); the square of cells round each goal is one (N, K) array, in the same order for
        every goal, so each goal's pick is the single goal's."""
        grid = self.grid
        goals_xy = np.asarray(goals_xy, float).reshape(-1, 2)
        # a goal inside a comfortable cell picks that cell: a point strictly inside a square
        # cell is nearer its centre than any other cell's (on an edge, a tie the square below
        # decides)
        own = grid.world_to_cell(goals_xy)
        inside = grid.in_bounds(own)
        rc = np.where(inside[:, None], own, 0)
        frac = (goals_xy - grid.origin_xy) / grid.resolution_m - own[:, ::-1]
        own_m = np.hypot(*(grid.cell_to_world(own) - goals_xy).T)  # as the square measures
        easy = (inside & np.isfinite(self.cost[rc[:, 0], rc[:, 1]])
                & ~grid.narrow[rc[:, 0], rc[:, 1]] & (frac > _OFF_EDGE).all(axis=1)
                & (own_m <= 0.5 * radius_m))
        cells, found = own.copy(), easy.copy()
        # else the nearest comfortable cell, all of which lie in the square of half the radius
        # (the same cells in the same order as in the whole square, so the same pick) ...
        hard = np.flatnonzero(~easy)
        half_n = int(np.ceil(0.5 * radius_m / grid.resolution_m)) + 1
        cells[hard], found[hard], comfortable = self._snap_in_square(
            goals_xy[hard], own[hard], radius_m, half_n)
        # ... and with none there, the nearest reachable cell in the square of the radius
        rest = hard[~comfortable]
        cells[rest], found[rest], _ = self._snap_in_square(
            goals_xy[rest], own[rest], radius_m, int(np.ceil(radius_m / grid.resolution_m)))
        return cells, found

    def _snap_in_square(self, goals_xy: np.ndarray, own_rc: np.ndarray, radius_m: float,
                        n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`snap_goals` by the square of cells of half-side ``n`` round each goal's own
        cell ``own_rc``: the cells, which were found, and which of them are comfortable."""
        grid = self.grid
        dr, dc = np.mgrid[-n:n + 1, -n:n + 1]
        offsets = np.column_stack([dr.ravel(), dc.ravel()])
        cells = own_rc[:, None, :] + offsets[None]  # (N, K, 2)
        flat = cells.reshape(-1, 2)
        inside = grid.in_bounds(flat)
        rc = np.where(inside[:, None], flat, 0)
        gap_m = np.hypot(*(grid.cell_to_world(flat) - np.repeat(goals_xy, len(offsets), 0)).T)
        ok = inside & np.isfinite(self.cost[rc[:, 0], rc[:, 1]]) & (gap_m <= radius_m + 1e-9)
        comfortable = ok & ~grid.narrow[rc[:, 0], rc[:, 1]] & (gap_m <= 0.5 * radius_m)
        shape = cells.shape[:2]
        ok, comfortable, gap_m = ok.reshape(shape), comfortable.reshape(shape), gap_m.reshape(shape)
        any_comfortable = comfortable.any(axis=1)
        pick = np.where(any_comfortable[:, None], comfortable, ok)
        best = np.argmin(np.where(pick, gap_m, np.inf), axis=1)
        return cells[np.arange(len(cells)), best], ok.any(axis=1), any_comfortable

    def lengths_to_cells(self, cells_rc: np.ndarray) -> np.ndarray:
        """(N,) path lengths [m] to cells [row, col] (N, 2): from the whole length field (one
        vectorised pass over the grid) for more than ``FEW_CELLS``, else by walking each path;
        the same lengths either way."""
        cells_rc = np.asarray(cells_rc).reshape(-1, 2)
        if len(cells_rc) > FEW_CELLS:
            return self.length_m[cells_rc[:, 0], cells_rc[:, 1]].copy()
        return np.array([self.length_to_cell(c) for c in cells_rc], dtype=float)

    def length_to_cell(self, cell_rc: np.ndarray) -> float:
        """Path length [m] to one cell: from the full field if computed, else by walking the
        path (cheap for a few targets)."""
        if "length_m" in self.__dict__ or not np.isfinite(self.cost[cell_rc[0], cell_rc[1]]):
            return float(self.length_m[cell_rc[0], cell_rc[1]])
        path_xy = self.path_to_cell(cell_rc)
        return float(np.hypot(*np.diff(path_xy, axis=0).T).sum())

    def path_to_cell(self, goal_rc: np.ndarray) -> np.ndarray:
        """(K, 2) map-frame path: start point, escape cell, ..., goal cell centre."""
        if not np.isfinite(self.cost[goal_rc[0], goal_rc[1]]):
            return np.zeros((0, 2))
        chain = [self._graph.node(goal_rc)]
        while self._pred[chain[-1]] >= 0:  # walk the predecessor tree (path cells only)
            chain.append(int(self._pred[chain[-1]]))
        cells = self._graph.cells_rc[chain[::-1]]
        return np.vstack([self.start_xy, self.grid.cell_to_world(cells)])


def escape_cells(grid: OccupancyGrid, config: PlanningConfig, start_xy: np.ndarray
                 ) -> np.ndarray:
    """(K, 2) cells the search starts from, nearest first: the start's cell if traversable;
    else every traversable cell within the escape radius that free (not occupied) cells join to
    the start. A robot inside the inflation (range noise, a tight doorway, chair legs) stands
    where the grid says it cannot, and the way out is any free stretch around it -- the nearest
    traversable cell alone can be a pocket walled off from the building."""
    cell = grid.world_to_cell(start_xy)[0]
    none = np.zeros((0, 2), dtype=int)
    if not grid.in_bounds(cell)[0]:
        return none
    if grid.traversable[cell[0], cell[1]]:
        return cell[None]
    n = int(np.ceil(config.escape_radius_m / grid.resolution_m)) + 1
    H, W = grid.shape
    r0, r1 = max(cell[0] - n, 0), min(cell[0] + n + 1, H)
    c0, c1 = max(cell[1] - n, 0), min(cell[1] + n + 1, W)
    rr, cc = np.mgrid[r0:r1, c0:c1]
    cells = np.column_stack([rr.ravel(), cc.ravel()])
    gap_m = np.hypot(*(grid.cell_to_world(cells) - start_xy).T).reshape(rr.shape)
    around = ~grid.occupied[r0:r1, c0:c1] & (gap_m <= config.escape_radius_m + grid.resolution_m)
    labels, _ = ndimage.label(around, structure=np.ones((3, 3), bool))
    mine = labels[cell[0] - r0, cell[1] - c0]
    if mine == 0:  # the start cell itself reads occupied: the nearest traversable cell
        near = grid.nearest_traversable_rc[:, cell[0], cell[1]]
        ok = near[0] >= 0 and np.hypot(*(grid.cell_to_world(near)[0] - start_xy)) <= (
            config.escape_radius_m + grid.resolution_m)
        return near[None] if ok else none
    pick = (labels == mine) & grid.traversable[r0:r1, c0:c1]
    order = np.argsort(gap_m[pick], kind="stable")
    return np.column_stack([rr[pick], cc[pick]])[order]


def _corner_indices(cells_xy: np.ndarray, resolution_m: float) -> np.ndarray:
    """Indices where an 8-connected cell path changes direction (plus both ends)."""
    steps = np.rint(np.diff(cells_xy, axis=0) / resolution_m).astype(np.int64)
    turns = np.nonzero((steps[1:] != steps[:-1]).any(axis=1))[0] + 1
    return np.unique(np.concatenate([[0], turns, [len(cells_xy) - 1]]))


def simplify_path(path_xy: np.ndarray, grid: OccupancyGrid, config: PlanningConfig) -> np.ndarray:
    """Greedy line-of-sight shortcutting over the path's corners. A shortcut must stay on
    traversable cells and keep at least the clearance the original path had over the part it
    replaces (up to the comfortable clearance), so shortcuts do not pull the path onto the
    inflation boundary. The first point (the robot, maybe inside the inflation) is kept."""
    if len(path_xy) <= 2:
        return path_xy
    cells_xy = path_xy[1:]
    corners = _corner_indices(cells_xy, grid.resolution_m)
    clear_cells = grid.clearance_at(cells_xy)
    vertices = cells_xy[corners]
    run_min = np.minimum.reduceat(clear_cells, corners)  # over each straight run
    arc_m = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(vertices, axis=0).T))])
    keep, i = [0], 0
    while i < len(vertices) - 1:
        i = _farthest_visible(vertices, run_min, clear_cells[corners], arc_m, i, grid, config)
        keep.append(i)
    return np.vstack([path_xy[:1], vertices[keep]])


def _farthest_visible(vertices, run_min, vertex_clear, arc_m, i, grid, config) -> int:
    """Largest j > i (within shortcut_max_m of arc) whose straight segment i -> j passes the
    clearance test, vectorised over every candidate j and every sample along it."""
    j_max = max(i + 1, int(np.searchsorted(arc_m, arc_m[i] + config.shortcut_max_m, "right")) - 1)
    ends = vertices[i + 1:j_max + 1]
    seg = ends - vertices[i]
    step_m = 0.5 * grid.resolution_m
    n = int(np.ceil(np.hypot(*seg.T).max() / step_m)) + 1
    samples = (vertices[i] + seg[:, None, :] * np.linspace(0.0, 1.0, n)[None, :, None]).reshape(
        -1, 2)
    seg_clear = grid.clearance_at(samples).reshape(len(ends), n)
    seg_trav = grid.traversable_mask(samples).reshape(len(ends), n)
    # clearance of the replaced part: its straight runs and the end vertex
    orig_min = np.minimum(np.minimum.accumulate(run_min[i:j_max]), vertex_clear[i + 1:j_max + 1])
    comfortable_m = grid.inflation_m + config.wall_penalty_distance_m
    need = np.minimum(orig_min, comfortable_m) - 0.5 * grid.resolution_m
    ok = seg_trav.all(axis=1) & (seg_clear.min(axis=1) >= need)
    ok[0] = True  # consecutive corners are joined by a straight run of path cells
    return i + 1 + int(np.nonzero(ok)[0].max())
