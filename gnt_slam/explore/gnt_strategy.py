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


def gap_viewpoint(gap: TrackedGap, robot_xy: np.ndarray, offset_m: float) -> np.ndarray:
    """A point past the tangent point, on the occluded side.

    u is the unit ray robot -> tangent point; n is u turned towards the occluded side
    (anticlockwise for L, clockwise for R). The viewpoint g + offset (u + n) / sqrt(2) lies
    beside the corner, where the hidden region comes into view.
    """
    ray = gap.mean_xy - robot_xy[:2]
    dist = float(np.hypot(*ray))
    u = (
        ray / dist
        if dist > 1e-6
        else np.array([math.cos(gap.bearing_rad), math.sin(gap.bearing_rad)])
    )
    sign = 1.0 if gap.side == Side.L else -1.0
    n = sign * np.array([-u[1], u[0]])
    return gap.mean_xy + offset_m * (u + n) / math.sqrt(2.0)


class GntStrategy:
    """Gap Navigation Tree exploration behind the :class:`Strategy` interface."""

    name = "gnt"
    uses_gaps = True

    def __init__(self, gnt_config: GntConfig, gap_config: GapConfig, planning: PlanningConfig):
        self.tree = GapNavigationTree(gnt_config)
        self._gap_config = gap_config
        self._planning = planning
        self.target: int | None = None
        self.skip: set[int] = set()
        self._pushes: dict[int, int] = {}

    # --- map-aware primitives: what fraction of a gap's hidden wedge has the map seen? -----
    def _seen_fraction(self, ctx: DecisionContext):
        robot_xy = ctx.T_map_robot[:2]

        def seen(gap: TrackedGap) -> float:
            points = occluded_wedge_points(
                gap.mean_xy,
                robot_xy,
                gap.side,
                self._gap_config.r_max_m,
                spacing_m=2.0 * ctx.grid.resolution_m,
            )
            return float(ctx.grid.known_mask(points).mean()) if len(points) else 1.0

        return seen

    def _offset(self, gap_id: int) -> float:
        return self._planning.viewpoint_offset_m * (1.0 + self._pushes.get(gap_id, 0))

    def _needs_chase(self, gap_id: int) -> bool:
        """The gap is, or hides, a non-primitive leaf."""
        pending = set(self.tree.non_primitive_leaves())
        return gap_id in pending or bool(pending & nx.descendants(self.tree.graph, gap_id))

    def decide(self, ctx: DecisionContext) -> Decision:
        # 1. update the tree with this step's gap events
        self.tree.apply(ctx.step, ctx.events, ctx.gaps, seen_fraction=self._seen_fraction(ctx))
        gaps = {g.id: g for g in ctx.gaps}
        robot_xy = ctx.T_map_robot[:2]
        # 2. a chase ends when its gap disappears or stops needing one; a failed one is skipped
        if self.target is not None:
            if ctx.nav_status in _FAILED:
                log.info("gap %d unreachable; skipped", self.target)
                self.skip.add(self.target)
                self.target = None
            elif self.target not in gaps or not self._needs_chase(self.target):
                self.target = None
            elif ctx.nav_status == NavStatus.REACHED:
                # the viewpoint is reached but the gap is still there: look further round it
                self._pushes[self.target] = self._pushes.get(self.target, 0) + 1
                if self._pushes[self.target] > 3:
                    self.skip.add(self.target)
                    self.target = None
        # 3. choose the next non-primitive leaf by path cost
        if self.target is None:

            def cost(gap: TrackedGap) -> float:
                return ctx.path_cost(gap_viewpoint(gap, robot_xy, self._offset(gap.id)))

            self.target = self.tree.next_target(cost, skip=frozenset(self.skip))
            if self.target is None:
                return Decision(None, done=True, complete=self.tree.is_complete())
        gap = gaps[self.target]
        goal = gap_viewpoint(gap, robot_xy, self._offset(self.target))
        return Decision(goal, target=f"gap {self.target}")
