"""Navigator: goal -> path on the inflated grid -> pure pursuit, with replanning, stuck
detection and an explore_lite-style blacklist of goals that could not be reached.

Dijkstra runs only on replans (new grid, goal moved, robot off the path); every other control
step is a path projection and a pure-pursuit command.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from gnt_slam.config import PlanningConfig, RobotConfig
from gnt_slam.planning.controller import PurePursuit, project_on_path
from gnt_slam.planning.occupancy import OccupancyGrid
from gnt_slam.planning.paths import DistanceField, GridGraph, simplify_path
from gnt_slam.planning.safety import admissible_command

log = logging.getLogger(__name__)

# [m] how far along a path its heading at the start is read (path_cost_from): ten planning
# cells of 0.1 m, past the 45-degree steps of the 8-neighbour graph's first cells
HEADING_LEAD_M = 1.0


class NavStatus(StrEnum):
    IDLE = "idle"  # no goal
    MOVING = "moving"
    REACHED = "reached"  # within goal tolerance (the goal is kept until set/cancelled)
    UNREACHABLE = "unreachable"  # no path: goal blacklisted and dropped
    STUCK = "stuck"  # no progress for stuck_time_s: goal blacklisted and dropped


@dataclass(frozen=True)
class NavCommand:
    v_mps: float
    omega_radps: float
    status: NavStatus
    blocked: bool = False  # the live scan stopped the robot short of an unmapped obstacle


class Navigator:
    def __init__(self, planning_config: PlanningConfig, robot_config: RobotConfig):
        self.config = planning_config
        self.controller = PurePursuit(planning_config, robot_config)
        self.goal_xy: np.ndarray | None = None
        self.path_xy: np.ndarray | None = None  # simplified path being followed (map frame)
        self.replans = 0
        self._blacklist: list[np.ndarray] = []
        self._forgiven: list[np.ndarray] = []  # blacklisted once and given a second chance
        self._path_grid: OccupancyGrid | None = None
        self._graph_grid: OccupancyGrid | None = None
        self._graph: GridGraph | None = None
        self._fields: dict[tuple, DistanceField] = {}
        self._best_remaining_m = np.inf
        self._since_progress_s = 0.0
        self._backup_s = 0.0  # recovery: time left to back away from a bumper contact
        self.bumps = 0  # bumper contacts and contacts the live scan saw coming (bumped)
        self.goals_given_up = 0  # goals blacklisted after a failure (unreachable, stuck)
        self._goal_bumps = 0  # bumper contacts since the goal was set
        self._bumped_replan = False  # the next replan follows a contact, not new map
        self._anchor_xy: np.ndarray | None = None  # oscillation check: where the robot was ...
        self._anchor_s = 0.0  # ... and how long it has stayed within oscillation_distance_m

    # --- goals and blacklist -----------------------------------------------------------------

    def set_goal(self, goal_xy) -> None:
        """Set the goal; a shift under replan_goal_shift_m keeps the current goal and path."""
        goal_xy = np.asarray(goal_xy, dtype=float).reshape(2)
        if self.goal_xy is not None and (
            np.hypot(*(goal_xy - self.goal_xy)) <= self.config.replan_goal_shift_m
        ):
            return
        self.goal_xy = goal_xy
        self.path_xy = None
        self._best_remaining_m = np.inf
        self._since_progress_s = 0.0
        self._goal_bumps = 0
        self._anchor_xy = None

    def cancel(self) -> None:
        self.goal_xy = None
        self.path_xy = None

    def blacklist(self, xy) -> None:
        self._blacklist.append(np.asarray(xy, dtype=float).reshape(2))
        log.info("blacklisted goal (%.2f, %.2f)", *self._blacklist[-1])

    def is_blacklisted(self, xy) -> bool:
        if not self._blacklist:
            return False
        d = np.hypot(*(np.array(self._blacklist) - np.asarray(xy, dtype=float).reshape(2)).T)
        return bool((d <= self.config.blacklist_radius_m).any())

    def forgive_once(self) -> bool:
        """Give every blacklisted goal not forgiven before one more chance; True if any was.
        A goal that fails again near a forgiven place stays blacklisted for good."""
        if not self._forgiven:
            fresh = list(self._blacklist)
        else:
            forgiven = np.array(self._forgiven)
            fresh = [xy for xy in self._blacklist if not (
                np.hypot(*(forgiven - xy).T) <= self.config.blacklist_radius_m).any()]
        if not fresh:
            return False
        self._forgiven.extend(fresh)
        self._blacklist = [xy for xy in self._blacklist if not any(xy is f for f in fresh)]
        log.info("gave %d blacklisted goals one more chance", len(fresh))
        return True

    @property
    def blacklisted_xy(self) -> np.ndarray:
        return np.array(self._blacklist).reshape(-1, 2)

    # --- distance field ----------------------------------------------------------------------

    def distance_field(self, T_map_robot: np.ndarray, grid: OccupancyGrid,
                       limit: float = np.inf) -> DistanceField:
        """Dijkstra from the robot (cached per grid snapshot, start cell and cost limit; a
        full field also answers for a limited one)."""
        start_xy = np.asarray(T_map_robot, dtype=float)[:2]
        if self._graph_grid is not grid:
            self._graph = GridGraph(grid, self.config)
            self._graph_grid = grid
            self._fields = {}
        cell = tuple(grid.world_to_cell(start_xy)[0])
        for key in ((cell, np.inf), (cell, limit)):
            if key in self._fields:
                return self._fields[key]
        if len(self._fields) > 4 or any(k[0] != cell for k in self._fields):
            self._fields = {}
        field = DistanceField(grid, self.config, start_xy, self._graph, limit=limit)
        self._fields[(cell, limit)] = field
        return field

    def path_cost_from(self, T_map_robot: np.ndarray, grid: OccupancyGrid,
                       now_xy: np.ndarray | None = None) -> Callable:
        """xy (N, 2) -> path lengths (N,) [m] from the robot (inf if unreachable); targets in
        unknown or inflated cells are snapped as goals are (snap distance added). The Dijkstra
        first runs only to ``local_field_cost`` (the targets a strategy weighs are mostly
        within sensor reach: the cost follows the robot's surroundings, not the building);
        targets beyond it get the full field, computed once.

        ``now_xy``: the robot has moved from ``T_map_robot`` to there since (a few centimetres
        to a keyframe's travel), and the lengths are carried to it to first order: a path
        length changes with its start's displacement d by -u . d, u the direction in which the
        path leaves the start (the derivative of a geodesic distance with respect to its
        endpoint is the geodesic's unit tangent there, the eikonal equation |grad T| = 1),
        and never below the straight line from the robot. Without it a target the robot has
        just driven past would keep the length it had from behind."""
        radius_m = self.config.goal_snap_radius_m
        fields = [self.distance_field(T_map_robot, grid, limit=self.config.local_field_cost)]
        moved_xy = None if now_xy is None else (
            np.asarray(now_xy, dtype=float)[:2] - np.asarray(T_map_robot, dtype=float)[:2])
        if moved_xy is not None and not moved_xy.any():
            moved_xy = None

        def costs_in(field: DistanceField, xy: np.ndarray) -> np.ndarray:
            cells, found = field.snap_goals(xy, radius_m)
            out = np.full(len(xy), np.inf)
            snap_m = np.hypot(*(grid.cell_to_world(cells) - xy).T)
            k = np.flatnonzero(found)
            out[k] = field.lengths_to_cells(cells[k]) + snap_m[k]
            if moved_xy is not None and len(k):
                heading = field.headings(cells[k], HEADING_LEAD_M)
                straight_m = np.hypot(*(xy[k] - (field.start_xy + moved_xy)).T)
                out[k] = np.maximum(out[k] - heading @ moved_xy, straight_m)
            return out

        def costs(xy) -> np.ndarray:
            xy = np.asarray(xy, dtype=float).reshape(-1, 2)
            c = costs_in(fields[0], xy)
            far = ~np.isfinite(c)
            if far.any() and np.isfinite(fields[0].limit):
                fields[0] = self.distance_field(T_map_robot, grid)
                c[far] = costs_in(fields[0], xy[far])
            return c

        return costs

    # --- control step ------------------------------------------------------------------------

    def bumped(self) -> None:
        """The bumper fired (or the live scan saw the contact coming, ``planning.safety``):
        back away for ``backup_time_s`` before following the path again
        (the back-up recovery of ROS navigation), and replan on the grid that now holds the
        contact. Backing up is no progress, and after ``max_bumps_per_goal`` contacts the goal
        is given up as stuck (move_base's finite list of recovery behaviours): a goal behind
        a passage the grid drew wider than it is does not hold the robot for the rest of the
        run."""
        self.bumps += 1
        self._goal_bumps += 1
        self._backup_s = self.config.backup_time_s
        self._bumped_replan = True
        self.path_xy = None

    def step(self, T_map_robot: np.ndarray, grid: OccupancyGrid, dt_s: float,
             scan_points_robot_xy: np.ndarray | None = None) -> NavCommand:
        """One control step: replan if needed, check progress, pure pursuit; with the live
        scan's points (robot frame), the command is limited to an admissible speed."""
        T_map_robot = np.asarray(T_map_robot, dtype=float)
        if self.goal_xy is None:
            return NavCommand(0.0, 0.0, NavStatus.IDLE)
        if self.is_blacklisted(self.goal_xy):
            self.cancel()
            return NavCommand(0.0, 0.0, NavStatus.UNREACHABLE)
        if np.hypot(*(self.goal_xy - T_map_robot[:2])) <= self.config.goal_tolerance_m:
            return self._reached()
        if self._oscillating(T_map_robot, dt_s):
            return self._give_up(NavStatus.STUCK)
        if self._backup_s > 1e-9:  # (5 x 0.2 s leaves 1e-17 s of float residue)
            self._backup_s -= dt_s
            self._since_progress_s += dt_s
            if self._clear_behind(T_map_robot, grid, dt_s):
                return NavCommand(-self.config.backup_speed_mps, 0.0, NavStatus.MOVING)
            self._backup_s = 0.0  # a wall of the map behind: no further back
        if self._goal_bumps >= self.config.max_bumps_per_goal:
            log.info("gave up goal (%.2f, %.2f) after %d contacts", *self.goal_xy,
                     self._goal_bumps)
            return self._give_up(NavStatus.STUCK)
        # replan on a new grid, a new goal, or when the robot left the path
        if self._needs_replan(T_map_robot, grid) and not self._replan(T_map_robot, grid):
            return self._give_up(NavStatus.UNREACHABLE)
        progress = project_on_path(self.path_xy, T_map_robot[:2])
        to_go_m = progress.remaining_m + progress.distance_to_path_m
        if to_go_m <= self.config.goal_tolerance_m:  # reached the snapped goal
            return self._reached()
        if self._no_progress(to_go_m, dt_s):
            return self._give_up(NavStatus.STUCK)
        v_mps, omega_radps = self.controller.command(T_map_robot, self.path_xy)
        if self._in_narrow_passage(T_map_robot, grid):  # creep through tight doorways
            v_mps = min(v_mps, self.config.narrow_speed_mps)
        if scan_points_robot_xy is not None:
            cfg, robot = self.config, self.controller.robot
            v_mps, omega_radps, blocked = admissible_command(
                v_mps, omega_radps, scan_points_robot_xy, robot.radius_m + cfg.safety_margin_m,
                cfg.safety_horizon_s, robot.max_omega_radps,
                floor_m=robot.radius_m + 0.5 * cfg.safety_margin_m,
                min_points=cfg.safety_min_points)
            if blocked:  # a contact seen coming: the bumper's recovery, before the touch
                self.bumped()
                return NavCommand(0.0, omega_radps, NavStatus.MOVING, blocked=True)
        return NavCommand(v_mps, omega_radps, NavStatus.MOVING)

    def _clear_behind(self, T_map_robot: np.ndarray, grid: OccupancyGrid, dt_s: float) -> bool:
        """The next two back-up steps keep the robot clear of the walls of its map: clearance
        above radius + ``safety_margin_m``, or at least today's (backing away from the
        obstacle that stopped it). The laser looks forward, so reversing is blind but for the
        map; Nav2's BackUp behaviour checks its costmap along the motion the same way."""
        heading = np.array([np.cos(T_map_robot[2]), np.sin(T_map_robot[2])])
        step_m = self.config.backup_speed_mps * dt_s
        poses_xy = T_map_robot[:2] - np.outer([0.0, step_m, 2.0 * step_m], heading)
        now_m, *behind_m = grid.clearance_at(poses_xy)
        safe_m = self.controller.robot.radius_m + self.config.safety_margin_m
        return all(c > safe_m or c >= now_m for c in behind_m)

    def _in_narrow_passage(self, T_map_robot: np.ndarray, grid: OccupancyGrid) -> bool:
        """The robot, or the point a robot radius ahead of it, is in a narrow-passage cell."""
        ahead_xy = T_map_robot[:2] + 2.0 * grid.lethal_m * np.array(
            [np.cos(T_map_robot[2]), np.sin(T_map_robot[2])])
        cells = grid.world_to_cell(np.vstack([T_map_robot[:2], ahead_xy]))
        inside = grid.in_bounds(cells)
        return bool(grid.narrow[cells[inside, 0], cells[inside, 1]].any())

    def _needs_replan(self, T_map_robot: np.ndarray, grid: OccupancyGrid) -> bool:
        if self.path_xy is None or self._path_grid is not grid:
            return True
        off_m = project_on_path(self.path_xy, T_map_robot[:2]).distance_to_path_m
        return off_m > self.config.off_path_m

    def _replan(self, T_map_robot: np.ndarray, grid: OccupancyGrid) -> bool:
        self.replans += 1
        field, goal_rc = self._goal_field(T_map_robot, grid)
        if goal_rc is None:
            log.debug("goal (%.2f, %.2f) unreachable", *self.goal_xy)
            return False
        path_xy = field.path_to_cell(goal_rc)
        self.path_xy = simplify_path(path_xy, grid, self.config)
        self._path_grid = grid
        remaining_m = project_on_path(self.path_xy, T_map_robot[:2]).remaining_m
        # the map showed a longer way round: measure progress from it (not after a contact:
        # backing away and re-trying the same passage must not count as progress)
        if remaining_m > self._best_remaining_m and not self._bumped_replan:
            self._best_remaining_m = remaining_m
        self._bumped_replan = False
        return True

    def _goal_field(self, T_map_robot: np.ndarray, grid: OccupancyGrid
                    ) -> tuple[DistanceField, np.ndarray | None]:
        """The distance field to plan on and the snapped goal cell: the field cut at
        ``local_field_cost`` (the one the strategy's path costs used this step) when the goal
        lies well inside it -- Dijkstra settles cells in cost order, so their costs and
        predecessors are those of the full field -- else the full field. A goal nearby thus
        costs a search over the robot's surroundings, not over the whole building."""
        radius_m = self.config.goal_snap_radius_m
        local = self.distance_field(T_map_robot, grid, limit=self.config.local_field_cost)
        goal_rc = local.snap_goal(self.goal_xy, radius_m)
        if goal_rc is not None and local.cost[goal_rc[0], goal_rc[1]] <= 0.5 * local.limit:
            return local, goal_rc
        field = self.distance_field(T_map_robot, grid)
        return field, field.snap_goal(self.goal_xy, radius_m)

    def _oscillating(self, T_map_robot: np.ndarray, dt_s: float) -> bool:
        """True once the robot has stayed within oscillation_distance_m of one place for
        oscillation_timeout_s while driving to this goal."""
        xy = T_map_robot[:2]
        if self._anchor_xy is None or (
            np.hypot(*(xy - self._anchor_xy)) > self.config.oscillation_distance_m
        ):
            self._anchor_xy = xy.copy()
            self._anchor_s = 0.0
            return False
        self._anchor_s += dt_s
        return self._anchor_s >= self.config.oscillation_timeout_s

    def _no_progress(self, to_go_m: float, dt_s: float) -> bool:
        """True after stuck_time_s without getting progress_epsilon_m closer along the path."""
        if to_go_m < self._best_remaining_m - self.config.progress_epsilon_m:
            self._best_remaining_m = to_go_m
            self._since_progress_s = 0.0
            return False
        self._since_progress_s += dt_s
        return self._since_progress_s >= self.config.stuck_time_s

    def _reached(self) -> NavCommand:
        self._anchor_xy = None  # waiting at a reached goal is not oscillating
        return NavCommand(0.0, 0.0, NavStatus.REACHED)

    def _give_up(self, status: NavStatus) -> NavCommand:
        self.goals_given_up += 1
        self.blacklist(self.goal_xy)
        self.cancel()
        return NavCommand(0.0, 0.0, status)
