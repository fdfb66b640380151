"""The completion test both strategies share: exploration is complete when the robot's map has
no reachable frontier left (no known-free cell it can reach borders space the map has not seen).

GNT reaches it through its tree (every leaf closed by the map or by the tree), frontier
exploration directly; either way the last word is the map's, not a step cap. Two rules keep
the test honest on real maps:

- a frontier the robot stood at without clearing it is unobservable (the unknown inside of a
  thick wall behind a gap in its surface, glass): it is not chosen again;
- a frontier whose goal the navigator gave up on (blacklisted after a failure, explore_lite's
  rule) is given one more chance once nothing else is left: failures are often transient (a
  doorway seen narrow from afar, SLAM noise), and a permanent blacklist ends a run with rooms
  unseen. A place that fails again stays blacklisted, so this ends.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from gnt_slam.config import FrontierConfig
from gnt_slam.explore.base import DecisionContext
from gnt_slam.planning.frontiers import Frontier, choose_frontier, find_frontiers
from gnt_slam.planning.navigator import NavStatus


class FrontierSearch:
    """next_frontier(ctx) -> the frontier to visit (explore_lite's choice), None = complete."""

    def __init__(self, config: FrontierConfig, radius_m: float, min_unknown_m2: float = 0.0):
        self.config = config
        self.radius_m = radius_m  # a frontier goal this close to a reached one is the same
        self.min_unknown_m2 = min_unknown_m2  # GNT: a frontier must border this much unknown
        self.reached_xy: list[np.ndarray] = []

    def note_status(self, status: NavStatus, goal_xy: np.ndarray | None) -> None:
        """Call once a step with the navigator's status for the goal that was being driven to."""
        if status == NavStatus.REACHED and goal_xy is not None:
            self.reached_xy.append(np.asarray(goal_xy, dtype=float)[:2].copy())

    def _reached(self, xy: np.ndarray) -> bool:
        if not self.reached_xy:
            return False
        d = np.hypot(*(np.array(self.reached_xy) - np.asarray(xy, dtype=float)[:2]).T)
        return bool((d <= self.radius_m).any())

    def next_frontier(self, ctx: DecisionContext) -> Frontier | None:
        frontiers = find_frontiers(ctx.grid, ctx.dist_field(), self.config)
        frontiers = [r for f in frontiers if (r := f.retarget(self._reached, self.config))]
        if self.min_unknown_m2 > 0.0:
            frontiers = [f for f in frontiers
                         if unknown_behind_m2(ctx.grid, f) >= self.min_unknown_m2]
        frontier = choose_frontier(frontiers, self.config, ctx.is_blacklisted)
        if frontier is None and frontiers and ctx.forgive_blacklist():
            frontier = choose_frontier(frontiers, self.config, ctx.is_blacklisted)
        return frontier


PROBE_M = 1.0  # how far beyond a frontier its unknown space is measured


def unknown_behind_m2(grid, frontier: Frontier) -> float:
    """Reachable unknown area (OccupancyGrid.unseen_reachable) within PROBE_M of a frontier's
    cells, in a local window: the inside of a thick wall showing through a gap in its surface
    borders none of it, unexplored space beyond a doorway borders metres of it."""
    res = grid.resolution_m
    pad = int(np.ceil(PROBE_M / res))
    rc = grid.world_to_cell(frontier.cells_xy)
    lo = np.maximum(rc.min(axis=0) - pad, 0)
    hi = np.minimum(rc.max(axis=0) + pad + 1, grid.shape)
    window = np.ones(tuple(hi - lo), dtype=bool)
    window[rc[:, 0] - lo[0], rc[:, 1] - lo[1]] = False
    near = ndimage.distance_transform_edt(window) * res <= PROBE_M
    unseen = grid.unseen_reachable(grid.open_label_at(frontier.goal_xy))
    return float(np.count_nonzero(near & unseen[lo[0]:hi[0], lo[1]:hi[1]])) * res * res
