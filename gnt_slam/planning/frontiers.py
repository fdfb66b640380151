"""Frontiers as in explore_lite (m-explore): unknown cells 8-adjacent to known free cells,
reachable from the robot, grouped into clusters of a minimum size; cost
``potential_scale * path_distance - gain_scale * size`` with the path distance from the
Dijkstra field (not the straight line)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from scipy import ndimage

from gnt_slam.config import FrontierConfig
from gnt_slam.planning.grid_layers import EIGHT_NEIGHBOURS
from gnt_slam.planning.occupancy import OccupancyGrid
from gnt_slam.planning.paths import DistanceField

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
    cells_reach_m: np.ndarray  # (n_cells,) path length to each cell's best neighbour (inf)
    cells_via_xy: np.ndarray  # (n_cells, 2) that neighbour: where to drive to see the cell

    def retarget(self, excluded: Callable[[np.ndarray], bool], cfg: FrontierConfig):
        """The same cluster with its goal moved off excluded places (a blacklisted or already
        reached goal): the nearest reachable cell whose goal is not excluded. None if every
        reachable cell's goal is excluded. A failure at one end of a long frontier does not
        discard the rest of it."""
        if not (excluded(self.goal_xy) or excluded(self.nearest_xy)):
            return self
        for k in np.argsort(self.cells_reach_m):
            if not np.isfinite(self.cells_reach_m[k]):
                break
            if excluded(self.cells_via_xy[k]) or excluded(self.cells_xy[k]):
                continue
            distance_m = float(self.cells_reach_m[k])
            return replace(self, nearest_xy=self.cells_xy[k], goal_xy=self.cells_via_xy[k],
                           distance_m=distance_m,
                           cost=float(cfg.potential_scale * distance_m
                                      - cfg.gain_scale * self.size_m))
        return None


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
    return unknown & ndimage.binary_dilation(grid.free, structure=EIGHT_NEIGHBOURS)


def find_frontiers(
    grid: OccupancyGrid, dist_field: DistanceField, frontier_config: FrontierConfig
) -> list[Frontier]:
    """Reachable frontier clusters of at least min_frontier_size_m, cheapest first.

    Clusters are formed from every frontier cell first; a cluster is reachable when any of its
    cells has a reachable 8-neighbour, and its size counts all its cells. (Dropping the
    unreachable cells first would cut a frontier along a wall, whose free neighbours lie in the
    inflation, into fragments below the minimum size, and end exploration early.)"""
    cand_rc = np.argwhere(frontier_mask(grid))
    if len(cand_rc) == 0:
        return []
    reach_m, via_rc = _reach_through_neighbours(grid, dist_field, cand_rc)
    mask = np.zeros(grid.shape, dtype=bool)
    mask[cand_rc[:, 0], cand_rc[:, 1]] = True
    labels, n_labels = ndimage.label(mask, structure=EIGHT_NEIGHBOURS)
    cell_label = labels[cand_rc[:, 0], cand_rc[:, 1]]
    counts = np.bincount(cell_label, minlength=n_labels + 1)
    reachable_labels = np.unique(cell_label[np.isfinite(reach_m)])
    res = grid.resolution_m
    big = reachable_labels[counts[reachable_labels] * res >= frontier_config.min_frontier_size_m]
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
    if cfg.goal_at_centroid:  # the reachable cluster cell nearest the centroid, reached
        d_m = np.hypot(*(cells_xy - centroid_xy).T)  # through its best neighbour
        pick = int(np.argmin(np.where(np.isfinite(lengths_m), d_m, np.inf)))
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
        cells_reach_m=lengths_m,
        cells_via_xy=grid.cell_to_world(via),
    )


def choose_frontier(
    frontiers: list[Frontier],
    frontier_config: FrontierConfig,
    is_blacklisted: Callable[[np.ndarray], bool],
) -> Frontier | None:
    """The cheapest frontier, its goal moved off blacklisted places; None = none left."""
    usable = [r for f in frontiers if (r := f.retarget(is_blacklisted, frontier_config))]
    if not usable:
        return None
    return min(usable, key=lambda f: f.cost)
