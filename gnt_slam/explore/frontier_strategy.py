"""Frontier exploration after ROS explore_lite: go to the cheapest reachable frontier cluster."""

from __future__ import annotations

import numpy as np

from gnt_slam.config import FrontierConfig, PlanningConfig
from gnt_slam.explore.base import Decision, DecisionContext
from gnt_slam.planning.frontiers import choose_frontier, find_frontiers
from gnt_slam.planning.navigator import NavStatus

_FAILED = (NavStatus.UNREACHABLE, NavStatus.STUCK)


class FrontierStrategy:
    """explore_lite's loop: frontiers -> cost -> goal; failures blacklisted; done when none left."""

    name = "frontier"
    uses_gaps = False

    def __init__(self, config: FrontierConfig, planning: PlanningConfig):
        self._config = config
        self._planning = planning
        self.goal_xy: np.ndarray | None = None
        self._last_choice_step = -(10**9)

    def decide(self, ctx: DecisionContext) -> Decision:
        if ctx.nav_status in _FAILED:  # the navigator has blacklisted it
            self.goal_xy = None
        replan_due = ctx.step - self._last_choice_step >= self._config.reselect_every_steps
        if self.goal_xy is not None and ctx.nav_status != NavStatus.REACHED and not replan_due:
            return Decision(self.goal_xy, target="frontier")
        dist_field = ctx.dist_field()
        frontiers = find_frontiers(ctx.grid, dist_field, self._config)
        frontier = choose_frontier(frontiers, self._config, ctx.is_blacklisted)
        self._last_choice_step = ctx.step
        if frontier is None:
            self.goal_xy = None
            return Decision(None, done=True, complete=True)
        self.goal_xy = np.asarray(frontier.goal_xy, dtype=float)
        return Decision(self.goal_xy, target="frontier")
