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

from gnt_slam.config import FrontierConfig, GapConfig, GntConfig, PlanningConfig
from gnt_slam.explore.base import Decision, DecisionContext
from gnt_slam.gaps.types import Side, TrackedGap
from gnt_slam.gnt import GapNavigationTree
from gnt_slam.planning.frontiers import choose_frontier, find_frontiers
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
    span_rad: float = math.pi / 2,
    n_rays: int = 24,
) -> float:
    """Share of the region a gap hides that the map has already observed.

    The hidden region is swept by rays from the tangent point, from the line of sight carried on
    past it to that line turned by ``span_rad`` towards the occluded side (the wedge of
    gnt.occluded_wedge_points). Each ray runs r_max past the tangent point (what the robot
    would see from there) and stops at its first wall cell, so space behind other walls (never
    observable through this gap) does not count as unseen. Sampling at half the grid resolution
    never skips a wall cell.
    """
    sight = tangent_xy - robot_xy[:2]
    dist_m = float(np.hypot(*sight))
    if dist_m < 1e-6:
        return 1.0
    turn = 1.0 if side == Side.L else -1.0
    angles = math.atan2(sight[1], sight[0]) + turn * span_rad * np.linspace(0.0, 1.0, n_rays)
    step_m = 0.5 * grid.resolution_m
    radii = np.arange(2.0 * grid.resolution_m, r_max_m, step_m)
    dirs = np.column_stack([np.cos(angles), np.sin(angles)])
    points = tangent_xy + radii[None, :, None] * dirs[:, None, :]  # (rays, samples, 2)
    flat = points.reshape(-1, 2)
    known = grid.known_mask(flat).reshape(points.shape[:2])
    wall = known & ~grid.free_mask(flat).reshape(points.shape[:2])
    region = np.cumsum(wall, axis=1) == 0
    return float(known[region].mean()) if region.any() else 1.0


class GntStrategy:
    """Gap Navigation Tree exploration behind the :class:`Strategy` interface."""

    name = "gnt"
    uses_gaps = True

    def __init__(
        self,
        gnt_config: GntConfig,
        gap_config: GapConfig,
        planning: PlanningConfig,
        robot_radius_m: float = 0.2,
        frontier_config: FrontierConfig | None = None,
        chase_timeout_steps: int = 300,
    ):
        self.tree = GapNavigationTree(gnt_config)
        self._gnt_config = gnt_config
        self._chase_timeout_steps = chase_timeout_steps
        self._frontier_config = frontier_config  # None: the pure tree, no fallback
        self.frontier_fallback_steps = 0
        self.unresolved_leaves = 0
        self._gap_config = gap_config
        self._planning = planning
        self._aside_m = robot_radius_m + planning.inflation_margin_m + planning.grid_resolution_m
        self.target: int | None = None
        self.skip: set[int] = set()
        self._skipped_xy: list[np.ndarray] = []  # where chases failed (ids change on split/merge)
        self._pushes: dict[int, int] = {}
        self._chase_start_step = 0
        self._goal_offset: np.ndarray | None = None  # chase viewpoint relative to the gap
        self._sighting_xy: dict[int, np.ndarray] = {}  # robot position when each gap was seen
        self._chase_starts_xy: list[np.ndarray] = []  # where each chase's gap was

    # --- map-aware primitives: what fraction of a gap's hidden wedge has the map seen? -----
    def _seen_fraction(self, ctx: DecisionContext):
        """The hidden region is judged from where the gap was last seen (for a gap the robot
        no longer sees, the current pose would sweep an unrelated wedge)."""
        robot_xy = ctx.T_map_robot[:2]
        r_max_m = self._gap_config.r_max_m

        def seen(gap: TrackedGap) -> float:
            from_xy = self._sighting_xy.get(gap.id, robot_xy)
            return hidden_region_seen_fraction(ctx.grid, gap.mean_xy, from_xy, gap.side, r_max_m)

        return seen

    def _occluded(self, ctx: DecisionContext):
        """A wall of the estimated map lies between the robot and the gap's tangent point."""
        robot_xy = ctx.T_map_robot[:2]
        step_m = 0.5 * ctx.grid.resolution_m

        def occluded(gap: TrackedGap) -> bool:
            ray = gap.mean_xy - robot_xy
            length_m = float(np.hypot(*ray)) - 2.0 * ctx.grid.resolution_m
            if length_m <= 0.0:
                return False
            t = np.arange(0.0, length_m, step_m)[:, None] / (length_m + 2 * ctx.grid.resolution_m)
            points = robot_xy + t * ray
            return bool((ctx.grid.known_mask(points) & ~ctx.grid.free_mask(points)).any())

        return occluded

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

    def _choosable(self, gap: TrackedGap, robot_xy: np.ndarray) -> bool:
        """Not a target: a gap the robot stands at (it is crossing it), one where a chase
        failed, or a place chased ``max_chases_per_place`` times already (gaps at a doorway
        flicker under new ids as the robot passes it; without this it could dither there)."""
        cfg = self._gnt_config
        if float(np.hypot(*(gap.mean_xy - robot_xy))) < cfg.min_target_distance_m:
            return False
        if self._near_skipped(gap):
            return False
        r = self._planning.blacklist_radius_m
        starts = sum(float(np.hypot(*(gap.mean_xy - xy))) < r for xy in self._chase_starts_xy)
        return starts < cfg.max_chases_per_place

    def _end_finished_chase(self, ctx: DecisionContext, gaps: dict[int, TrackedGap]) -> None:
        """A chase ends when its gap disappears or stops needing one; a failed one is skipped."""
        gap = gaps.get(self.target)
        if gap is None or not self._needs_chase(self.target):
            self.target = None
        elif ctx.nav_status in _FAILED:
            self._give_up(gap, "unreachable")
        elif ctx.step - self._chase_start_step > self._chase_timeout_steps:
            self._give_up(gap, "chased too long")
        elif ctx.nav_status == NavStatus.REACHED:
            # the viewpoint is reached but the gap is still there: look further round it
            self._pushes[self.target] = self._pushes.get(self.target, 0) + 1
            if self._goal_offset is not None:
                self._goal_offset = self._goal_offset * self._gnt_config.push_factor
            if self._pushes[self.target] > self._gnt_config.max_pushes:
                self._give_up(gap, "still there after looking round it")

    def _fallback(self, ctx: DecisionContext) -> Decision:
        """The tree has nothing left to chase. If the metric map still has a reachable
        frontier (space a missed gap event dropped from the tree), drive to it so the gaps
        behind it re-enter the tree (counted in ``frontier_fallback_steps``). Otherwise
        exploration is complete: every leaf is primitive, or the non-primitive leaves left
        are unreachable and no reachable unseen space borders the map (those leaves are
        counted in ``unresolved_leaves``)."""
        if self._frontier_config is not None:
            frontiers = find_frontiers(ctx.grid, ctx.dist_field(), self._frontier_config)
            frontier = choose_frontier(frontiers, self._frontier_config, ctx.is_blacklisted)
            if frontier is not None:
                self.frontier_fallback_steps += 1
                return Decision(np.asarray(frontier.goal_xy, float), target="frontier fallback")
        self.unresolved_leaves = len(self.tree.non_primitive_leaves()) + len(self.tree.orphans)
        complete = self.tree.is_complete() or self._frontier_config is not None
        return Decision(None, done=True, complete=complete)

    def decide(self, ctx: DecisionContext) -> Decision:
        # 1. update the tree with this step's gap events
        self.tree.apply(
            ctx.step,
            ctx.events,
            ctx.gaps,
            seen_fraction=self._seen_fraction(ctx),
            occluded=self._occluded(ctx),
        )
        for gap in ctx.gaps:
            self._sighting_xy[gap.id] = ctx.T_map_robot[:2].copy()
        gaps = {g.id: g for g in ctx.gaps}
        robot_xy = ctx.T_map_robot[:2]
        # 2. end the current chase if its gap disappeared (or the chase failed)
        if self.target is not None:
            self._end_finished_chase(ctx, gaps)
        # 3. choose the next non-primitive leaf by path cost
        if self.target is None:

            def cost(gap: TrackedGap) -> float:
                if not self._choosable(gap, robot_xy):
                    return math.inf
                return ctx.path_cost(self._viewpoint(gap, robot_xy))

            self.target = self.tree.next_target(cost, skip=frozenset(self.skip))
            self._chase_start_step = ctx.step
            self._goal_offset = None
            if self.target is not None:
                self._chase_starts_xy.append(gaps[self.target].mean_xy.copy())
            if self.target is None:
                if self.tree.applies < self._gnt_config.warmup_steps:
                    return Decision(None, target="waiting for gaps")
                return self._fallback(ctx)
        gap = gaps[self.target]
        return Decision(self._chase_goal(gap, robot_xy), target=f"gap {self.target}")
