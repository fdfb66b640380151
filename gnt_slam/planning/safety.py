"""Admissible speed from the live scan: never drive into what the laser sees right now.

The grid the planner uses is drawn from the SLAM map: a wall can sit a few centimetres from
where the map put it (grid cells, localisation error on a revisit), and in a doorway a little
wider than the robot that is the difference between passing and touching. The current scan has
neither error: it is in the robot's own frame. So every forward command is checked on it, as
Regulated Pure Pursuit checks its arc (Macenski et al., "Regulated pure pursuit for robot path
tracking", Autonomous Robots 2023) and as the dynamic window approach keeps only admissible
velocities, those at which the robot can stop before the first obstacle on its arc (Fox,
Burgard and Thrun, "The dynamic window approach to collision avoidance", IEEE RAM 1997):

    s_free = arc length of the commanded arc before the robot's disc (radius + margin) first
             touches a scan point, looked ahead over horizon_s at the commanded speed,
    v_adm  = min(v, s_free / horizon_s),   omega_adm = omega * v_adm / v  (the same arc).

"Touches" is counted, not taken from the nearest return: a place of the arc is blocked when at
least ``min_points`` returns lie within the clearance there (the rule of Nav2's
collision_monitor, its ``min_points``), i.e. the disc's distance to the scan is the
``min_points``-th smallest point distance. A surface beside the robot is hit by a dozen beams
within a few centimetres, and the nearest of a dozen returns with 2 cm range noise reads
about 3.3 cm short (the expected minimum of 12 normal draws, -1.63 sigma). On aws_small_house
(GNT, seed 0) the robot drove into a pocket between a chair and a wall, its centre 0.26 m off
the furniture (radius 0.2 m, floor 0.215 m), and the nearest return (0.214 m) stopped it on the
way out again and again: 13 stops and four goals given up in 240 steps, never touching. The
third nearest reads about 1.6 cm short (-0.79 sigma), and a post or a chair leg that three
beams hit still counts.

When the commanded arc is blocked, the other arcs of the window are tried, nearest first; when
all are, the robot turns on the spot and the navigator treats it as a contact the laser saw
coming (a bumper that fires before the touch): the place goes into the grid's contact layer and
the goal is replanned, then given up after max_bumps_per_goal. Backwards motion is not checked:
the laser looks forward.
"""

from __future__ import annotations

import numpy as np

from gnt_slam.geometry import unicycle_arc

_ARC_SAMPLES = 10
_FAN_ARCS = 13  # the arcs of the dynamic window tried when the commanded one is blocked
_SUPPORT_M = 0.1  # a return needs a neighbour this close to count (supported_points)
_APPROACH_TOLERANCE_M = 0.01  # closer than now by less than this is range noise
_MIN_SPEED_FRACTION = 0.5  # an arc is usable when it allows this much of the commanded speed


def supported_points(points_robot_xy: np.ndarray) -> np.ndarray:
    """The points (in beam order) with a neighbouring return within ``_SUPPORT_M``: a surface
    within the robot's reach is hit by several beams a degree apart, a spurious short return
    (dust, a passing leg: the beam model's z_short) by one. Radius outlier removal with one
    neighbour, along the scan."""
    if len(points_robot_xy) < 2:
        return points_robot_xy[:0]
    gap_m = np.hypot(*np.diff(points_robot_xy, axis=0).T)
    near_prev = np.concatenate([[False], gap_m <= _SUPPORT_M])
    near_next = np.concatenate([gap_m <= _SUPPORT_M, [False]])
    return points_robot_xy[near_prev | near_next]


def _kth_smallest(values: np.ndarray, k: int, axis: int = -1) -> np.ndarray:
    """The k-th smallest (1-based, clipped to the count) along ``axis``."""
    k = min(k, values.shape[axis]) - 1
    return np.take(np.partition(values, k, axis=axis), k, axis=axis)


def admissible_speed(v_mps: float, omega_radps: float, points_robot_xy: np.ndarray,
                     clearance_m: float, horizon_s: float, floor_m: float = 0.0,
                     min_points: int = 1) -> float:
    """v_adm = min(v, s_free / horizon_s) on the arc of (v, omega) (module docstring); no
    sample of the arc nearer the scan than ``floor_m``, however near the robot is now.
    Distances to the scan are the ``min_points``-th smallest (the module docstring)."""
    t_s = horizon_s * np.arange(1, _ARC_SAMPLES + 1) / _ARC_SAMPLES
    arc_xy = unicycle_arc(np.zeros(3), v_mps, omega_radps, t_s)[:, :2]
    d_m = np.hypot(*(arc_xy[:, None, :] - points_robot_xy[None, :, :]).transpose(2, 0, 1))
    # a sample is blocked when the disc is inside the clearance there AND nearer the scan than
    # it is now: a robot already that close to a wall (range noise, a tight doorway) may still
    # drive along it or away from it
    d_m = _kth_smallest(d_m, min_points, axis=1)
    now_m = float(_kth_smallest(np.hypot(*points_robot_xy.T), min_points))
    # ... but not by the noise tolerance step after step: below ``floor_m`` nothing passes
    # (on the real collection1 map a robot squeezing through a pinch crept from 0.231 to
    # 0.202 m off a wall in seven steps, each within the tolerance, and touched it)
    hit = (d_m < clearance_m) & ((d_m < now_m - _APPROACH_TOLERANCE_M) | (d_m < floor_m))
    if not hit.any():
        return v_mps
    k = int(np.argmax(hit))  # first sample inside the clearance disc
    s_free_m = v_mps * (t_s[k - 1] if k > 0 else 0.0)
    return min(v_mps, s_free_m / horizon_s)


def admissible_command(v_mps: float, omega_radps: float, points_robot_xy: np.ndarray,
                       clearance_m: float, horizon_s: float, max_omega_radps: float,
                       floor_m: float = 0.0, min_points: int = 1
                       ) -> tuple[float, float, bool]:
    """(v, omega, blocked): the command slowed along its arc so the robot can stop short of
    the scan; if that leaves under half the speed, the arc of the dynamic window closest to the
    commanded one that allows it (the controller steers back to the path next step); if none
    does, turn on the spot (blocked = True: the way ahead is narrower than the map says).
    ``floor_m``: no arc comes nearer the scan than this (admissible_speed); ``min_points``:
    returns within the clearance that block a place of the arc."""
    if v_mps <= 0.0 or len(points_robot_xy) == 0:
        return v_mps, omega_radps, False
    reach_m = v_mps * horizon_s + clearance_m  # only points the disc can reach matter
    near = supported_points(points_robot_xy[np.hypot(*points_robot_xy.T) <= reach_m])
    if len(near) == 0:
        return v_mps, omega_radps, False
    fan = np.linspace(-max_omega_radps, max_omega_radps, _FAN_ARCS)
    for omega in [omega_radps, *fan[np.argsort(np.abs(fan - omega_radps))]]:
        v_adm = admissible_speed(v_mps, float(omega), near, clearance_m, horizon_s, floor_m,
                                 min_points)
        if v_adm >= _MIN_SPEED_FRACTION * v_mps:
            return v_adm, float(omega) * v_adm / v_mps, False
    return 0.0, omega_radps, True
