"""GNT exploration (paper section III): chase a non-primitive leaf until its gap disappears.

One decision, beside the paper's loop:

1. the tracker's events update the tree; leaves whose hidden region the map has seen, or that
   hide almost no unseen area, are closed by the map (``explore.hidden``);
2. the chase in progress ends when its leaf is closed (its gap disappeared: closed by the
   tree; or the map saw its hidden space), and fails when the navigator gives up, the chase
   times out, or the gap is still there after looking round it ``max_pushes`` times
   (``explore.places`` remembers where);
3. the next leaf is chosen by the chase policy (``explore.chase``: utility, depth-first, tour,
   hysteresis), re-planned on tree events that may bring a better target or touch the chase,
   else with the next map (:meth:`GntStrategy._events_due`);
4. the reachable frontiers of the map compete with the leaves as targets
   (``explore.frontier_targets``: space no tracked gap hides, worth the unseen area behind
   them, and closed by the map, as a leaf is, when that is under the leaves' floor); with
   ``gnt.chase.frontiers`` off they are visited only once the tree has nothing to chase.
   With no leaf and no frontier left, exploration is complete
   (``explore.completion``).

With map-aware primitives every open leaf is a candidate, in sight or not. The paper's robot
has no map: to reach a leaf hidden under a merged gap it chases that gap until it splits (as
the classic tree here still does). Here the metric map knows where
the leaf was last seen (Murphy & Newman's point: the incomplete map resolves what the tree
alone cannot), so the robot drives to the leaf's own viewpoint; the merged gap it would chase
may lie elsewhere entirely when the merge was missed (a leaf re-homed under the gap nearest in
bearing, ``gnt.hiding``) and never split to show the leaf.

The goal for a chased leaf is a viewpoint just past its tangent point on the occluded side
(L/R), at a clearance from the wall: of the gap in sight, or of the leaf's last sighting.
"""

from __future__ import annotations

import logging

import networkx as nx
import numpy as np

from gnt_slam.config import FrontierConfig, GapConfig, GntConfig, PlanningConfig
from gnt_slam.explore.base import Decision, DecisionContext
from gnt_slam.explore.chase import Candidate, Chase, ChasePolicy
from gnt_slam.explore.completion import FrontierSearch
from gnt_slam.explore.frontier_targets import frontier_gain_m2
from gnt_slam.explore.hidden import SpaceBehind
from gnt_slam.explore.hidden_judge import HiddenRegionJudge
from gnt_slam.explore.places import PlaceMemory
from gnt_slam.explore.rooms import RoomsOfGrid
from gnt_slam.explore.viewpoint import gap_viewpoint
from gnt_slam.gaps.types import EventKind, TrackedGap
from gnt_slam.gnt import GapNavigationTree
from gnt_slam.planning.frontiers import Frontier
from gnt_slam.planning.navigator import NavStatus

log = logging.getLogger(__name__)

_NEW_TARGETS = (EventKind.APPEAR, EventKind.SPLIT)  # events that may bring a better target
_FAILED = (NavStatus.UNREACHABLE, NavStatus.STUCK)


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
        self.config = gnt_config
        self.tree = GapNavigationTree(gnt_config)
        self.judge = HiddenRegionJudge(gap_config.r_max_m, gnt_config.chase.min_hidden_area_m2,
                                       gnt_config.chase.shadow)
        self.policy = ChasePolicy(gnt_config.chase, planning.viewpoint_offset_m)
        self.places = PlaceMemory(planning.blacklist_radius_m, gnt_config.max_chases_per_place)
        # the fallback is frontier exploration's own search, so both strategies end by the
        # same completion test -- None: the pure tree
        self.search = (FrontierSearch(frontier_config, planning.blacklist_radius_m,
                                      planning.narrow_passage_margin_m)
                       if frontier_config is not None else None)
        self.chase = Chase()
        self._planning = planning
        self._timeout_steps = chase_timeout_steps
        self._aside_m = robot_radius_m + planning.inflation_margin_m + planning.grid_resolution_m
        self._sighting_xy: dict[int, np.ndarray] = {}  # robot position when each gap was seen
        self._branch: set[int] = set()  # gaps descending from the chase in progress
        self._r_max_m = gap_config.r_max_m
        self._frontier_goal: np.ndarray | None = None  # the frontier being driven to
        self._frontier_chosen_step = -(10**9)  # when it was chosen
        self._frontier_step = -(10**9)  # when the map's frontiers were last searched
        self._reselect_due = False  # the frontier in progress is to be weighed again
        self._choice_grid: tuple[int, int] | None = None  # (epoch, version) of the last choice
        self._events_pending = False  # tree events since the last choice
        # the map's frontiers, searched at that step, with their gains [m^2]
        self._frontiers: list[tuple[Frontier, float]] = []
        self._claimed: list[SpaceBehind] = []  # space behind the candidate leaves' gaps
        self._rooms = RoomsOfGrid()  # room_first: the rooms of the latest grid
        self.frontier_fallback_steps = 0  # steps driven to a frontier
        self.leaves_closed_by = {"map": 0, "tree": 0, "unresolved": 0}

    @property
    def target(self) -> int | None:
        return self.chase.target

    @property
    def unresolved_leaves(self) -> int:
        return self.leaves_closed_by["unresolved"]

    # --- 1. the tree ---------------------------------------------------------------------------

    def _update_tree(self, ctx: DecisionContext) -> None:
        robot_xy = ctx.T_map_robot[:2]
        self.judge.start_step(ctx.grid, robot_xy)
        pending = set(self.tree.non_primitive_leaves())
        n_log = len(self.tree.event_log)

        def seen(gap: TrackedGap) -> float:
            from_xy = self._sighting_xy.get(gap.id, robot_xy)
            return self.judge.seen_fraction(ctx.grid, gap, from_xy)

        self.tree.apply(ctx.step, ctx.events, ctx.gaps, seen_fraction=seen,
                        occluded=self._occluded(ctx))
        new_log = self.tree.event_log[n_log:]
        self.leaves_closed_by["map"] += sum(e["kind"] == "relabel" for e in new_log)
        self.leaves_closed_by["tree"] += sum(
            1 for e in ctx.events if e.kind == EventKind.DISAPPEAR and e.before[0] in pending)
        for gap in ctx.gaps:
            self._sighting_xy[gap.id] = robot_xy.copy()
        self._follow_branch(ctx.events)

    def _follow_branch(self, events) -> None:
        """Depth-first bookkeeping: what a chased gap splits into, or merges into, stays in
        its branch."""
        for e in events:
            if e.kind in (EventKind.SPLIT, EventKind.MERGE) and set(e.before) & self._branch:
                self._branch.update(e.after)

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

    # --- 2. the chase in progress ------------------------------------------------------------

    def _anchor(self, leaf: int, gaps: dict[int, TrackedGap]) -> TrackedGap | None:
        """The leaf's gap: in sight now, else as last seen."""
        return gaps.get(leaf) or self.tree.last_seen(leaf)

    def _needs_chase(self, gap_id: int) -> bool:
        """The gap is, or (a merged gap in sight) hides, an open leaf."""
        open_leaves = set(self.tree.open_leaves())
        return gap_id in open_leaves or (gap_id in self.tree.graph and bool(
            open_leaves & nx.descendants(self.tree.graph, gap_id)))

    def _give_up(self, gap: TrackedGap, why: str) -> None:
        log.info("leaf %s %s; its place is not chased again", self.chase.target, why)
        self.places.record_failure(gap.mean_xy)
        self.chase = Chase()

    def _end_finished_chase(self, ctx: DecisionContext, gaps: dict[int, TrackedGap]) -> None:
        target = self.chase.target
        gap = self._anchor(target, gaps)
        if gap is None or not self._needs_chase(target):
            self.chase = Chase()
        elif ctx.nav_status in _FAILED:
            self._give_up(gap, "unreachable")
        elif ctx.step - self.chase.start_step > self._timeout_steps:
            self._give_up(gap, "chased too long")
        elif ctx.nav_status == NavStatus.REACHED:
            if target not in gaps:  # at the last sighting's viewpoint, the space still unseen
                self._give_up(gap, "out of sight at its viewpoint")
                return
            # the viewpoint is reached but the gap is still there: look further round it
            self.chase.pushes += 1
            if self.chase.goal_offset is not None:
                self.chase.goal_offset = self.chase.goal_offset * self.config.push_factor
            if self.chase.pushes > self.config.max_pushes:
                self._give_up(gap, "still there after looking round it")

    # --- 3. the next leaf ----------------------------------------------------------------------

    def _viewpoint(self, gap: TrackedGap, from_xy: np.ndarray) -> np.ndarray:
        return gap_viewpoint(gap, from_xy, self._planning.viewpoint_offset_m, self._aside_m)

    def _choosable(self, gap: TrackedGap, robot_xy: np.ndarray) -> bool:
        """Not a target: an unpassable gap, one the robot stands at (it is crossing it), or a
        place where a chase failed or that was chased too often (``explore.places``)."""
        far = float(np.hypot(*(gap.mean_xy - robot_xy))) >= self.config.min_target_distance_m
        return gap.passable and far and self.places.allows(gap.mean_xy)

    def _targets(self) -> list[int]:
        """Every open leaf (non-primitive or orphaned). The classic tree (no map-aware
        primitives: the paper's robot, no map) chases only gaps in sight: the leaves, and the
        merged gaps that hide leaves (chased until they split)."""
        if self.config.map_aware_primitives:
            return self.tree.open_leaves()
        return [g for g in self.tree.visible_ids() if self._needs_chase(g)]

    def _candidates(self, ctx: DecisionContext, gaps: dict[int, TrackedGap]) -> list[Candidate]:
        """The targets at the viewpoint of their gap in sight or of their last sighting,
        worth the unseen area they hide."""
        robot_xy = ctx.T_map_robot[:2]
        leaves, goals_xy, unseen_m2 = [], [], []
        self._claimed = []  # the space behind each candidate leaf's gap
        for leaf in self._targets():
            gap = self._anchor(leaf, gaps)
            from_xy = robot_xy if leaf in gaps else self._sighting_xy.get(leaf)
            if gap is None or from_xy is None or not self._choosable(gap, robot_xy):
                continue
            leaves.append(leaf)
            goals_xy.append(self._viewpoint(gap, from_xy))
            unseen_m2.append(self.judge.gain_m2(ctx.grid, gap, from_xy,
                                                self.config.chase.leaf_gain_behind))
            self._claimed.append(self.judge.space(ctx.grid, gap, from_xy))
        if not leaves:
            return []
        floor_m2 = self.config.chase.min_hidden_area_m2
        return [Candidate(leaf, goal_xy, float(cost_m), max(area_m2, floor_m2),
                          in_branch=leaf in self._branch)
                for leaf, goal_xy, cost_m, area_m2
                in zip(leaves, goals_xy, ctx.path_cost(np.array(goals_xy)), unseen_m2,
                       strict=True)]

    def _frontier_candidates(self, ctx: DecisionContext, fresh: bool) -> list[Candidate]:
        """The map's reachable frontiers (ids -1, -2, ...) at their goals, worth the unseen
        area behind them (``explore.frontier_targets``). The search runs again when ``fresh``
        or every ``reselect_every_steps`` (explore_lite's planning rate); path costs are the
        robot's of now. They compete from the first decision: the tree's warm-up
        (``gnt.warmup_steps``, the tracker's confirmation) holds back its completion test, not
        the choice (withheld, the first choice was among the leaves alone, and kept by the
        hysteresis: on generated_5009 seed 0 that cost 8.4 against 5.6 m to 95 %)."""
        if self.search is None:
            return []
        floor_m2 = self.config.chase.min_hidden_area_m2
        if fresh or ctx.step - self._frontier_step >= self.search.config.reselect_every_steps:
            gains_m2: dict[tuple, float] = {}

            def gain_m2(f: Frontier) -> float:  # fixed by the cluster and its window's centre
                key = (f.label, *f.nearest_xy)
                if key not in gains_m2:
                    gains_m2[key] = frontier_gain_m2(ctx.grid, f, self._r_max_m, self._claimed)
                return gains_m2[key]

            # a frontier is judged as a leaf is: by the unseen space a robot could reach
            # behind it, and closed by the map when that is under the leaves' floor
            found = self.search.frontiers(ctx, worth=lambda f: gain_m2(f) >= floor_m2)
            self._frontiers = [(f, gain_m2(f)) for f in found]
            self._frontier_step = ctx.step
        if not self._frontiers:
            return []
        costs_m = ctx.path_cost(np.array([f.goal_xy for f, _ in self._frontiers]))
        return [Candidate(-(k + 1), f.goal_xy, float(cost_m), gain_m2)  # >= the floor
                for k, ((f, gain_m2), cost_m) in enumerate(zip(self._frontiers, costs_m,
                                                               strict=True))]

    def _current_id(self, frontiers: list[Candidate]) -> int | None:
        """The id of the target in progress: its leaf, or the frontier candidate at the goal
        being driven to (frontier ids are renumbered by each search)."""
        if self.chase.target is not None or self._frontier_goal is None:
            return self.chase.target
        for c in frontiers:
            if np.hypot(*(c.goal_xy - self._frontier_goal)) <= self._planning.blacklist_radius_m:
                return c.gap_id
        return None

    def _choose(self, ctx: DecisionContext, gaps: dict[int, TrackedGap]) -> None:
        """A target in progress is only replaced by a better one (the policy's hysteresis),
        never dropped because its leaf left the candidates for a step (crossed, or its path
        momentarily blocked): step 2 ends chases. Frontiers compete with the leaves
        (``gnt.chase.frontiers``), or are offered only when no leaf can be chased."""
        reselect, self._reselect_due = self._reselect_due, False
        idle = self.chase.target is None and (self._frontier_goal is None or reselect)
        leaves = self._candidates(ctx, gaps)
        frontiers = []
        if self.config.chase.frontiers or not any(np.isfinite(c.cost_m) for c in leaves):
            frontiers = self._frontier_candidates(ctx, fresh=idle)
        current = self._current_id(frontiers)
        candidates = leaves + frontiers
        if self.config.chase.room_first:  # flag the targets in the robot's room
            candidates = self._rooms.mark(ctx.grid, ctx.T_map_robot[:2], candidates)
        best = self.policy.choose(candidates, current, ctx.T_map_robot[:2])
        if best is None or best.gap_id == current:
            if reselect:  # the frontier in progress, kept at its goal of the fresh search
                self._frontier_goal = None if best is None else best.goal_xy.copy()
                self._frontier_chosen_step = ctx.step
            return
        if best.gap_id < 0:  # a frontier
            self.chase = Chase()
            self._frontier_goal = np.asarray(best.goal_xy, float).copy()
            self._frontier_chosen_step = ctx.step
            return
        self._frontier_goal = None
        anchor = self._anchor(best.gap_id, gaps)
        self.chase = Chase(best.gap_id, ctx.step, goal_offset=best.goal_xy - anchor.mean_xy)
        self.places.record_chase(anchor.mean_xy)
        if best.gap_id not in self._branch:
            self._branch = {best.gap_id}

    def _chase_goal(self, gaps: dict[int, TrackedGap]) -> np.ndarray:
        """The viewpoint is fixed relative to the tangent point when a chase starts (or is
        pushed further), so it follows the filtered gap but not the robot's own motion: near
        the corner the ray robot -> gap turns sideways and a re-derived viewpoint would swing."""
        return self._anchor(self.chase.target, gaps).mean_xy + self.chase.goal_offset

    # --- 4. frontiers, and the end ----------------------------------------------------------

    def _end_frontier(self, ctx: DecisionContext) -> None:
        """The frontier goal ends when reached or failed (the navigator blacklists it). When it
        is due for re-selection (explore_lite's fixed planning rate) the map is searched again
        and the frontier in progress weighed against the candidates as the target in progress
        (the policy's hysteresis), not dropped first: dropped, it lost to any candidate that
        scored the least bit better every ``reselect_every_steps``."""
        if self._frontier_goal is None or self.search is None:
            return
        if ctx.nav_status in (NavStatus.REACHED, *_FAILED):
            self._frontier_goal = None
        elif ctx.step - self._frontier_chosen_step >= self.search.config.reselect_every_steps:
            self._reselect_due = True

    def _finish(self) -> Decision:
        """No leaf and no frontier left to go to: with the frontier search the map has the
        last word (no reachable frontier is left, so the run is complete); the pure tree is
        complete when every leaf is primitive."""
        self.leaves_closed_by["unresolved"] = (len(self.tree.non_primitive_leaves())
                                               + len(self.tree.orphans))
        if self.search is not None:  # the map's word: no frontier left, not only blacklisted
            return Decision(None, done=True, complete=self.search.complete)
        return Decision(None, done=True, complete=self.tree.is_complete())

    def _events_due(self, ctx: DecisionContext, map_changed: bool) -> bool:
        """Whether the tree events since the last choice re-plan it now: at once when they may
        bring a better target (a gap appears or splits) or touch the chase in progress (its
        gap or its branch vanishes, splits or merges), else with the next map (a new grid,
        every keyframe or so), as explore_lite's frontiers wait for its next planning cycle.
        Between two grids a leaf's gain is the judge's answer of the same grid and only the
        robot's position changes the path costs, so a gap elsewhere that vanishes or merges
        only drops a candidate the choice had not taken. On uol_bl (seed 0, the first 1,000
        steps, 270 grids) every event re-planning made 602 choices, 580 of them for events, 34
        of which changed the target; this rule makes 505, 29 (README, "Speed and scale")."""
        if not self._events_pending:
            return False
        if map_changed or self.config.chase.replan_every_event:
            return True
        chased = self._branch | {self.chase.target}
        return any(set(e.before) & chased or e.kind in _NEW_TARGETS for e in ctx.events)

    def decide(self, ctx: DecisionContext) -> Decision:
        self._update_tree(ctx)  # 1
        gaps = {g.id: g for g in ctx.gaps}
        if self.search is not None:
            self.search.note_status(ctx.nav_status, self._frontier_goal)
        if self.chase.target is not None:  # 2
            self._end_finished_chase(ctx, gaps)
        self._end_frontier(ctx)
        # 3: re-planned on tree events; a frontier goal is weighed against the candidates
        # again whenever the map changed (weighing it only on tree events let bham_cs_lg seed
        # 0 drive 150 m without new coverage and hit the step cap): between two grids only
        # the robot's position changes the weights, by at most a keyframe's travel
        map_changed = (ctx.grid.epoch, ctx.grid.version) != self._choice_grid
        self._events_pending |= bool(ctx.events)
        if self._events_due(ctx, map_changed) or self._reselect_due or (
                self.chase.target is None and (self._frontier_goal is None or map_changed)):
            self._choose(ctx, gaps)
            self._choice_grid = (ctx.grid.epoch, ctx.grid.version)
            self._events_pending = False
        if self.chase.target is not None:
            return Decision(self._chase_goal(gaps), target=f"gap {self.chase.target}")
        if self._frontier_goal is not None:  # 4
            self.frontier_fallback_steps += 1
            return Decision(self._frontier_goal, target="frontier")
        if self.tree.applies < self.config.warmup_steps:
            return Decision(None, target="waiting for gaps")
        return self._finish()
