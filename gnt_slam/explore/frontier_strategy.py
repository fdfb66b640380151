"""Frontier exploration after ROS explore_lite: go to the cheapest reachable frontier cluster."""

from __future__ import annotations

import numpy as np

from gnt_slam.config import FrontierConfig, PlanningConfig
from gnt_slam.explore.base import Decision, DecisionContext
from gnt_slam.explore.completion import FrontierSearch
from gnt_slam.planning.navigator import NavStatus

_FAILED = (NavStatus.UNREACHABLE, NavStatus.STUCK)


class FrontierStrategy:
    """explore_lite's loop: frontiers -> cost -> goal; failures blacklisted; done when none left
        (explore.completion: after one more chance for the blacklisted ones)."""

    name = "frontier"
    uses_gaps = False

    def __init__(self, config: FrontierConfig, planning: PlanningConfig):
        self._config = config
        self._planning = planning
        self.goal_xy: np.ndarray | None = None
        self._last_choice_step = -(10**9)
        self.search = FrontierSearch(config, planning.blacklist_radius_m,
                                     planning.narrow_passage_margin_m)

    def decide(self, ctx: DecisionContext) -> Decision:
        self.search.note_status(ctx.nav_status, self.goal_xy)
        if ctx.nav_status in _FAILED:  # the navigator has blacklisted it
            self.goal_xy = None
        replan_due = ctx.step - self._last_choice_step >= self._config.reselect_every_steps
        if self.goal_xy is not None and ctx.nav_status != NavStatus.REACHED and not replan_due:
            return Decision(self.goal_xy, target="frontier")
        frontier = self.search.next_frontier(ctx)
        self._last_choice_step = ctx.step
        if frontier is None:
            self.goal_xy = None
            return Decision(None, done=True, complete=self.search.complete)
        self.goal_xy = np.asarray(frontier.goal_xy, dtype=float)
        return Decision(self.goal_xy, target="frontier")
