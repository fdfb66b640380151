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

If it ends that way -- reachable frontiers left in the map and the navigator has given up on
every one -- the run is not complete: the robot could not get where its map says it can go
(``given_up`` counts them, and the mission ends ``stuck``, not ``complete``).

Frontier clusters that the robot's body could reach through known free space (cells clear of
walls by the robot's radius, without the planner's narrow-passage margin) but the planner
cannot are reported (``cut_off``, ``frontiers_cut_off`` in metrics.json), not a reason to go
on: they are openings the map draws narrower than the planner's margin, which the robot has
never driven through. The case that made them count (before 14f1c42 the run ended ``stuck``) --
on g4s_y2 (seed 2) frontier exploration drove into an office through a doorway whose SLAM
walls then left it narrower than the planner's lethal radius, found no reachable frontier in
its 307-cell pocket and called a run with half the building unseen complete -- is now met
where it arises: the cells the robot's centre drove through stay traversable
(``planning.grid_builder``), so the way in is a way out. Trying such pinches with the robot's own
radius (Nav2's shrunk-inflation recovery) was measured and dropped: on g4s_y2 the robot made
8-22 tries a run, drove up to twice the path, and two runs touched walls for 40 steps.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy import ndimage

from gnt_slam.config import FrontierConfig
from gnt_slam.explore.base import DecisionContext
from gnt_slam.planning.frontiers import Frontier, find_frontiers, frontier_mask
from gnt_slam.planning.grid_layers import EIGHT_NEIGHBOURS
from gnt_slam.planning.navigator import NavStatus
from gnt_slam.planning.paths import DistanceField


class FrontierSearch:
    """next_frontier(ctx) -> the frontier to visit (explore_lite's choice), None = complete."""

    def __init__(self, config: FrontierConfig, radius_m: float, body_margin_m: float = 0.0):
        self.config = config
        self.radius_m = radius_m  # a frontier goal this close to a reached one is the same
        self.body_margin_m = body_margin_m  # the planner's lethal radius less the robot's
        self.reached_xy: list[np.ndarray] = []
        self.given_up = 0  # reachable frontiers left, all blacklisted, at the last search
        self.cut_off = 0  # frontiers the body could reach, none the planner: last search
        self.hiding_nothing = 0  # frontiers ``worth`` rejected at the last search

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
        usable = self.frontiers(ctx)
        return min(usable, key=lambda f: f.cost) if usable else None

    def frontiers(self, ctx: DecisionContext,
                  worth: Callable[[Frontier], bool] | None = None) -> list[Frontier]:
        """The reachable frontiers, goals moved off reached and blacklisted places (after one
        more chance for the blacklisted ones when nothing else is left); [] = complete.
        ``worth``: a frontier it rejects hides nothing a visit could see (GNT's test of what a
        frontier hides, ``explore.frontier_targets``): it is closed by the map, neither a
        target nor, blacklisted, a reason to call the run stuck (``hiding_nothing``)."""
        found = find_frontiers(ctx.grid, ctx.dist_field(), self.config)
        frontiers = [r for f in found if (r := f.retarget(self._reached, self.config))]
        if worth is not None:
            kept = [f for f in frontiers if worth(f)]
            self.hiding_nothing = len(frontiers) - len(kept)
            frontiers = kept
        usable = [r for f in frontiers if (r := f.retarget(ctx.is_blacklisted, self.config))]
        if not usable and frontiers and ctx.forgive_blacklist():
            usable = [r for f in frontiers if (r := f.retarget(ctx.is_blacklisted, self.config))]
        self.given_up = 0 if usable else len(frontiers)
        if not frontiers:
            self.cut_off = self._cut_off(ctx.grid, ctx.T_map_robot, ctx.dist_field())
        else:
            self.cut_off = 0
        return usable

    def _cut_off(self, grid, T_map_robot: np.ndarray, field: DistanceField) -> int:
        """Frontier clusters (at least the minimum size) bordering space the planner could
        drive in (traversable) but does not reach from the robot, which the robot's body
        reaches through known free space (clearance above the robot's radius): a pinch
        between the robot and the rest of its map narrower than the planner's margin."""
        fits = grid.free & (grid.clearance_m > grid.lethal_m - self.body_margin_m)
        body = fits | grid.traversable  # driven cells are traversable whatever their clearance
        labels, _ = ndimage.label(body, structure=EIGHT_NEIGHBOURS)
        cell = grid.world_to_cell(np.asarray(T_map_robot, float)[:2].reshape(1, 2))[0]
        if not grid.in_bounds(cell[None])[0]:
            return 0
        near = grid.nearest_traversable_rc[:, cell[0], cell[1]]
        label = labels[cell[0], cell[1]] or (labels[near[0], near[1]] if near[0] >= 0 else 0)
        beyond = (labels == label) & grid.traversable & ~np.isfinite(field.cost)
        if label == 0 or not beyond.any():
            return 0
        edge = frontier_mask(grid)
        touching = edge & ndimage.binary_dilation(beyond, structure=EIGHT_NEIGHBOURS)
        clusters, n = ndimage.label(edge, structure=EIGHT_NEIGHBOURS)
        sizes_m = np.bincount(clusters.ravel(), minlength=n + 1) * grid.resolution_m
        hit = np.unique(clusters[touching])
        return int(np.sum(sizes_m[hit[hit > 0]] >= self.config.min_frontier_size_m))

    @property
    def complete(self) -> bool:
        """No frontier left at the last search that the planner reaches (not merely none the
        navigator could reach: ``given_up``); ``cut_off`` ones are reported, not counted."""
        return self.given_up == 0
