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

Nor is it complete when the planner reaches no frontier only because its own margins cut the
robot off: frontier clusters that the robot's body could reach through known free space (cells
clear of walls by the robot's radius, without the planner's narrow-passage margin) are space
the map connects it to (``cut_off`` counts them; the mission ends ``stuck``). On g4s_y2 (seed
2) frontier exploration drove into an office through a doorway whose SLAM walls then left it
narrower than the planner's lethal radius, found no reachable frontier in its 307-cell pocket
and called a run with half the building unseen complete.

Before it ends so, the robot tries its way through (:meth:`FrontierSearch.pinch`: a
traversable cell just beyond the pinch, each place once), planning with its own clearance
instead of the planner's margin -- Nav2's recovery behaviours shrink the costmap's inflation
the same way. Its live-scan safety check and bumper settle whether the opening is real: where
they stopped the robot during a try (the contact cells drawn meanwhile), the body is not
taken to fit any more, so a pinch the robot tried and could not pass no longer keeps the run
open; contacts from other times (a doorway grazed on the way) do not count. The cells the
robot drove through stay open whatever the contacts (a doorway it came in by).
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from gnt_slam.config import FrontierConfig
from gnt_slam.explore.base import Decision, DecisionContext
from gnt_slam.planning.frontiers import Frontier, find_frontiers, frontier_mask
from gnt_slam.planning.grid_layers import EIGHT_NEIGHBOURS
from gnt_slam.planning.navigator import NavStatus
from gnt_slam.planning.paths import DistanceField

# the navigator's statuses for a goal it has given up on (and blacklisted)
FAILED = (NavStatus.UNREACHABLE, NavStatus.STUCK)


class FrontierSearch:
    """next_frontier(ctx) -> the frontier to visit (explore_lite's choice), None = complete."""

    def __init__(self, config: FrontierConfig, radius_m: float, body_margin_m: float = 0.0):
        self.config = config
        self.radius_m = radius_m  # a frontier goal this close to a reached one is the same
        self.body_margin_m = body_margin_m  # the planner's lethal radius less the robot's
        self.reached_xy: list[np.ndarray] = []
        self.given_up = 0  # reachable frontiers left, all blacklisted, at the last search
        self.cut_off = 0  # frontiers the body could reach, none the planner: last search
        self.pinch_xy: np.ndarray | None = None  # where to try the body's way to them
        self.pinches_tried: list[np.ndarray] = []
        self._trying_xy: np.ndarray | None = None  # the try under way
        self._contacts_before_xy = np.zeros((0, 2))  # contact cells when it began
        self._stopped_xy = np.zeros((0, 2))  # contact cells drawn during tries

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

    def frontiers(self, ctx: DecisionContext) -> list[Frontier]:
        """The reachable frontiers, goals moved off reached and blacklisted places (after one
        more chance for the blacklisted ones when nothing else is left); [] = complete."""
        found = find_frontiers(ctx.grid, ctx.dist_field(), self.config)
        frontiers = [r for f in found if (r := f.retarget(self._reached, self.config))]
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
        reaches through known free space (clearance above the robot's radius, no contact):
        a pinch between the robot and the rest of its map narrower than the planner's
        margin. Sets ``pinch_xy``, where to try it."""
        fits = grid.free & (grid.clearance_m > grid.lethal_m - self.body_margin_m)
        body = (fits & ~self._cells_of(grid, self._stopped_xy)) | grid.traversable
        labels, _ = ndimage.label(body, structure=EIGHT_NEIGHBOURS)
        cell = grid.world_to_cell(np.asarray(T_map_robot, float)[:2].reshape(1, 2))[0]
        if not grid.in_bounds(cell[None])[0]:
            return 0
        near = grid.nearest_traversable_rc[:, cell[0], cell[1]]
        label = labels[cell[0], cell[1]] or (labels[near[0], near[1]] if near[0] >= 0 else 0)
        beyond = (labels == label) & grid.traversable & ~np.isfinite(field.cost)
        self.pinch_xy = None
        if label == 0 or not beyond.any():
            return 0
        edge = frontier_mask(grid)
        touching = edge & ndimage.binary_dilation(beyond, structure=EIGHT_NEIGHBOURS)
        clusters, n = ndimage.label(edge, structure=EIGHT_NEIGHBOURS)
        sizes_m = np.bincount(clusters.ravel(), minlength=n + 1) * grid.resolution_m
        hit = np.unique(clusters[touching])
        n_cut = int(np.sum(sizes_m[hit[hit > 0]] >= self.config.min_frontier_size_m))
        if n_cut:
            robot_xy = np.asarray(T_map_robot, float)[:2]
            self.pinch_xy = self._untried_nearest(grid, beyond, robot_xy)
        return n_cut

    def _untried_nearest(self, grid, beyond: np.ndarray, robot_xy: np.ndarray
                         ) -> np.ndarray | None:
        """The cell of ``beyond`` nearest the robot, in a component (8-neighbour) of it that
        holds no pinch tried before and not within ``radius_m`` of one: one try per place."""
        parts, _ = ndimage.label(beyond, structure=EIGHT_NEIGHBOURS)
        cells_rc = np.argwhere(beyond)
        cells_xy = grid.cell_to_world(cells_rc)
        if self.pinches_tried:
            tried_xy = np.array(self.pinches_tried)
            tried_rc = grid.world_to_cell(tried_xy)
            inside = grid.in_bounds(tried_rc)
            done = parts[tried_rc[inside, 0], tried_rc[inside, 1]]
            near = np.hypot(*(cells_xy[:, None, :] - tried_xy[None, :, :]).transpose(2, 0, 1))
            keep = (~np.isin(parts[cells_rc[:, 0], cells_rc[:, 1]], done[done > 0])
                    & (near > self.radius_m).all(axis=1))
            cells_xy = cells_xy[keep]
        if len(cells_xy) == 0:
            return None
        return cells_xy[np.argmin(np.hypot(*(cells_xy - robot_xy).T))].copy()

    def pinch(self, grid) -> Decision | None:
        """The try of the body's way through a pinch the planner's margin closes, when the
        last search (on ``grid``) found nothing else (once per place; None: no pinch, or all
        tried)."""
        if self.pinch_xy is None or not self.cut_off:
            return None
        self.pinches_tried.append(self.pinch_xy)
        self._trying_xy = self.pinch_xy
        self._contacts_before_xy = grid.cell_to_world(np.argwhere(grid.contact))
        return self._squeeze()

    def trying(self, ctx: DecisionContext) -> Decision | None:
        """The try under way, until the navigator reached its goal or gave it up; the
        contact cells drawn meanwhile (the live scan or the bumper stopped the robot) are
        where the body is no longer taken to fit."""
        if self._trying_xy is not None and ctx.nav_status in (NavStatus.REACHED, *FAILED):
            grid = ctx.grid
            new = grid.contact & ~self._cells_of(grid, self._contacts_before_xy)
            self._stopped_xy = np.vstack([self._stopped_xy, grid.cell_to_world(np.argwhere(new))])
            self._trying_xy = None
        return None if self._trying_xy is None else self._squeeze()

    @staticmethod
    def _cells_of(grid, xy: np.ndarray) -> np.ndarray:
        """Bool (H, W): the cells of ``grid`` holding the map-frame points (N, 2)."""
        mask = np.zeros(grid.shape, bool)
        cells = grid.world_to_cell(xy)
        cells = cells[grid.in_bounds(cells)]
        mask[cells[:, 0], cells[:, 1]] = True
        return mask

    def _squeeze(self) -> Decision:
        return Decision(self._trying_xy, target="through a pinch", squeeze=True)

    @property
    def complete(self) -> bool:
        """No frontier left at the last search (not merely none the navigator could reach,
        nor none its margins let it reach)."""
        return self.given_up == 0 and self.cut_off == 0
