"""Frontiers as in explore_lite (m-explore): unknown cells 8-adjacent to known free cells,
reachable from the robot, grouped into clusters of a minimum size; cost
``potential_scale * path_distance - gain_scale * size`` with the path distance from the
Dijkstra field (not the straight line)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from gnt_slam.config import FrontierConfig
from gnt_slam.planning.occupancy import OccupancyGrid
from gnt_slam.planning.paths import DistanceField

_EIGHT = np.ones((3, 3), dtype=bool)
_NEIGHBOURS_RC = np.array([[dr, dc] for dr in (-1, 0, 1) for dc in (-1, 0, 1) if dr or dc])


@dataclass(frozen=True)
class Frontier:
    label: int
    n_cells: int
    size_m: float  # n_cells * resolution, as explore_lite measures it
    centroid_xy: np.ndarray
    nearest_xy: np.ndarray  # the frontier cell nearest the robot by path
    goal_xy: np.ndarray  # reachable (traversable) cell to drive to
    distance_m: float  # path length to goal_xy
    cost: float
    cells_xy: np.ndarray  # (n_cells, 2) frontier cell centres


def _reach_through_neighbours(grid: OccupancyGrid, field: DistanceField, cells_rc: np.ndarray):
    """For each cell: the path length of its best 8-neighbour and that neighbour's cell."""
    nb = cells_rc[:, None, :] + _NEIGHBOURS_RC[None, :, :]  # (F, 8, 2)
    h, w = grid.shape
    nb[..., 0] = np.clip(nb[..., 0], 0, h - 1)
    nb[..., 1] = np.clip(nb[..., 1], 0, w - 1)
    length_m = field.length_m[nb[..., 0], nb[..., 1]]  # (F, 8)
    best = np.argmin(length_m, axis=1)
    rows = np.arange(len(cells_rc))
    return length_m[rows, best], nb[rows, best]


def frontier_mask(grid: OccupancyGrid) -> np.ndarray:
    """Unknown cells with a known-free 8-neighbour."""
    unknown = grid.state == -1
    return unknown & ndimage.binary_dilation(grid.free, structure=_EIGHT)


def find_frontiers(
    grid: OccupancyGrid, dist_field: DistanceField, frontier_config: FrontierConfig
) -> list[Frontier]:
    """Reachable frontier clusters of at least min_frontier_size_m, cheapest first."""
    cand_rc = np.argwhere(frontier_mask(grid))
    if len(cand_rc) == 0:
        return []
    reach_m, via_rc = _reach_through_neighbours(grid, dist_field, cand_rc)
    reachable = np.isfinite(reach_m)
    cand_rc, reach_m, via_rc = cand_rc[reachable], reach_m[reachable], via_rc[reachable]
    mask = np.zeros(grid.shape, dtype=bool)
    mask[cand_rc[:, 0], cand_rc[:, 1]] = True
    labels, n_labels = ndimage.label(mask, structure=_EIGHT)
    cell_label = labels[cand_rc[:, 0], cand_rc[:, 1]]
    counts = np.bincount(cell_label, minlength=n_labels + 1)
    res = grid.resolution_m
    big = np.nonzero(counts * res >= frontier_config.min_frontier_size_m)[0]
    frontiers = [
        _cluster(grid, frontier_config, int(lab), cell_label == lab, cand_rc, reach_m, via_rc)
        for lab in big
        if lab > 0
    ]
    return sorted(frontiers, key=lambda f: f.cost)


def _cluster(grid, cfg: FrontierConfig, label, member, cand_rc, reach_m, via_rc) -> Frontier:
    cells_rc, lengths_m, via = cand_rc[member], reach_m[member], via_rc[member]
    cells_xy = grid.cell_to_world(cells_rc)
    centroid_xy = cells_xy.mean(axis=0)
    nearest = int(np.argmin(lengths_m))
    pick = nearest
    if cfg.goal_at_centroid:  # the cluster cell nearest the centroid, reached through its
        pick = int(np.argmin(np.hypot(*(cells_xy - centroid_xy).T)))  # best neighbour
    distance_m = float(lengths_m[pick])
    size_m = len(cells_rc) * grid.resolution_m
    cost = cfg.potential_scale * distance_m - cfg.gain_scale * size_m
    return Frontier(
        label=label,
        n_cells=len(cells_rc),
        size_m=size_m,
        centroid_xy=centroid_xy,
        nearest_xy=cells_xy[nearest],
        goal_xy=grid.cell_to_world(via[pick])[0],
        distance_m=distance_m,
        cost=float(cost),
        cells_xy=cells_xy,
    )


def choose_frontier(
    frontiers: list[Frontier],
    frontier_config: FrontierConfig,
    is_blacklisted: Callable[[np.ndarray], bool],
) -> Frontier | None:
    """The cheapest frontier whose goal (and nearest cell) is not blacklisted; None = done."""
    usable = [
        f for f in frontiers if not (is_blacklisted(f.goal_xy) or is_blacklisted(f.nearest_xy))
    ]
    if not usable:
        return None
    return min(usable, key=lambda f: f.cost)
