"""GNT exploration (paper section III): chase a non-primitive leaf until its gap disappears.

The goal for a chased gap is a viewpoint just past its tangent point on the occluded side
(L/R), at a clearance from the wall. Path length from the planner's Dijkstra field is the
cost the tree uses to choose among candidates.
"""

from __future__ import annotations

import logging
import math

import networkx as nx
import numpy as np

from gnt_slam.config import GapConfig, GntConfig, PlanningConfig
from gnt_slam.explore.base import Decision, DecisionContext
from gnt_slam.gaps.types import Side, TrackedGap
from gnt_slam.gnt import GapNavigationTree, occluded_wedge_points
from gnt_slam.planning.navigator import NavStatus

log = logging.getLogger(__name__)

_FAILED = (NavStatus.UNREACHABLE, NavStatus.STUCK)


def gap_viewpoint(
    gap: TrackedGap, robot_xy: np.ndarray, along_m: float, aside_m: float
) -> np.ndarray:
    """A point past the tangent point, on the occluded side.

    u is the unit ray robot -> tangent point; n is u turned towards the occluded side
    (anticlockwise for L, clockwise for R: the hidden region lies behind the near surface).
    The viewpoint g + along u + aside n is round the corner (or through the doorway), where
    the hidden region comes into view.
    """
    ray = gap.mean_xy - robot_xy[:2]
    dist = float(np.hypot(*ray))
    if dist > 1e-6:
        u = ray / dist
    else:
        u = np.array([math.cos(gap.bearing_rad), math.sin(gap.bearing_rad)])
    sign = 1.0 if gap.side == Side.L else -1.0
    n = sign * np.array([-u[1], u[0]])
    return gap.mean_xy + along_m * u + aside_m * n


def hidden_region_seen_fraction(
    grid,
    tangent_xy: np.ndarray,
    robot_xy: np.ndarray,
    side: Side,
    r_max_m: float,
    spacing_m: float,
) -> float:
    """Share of the region a gap hides that the map has observed.

    Wedge points behind the tangent point (gnt.occluded_wedge_points) are kept only up to the
    first wall along each ray from the tangent point, so space behind other walls (never
    observable from here) does not count as unseen."""
    points = occluded_wedge_points(tangent_xy, robot_xy, side, r_max_m, spacing_m)
    if len(points) == 0:
        return 1.0
    offsets = points - tangent_xy
    radius = np.hypot(offsets[:, 0], offsets[:, 1])
    ray_id = np.round(np.arctan2(offsets[:, 1], offsets[:, 0]) / (spacing_m / r_max_m)).astype(int)
    blocked = grid.known_mask(points) & ~grid.free_mask(points) & (radius > 2 * spacing_m)
    # first wall radius per ray
    wall_r = np.full(ray_id.max() - ray_id.min() + 1, np.inf)
    np.minimum.at(wall_r, ray_id[blocked] - ray_id.min(), radius[blocked])
    inside = radius < wall_r[ray_id - ray_id.min()]
    return float(grid.known_mask(points[inside]).mean()) if inside.any() else 1.0


class GntStrategy:
    """Gap Navigation Tree exploration behind the :class:`Strategy` interface."""

    name = "gnt"
    uses_gaps = True
    CHASE_TIMEOUT_STEPS = 300  # 60 s at the default 0.2 s step: a chase that long has failed
    MAX_PUSHES = 3  # times the viewpoint is moved further round a gap that stays

    def __init__(
        self,
        gnt_config: GntConfig,
        gap_config: GapConfig,
        planning: PlanningConfig,
        robot_radius_m: float = 0.2,
    ):
        self.tree = GapNavigationTree(gnt_config)
        self._gnt_config = gnt_config
        self._gap_config = gap_config
        self._planning = planning
        self._aside_m = robot_radius_m + planning.inflation_margin_m + planning.grid_resolution_m
        self.target: int | None = None
        self.skip: set[int] = set()
        self._skipped_xy: list[np.ndarray] = []  # where chases failed (ids change on split/merge)
        self._pushes: dict[int, int] = {}
        self._chase_start_step = 0
        self._goal_offset: np.ndarray | None = None  # chase viewpoint relative to the gap

    # --- map-aware primitives: what fraction of a gap's hidden wedge has the map seen? -----
    def _seen_fraction(self, ctx: DecisionContext):
        robot_xy = ctx.T_map_robot[:2]
        r_max_m = self._gap_config.r_max_m
        spacing_m = self._gnt_config.wedge_spacing_m

        def seen(gap: TrackedGap) -> float:
            return hidden_region_seen_fraction(
                ctx.grid, gap.mean_xy, robot_xy, gap.side, r_max_m, spacing_m
            )

        return seen

    def _viewpoint(self, gap: TrackedGap, robot_xy: np.ndarray) -> np.ndarray:
        along_m = self._planning.viewpoint_offset_m * (1.0 + self._pushes.get(gap.id, 0))
        return gap_viewpoint(gap, robot_xy, along_m, self._aside_m)

    def _chase_goal(self, gap: TrackedGap, robot_xy: np.ndarray) -> np.ndarray:
        """The viewpoint is fixed relative to the tangent point when a chase starts (or is
        pushed further), so it follows the filtered gap but not the robot's own motion: near
        the corner the ray robot -> gap turns sideways and a re-derived viewpoint would swing."""
        if self._goal_offset is None:
            self._goal_offset = self._viewpoint(gap, robot_xy) - gap.mean_xy
        return gap.mean_xy + self._goal_offset

    def _needs_chase(self, gap_id: int) -> bool:
        """The gap is, or hides, a non-primitive leaf."""
        pending = set(self.tree.non_primitive_leaves())
        return gap_id in pending or bool(pending & nx.descendants(self.tree.graph, gap_id))

    def _give_up(self, gap: TrackedGap | None, why: str) -> None:
        log.info("gap %s %s; skipped", self.target, why)
        self.skip.add(self.target)
        if gap is not None:
            self._skipped_xy.append(gap.mean_xy.copy())
        self.target = None

    def _near_skipped(self, gap: TrackedGap) -> bool:
        r = self._planning.blacklist_radius_m
        return any(float(np.hypot(*(gap.mean_xy - xy))) < r for xy in self._skipped_xy)

    def _end_finished_chase(self, ctx: DecisionContext, gaps: dict[int, TrackedGap]) -> None:
        """A chase ends when its gap disappears or stops needing one; a failed one is skipped."""
        gap = gaps.get(self.target)
        if gap is None or not self._needs_chase(self.target):
            self.target = None
        elif ctx.nav_status in _FAILED:
            self._give_up(gap, "unreachable")
        elif ctx.step - self._chase_start_step > self.CHASE_TIMEOUT_STEPS:
            self._give_up(gap, "chased too long")
        elif ctx.nav_status == NavStatus.REACHED:
            # the viewpoint is reached but the gap is still there: look further round it
            self._pushes[self.target] = self._pushes.get(self.target, 0) + 1
            self._goal_offset = None
            if self._pushes[self.target] > self.MAX_PUSHES:
                self._give_up(gap, "still there after looking round it")

    def decide(self, ctx: DecisionContext) -> Decision:
        # 1. update the tree with this step's gap events
        self.tree.apply(ctx.step, ctx.events, ctx.gaps, seen_fraction=self._seen_fraction(ctx))
        gaps = {g.id: g for g in ctx.gaps}
        robot_xy = ctx.T_map_robot[:2]
        # 2. end the current chase if its gap disappeared (or the chase failed)
        if self.target is not None:
            self._end_finished_chase(ctx, gaps)
        # 3. choose the next non-primitive leaf by path cost
        if self.target is None:

            def cost(gap: TrackedGap) -> float:
                if self._near_skipped(gap):
                    return math.inf
                return ctx.path_cost(self._viewpoint(gap, robot_xy))

            self.target = self.tree.next_target(cost, skip=frozenset(self.skip))
            self._chase_start_step = ctx.step
            self._goal_offset = None
            if self.target is None:
                if self.tree.applies < self._gnt_config.warmup_steps:
                    return Decision(None, target="waiting for gaps")
                return Decision(None, done=True, complete=self.tree.is_complete())
        gap = gaps[self.target]
        return Decision(self._chase_goal(gap, robot_xy), target=f"gap {self.target}")
