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
"""

from __future__ import annotations

import numpy as np

from gnt_slam.config import FrontierConfig
from gnt_slam.explore.base import DecisionContext
from gnt_slam.planning.frontiers import Frontier, find_frontiers
from gnt_slam.planning.navigator import NavStatus


class FrontierSearch:
    """next_frontier(ctx) -> the frontier to visit (explore_lite's choice), None = complete."""

    def __init__(self, config: FrontierConfig, radius_m: float):
        self.config = config
        self.radius_m = radius_m  # a frontier goal this close to a reached one is the same
        self.reached_xy: list[np.ndarray] = []
        self.given_up = 0  # reachable frontiers left, all blacklisted, at the last search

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
        frontiers = find_frontiers(ctx.grid, ctx.dist_field(), self.config)
        frontiers = [r for f in frontiers if (r := f.retarget(self._reached, self.config))]
        usable = [r for f in frontiers if (r := f.retarget(ctx.is_blacklisted, self.config))]
        if not usable and frontiers and ctx.forgive_blacklist():
            usable = [r for f in frontiers if (r := f.retarget(ctx.is_blacklisted, self.config))]
        self.given_up = 0 if usable else len(frontiers)
        return usable

    @property
    def complete(self) -> bool:
        """No frontier left at the last search (not merely none the navigator could reach)."""
        return self.given_up == 0
