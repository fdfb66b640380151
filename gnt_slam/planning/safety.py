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

A blocked arc leaves the robot turning on the spot toward its path (the controller's omega),
and a goal it can never reach this way is given up by the navigator's progress checks.
Backwards motion is not checked: the laser looks forward.
"""

from __future__ import annotations

import numpy as np

from gnt_slam.geometry import unicycle_arc

_ARC_SAMPLES = 10


def admissible_command(v_mps: float, omega_radps: float, points_robot_xy: np.ndarray,
                       clearance_m: float, horizon_s: float) -> tuple[float, float]:
    """(v, omega) scaled down along the same arc so the robot can stop short of the scan."""
    if v_mps <= 0.0 or len(points_robot_xy) == 0:
        return v_mps, omega_radps
    t_s = horizon_s * np.arange(1, _ARC_SAMPLES + 1) / _ARC_SAMPLES
    arc_xy = unicycle_arc(np.zeros(3), v_mps, omega_radps, t_s)[:, :2]
    # only points the disc can reach over the horizon matter
    reach_m = v_mps * horizon_s + clearance_m
    near = points_robot_xy[np.hypot(*points_robot_xy.T) <= reach_m]
    if len(near) == 0:
        return v_mps, omega_radps
    d_m = np.hypot(*(arc_xy[:, None, :] - near[None, :, :]).transpose(2, 0, 1)).min(axis=1)
    hit = d_m < clearance_m
    if not hit.any():
        return v_mps, omega_radps
    k = int(np.argmax(hit))  # first sample inside the clearance disc
    s_free_m = v_mps * (t_s[k - 1] if k > 0 else 0.0)
    v_adm = min(v_mps, s_free_m / horizon_s)
    if v_adm <= 1e-3:
        return 0.0, omega_radps  # blocked: turn toward the path on the spot
    return v_adm, omega_radps * v_adm / v_mps
