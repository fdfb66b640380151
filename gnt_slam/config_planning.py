"""The planner's and the frontier search's configuration (``planning``, ``frontier``): the
occupancy grid, paths, the navigator and its recoveries, and explore_lite's frontier choice.
Part of the one configuration tree of :mod:`gnt_slam.config`, which re-exports both names.
"""

from __future__ import annotations

from pydantic import Field

from gnt_slam.config_section import Section as _Section


class PlanningConfig(_Section):
    grid_resolution_m: float = Field(0.1, gt=0.0)
    inflation_margin_m: float = Field(0.1, ge=0.0)  # comfortable clearance beyond the radius
    # a cell clear of walls by only radius + this [m] is a narrow passage: traversable at
    # narrow_penalty extra cost (a doorway a little wider than the robot stays passable)
    narrow_passage_margin_m: float = Field(0.05, ge=0.0)
    narrow_penalty: float = Field(4.0, ge=0.0)  # extra cost factor in narrow-passage cells
    contact_penalty: float = Field(10.0, ge=0.0)  # extra cost factor where the bumper hit
    lookahead_m: float = Field(0.5, gt=0.0)
    goal_tolerance_m: float = Field(0.3, gt=0.0)
    viewpoint_offset_m: float = Field(1.0, gt=0.0)
    replan_goal_shift_m: float = Field(0.3, gt=0.0)
    stuck_time_s: float = Field(10.0, gt=0.0)
    blacklist_radius_m: float = Field(0.5, gt=0.0)
    # occupancy grid
    ray_step_cells: float = Field(0.5, gt=0.0, le=1.0)  # free-space sample spacing along a beam
    occupied_min_ratio: float = Field(0.1, gt=0.0, le=1.0)  # hits / (hits + passes) to be a wall
    grid_chunk_cells: int = Field(64, ge=8)  # the grid grows in chunks of this many cells
    fill_free_holes: bool = True  # close one-cell unknown holes between diverging beams
    # consecutive returns of a scan on one surface are joined by a wall in the grid (the
    # adaptive breakpoint detector's worst incidence lambda, Borges & Aldon 2004, whose value is
    # 10 degrees; planning/raytrace.SurfaceJoin); 0, the default: returns only. Off because on
    # the real plans two of 36 runs then ended stuck (README, "A wall between its returns")
    surface_max_incidence_deg: float = Field(0.0, ge=0.0, lt=90.0)
    # the cells the robot's centre drove through are free and traversable (occupancy.py); the
    # step between two keyframes farther apart than this is not drawn (its way is unknown)
    driven_max_gap_m: float = Field(1.0, gt=0.0)
    # keyframes a loop closure moved, re-integrated per grid update (the largest shifts
    # first; the rest wait for the next steps): bounds the cost of one step after a closure.
    # None: all at once (a bound changes the runs: on cave seed 0, 16 gave the same coverage
    # and path to 95 % but ATE 0.70 m instead of 0.29 m; judge on a benchmark before setting)
    max_reintegrated_per_update: int | None = Field(None, ge=1)
    # path search
    wall_penalty: float = Field(2.0, ge=0.0)  # extra cost factor at the inflation boundary
    wall_penalty_distance_m: float = Field(0.3, ge=0.0)  # penalty fades to 0 this far out
    escape_radius_m: float = Field(0.6, ge=0.0)  # start inside inflation: nearest free cell
    goal_snap_radius_m: float = Field(1.5, ge=0.0)  # goals in inflation/unknown snap this far
    shortcut_max_m: float = Field(8.0, gt=0.0)  # longest line-of-sight shortcut tested
    # path costs of a strategy's targets: Dijkstra first only up to this cost (~ metres x the
    # wall penalty); beyond it the full field (planning/navigator.py)
    local_field_cost: float = Field(40.0, gt=0.0)
    # controller and navigator
    rotate_in_place_rad: float = Field(0.8, gt=0.0)  # heading error above which to turn on spot
    heading_gain: float = Field(2.0, gt=0.0)  # omega = gain * heading error (clipped)
    slowdown_distance_m: float = Field(0.8, gt=0.0)  # speed ramps down within this of the goal
    min_speed_mps: float = Field(0.05, ge=0.0)
    off_path_m: float = Field(0.5, gt=0.0)  # replan when farther than this from the path
    progress_epsilon_m: float = Field(0.1, gt=0.0)  # less than this is "no progress"
    narrow_speed_mps: float = Field(0.15, gt=0.0)  # speed cap in narrow-passage cells
    backup_time_s: float = Field(1.0, ge=0.0)  # after a bumper contact, reverse this long ...
    backup_speed_mps: float = Field(0.1, ge=0.0)  # ... at this speed
    # the live-scan check of every forward command (planning/safety.py): the robot must be
    # able to stop this far short (radius + safety_margin_m) of what the laser sees, looking
    # safety_horizon_s ahead at the commanded speed
    safety_margin_m: float = Field(0.03, ge=0.0)
    safety_horizon_s: float = Field(1.0, gt=0.0)
    # a place of the arc is blocked only when this many returns lie within the clearance
    # (Nav2 collision_monitor's min_points): the range noise of one beam is not an obstacle
    safety_min_points: int = Field(3, ge=1)
    # move_base's recovery limit: a goal is given up (stuck) after this many bumper contacts
    max_bumps_per_goal: int = Field(3, ge=1)
    # move_base's oscillation check: a goal is given up when the robot has not moved
    # oscillation_distance_m from where it was for oscillation_timeout_s (turning, backing and
    # re-trying in one place, or flip-flopping between two paths, is not progress)
    oscillation_distance_m: float = Field(0.5, gt=0.0)
    oscillation_timeout_s: float = Field(20.0, gt=0.0)


class FrontierConfig(_Section):
    """explore_lite-style frontier selection."""

    potential_scale: float = Field(1.0, ge=0.0)
    gain_scale: float = Field(0.0, ge=0.0)
    min_frontier_size_m: float = Field(0.3, ge=0.0)
    goal_at_centroid: bool = False  # False: cluster cell nearest by path (explore_lite default)
    reselect_every_steps: int = Field(15, ge=1)  # explore_lite re-plans at a fixed rate
