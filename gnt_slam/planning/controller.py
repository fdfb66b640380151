"""Pure-pursuit path following for a unicycle: (v, omega) within the robot's limits, turning on
the spot when the heading error is large and slowing down near the goal."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gnt_slam.config import PlanningConfig, RobotConfig
from gnt_slam.geometry import rotation, wrap_angle


@dataclass(frozen=True)
class PathProgress:
    """Where the robot is along a polyline path."""

    arc_length_m: float  # arc length of the projection of the robot on the path
    distance_to_path_m: float
    remaining_m: float  # path length still to go from the projection


def project_on_path(path_xy: np.ndarray, point_xy: np.ndarray) -> PathProgress:
    """Closest point of a (K, 2) polyline to point_xy (vectorised over segments)."""
    a, b = path_xy[:-1], path_xy[1:]
    seg = b - a
    seg_len = np.hypot(seg[:, 0], seg[:, 1])
    cum = np.concatenate([[0.0], np.cumsum(seg_len)])
    if len(seg) == 0:
        d = float(np.hypot(*(path_xy[0] - point_xy)))
        return PathProgress(0.0, d, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.clip(np.einsum("ij,ij->i", point_xy - a, seg) / seg_len**2, 0.0, 1.0)
    t = np.nan_to_num(t)
    closest = a + seg * t[:, None]
    d = np.hypot(*(closest - point_xy).T)
    k = int(np.argmin(d))
    s = float(cum[k] + t[k] * seg_len[k])
    return PathProgress(s, float(d[k]), float(cum[-1] - s))


def point_at_arc_length(path_xy: np.ndarray, s_m: float) -> np.ndarray:
    """The point of a polyline at arc length s_m (clamped to its ends)."""
    seg_len = np.hypot(*np.diff(path_xy, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(seg_len)])
    return np.array([np.interp(s_m, cum, path_xy[:, 0]), np.interp(s_m, cum, path_xy[:, 1])])


class PurePursuit:
    """Pure pursuit (Coulter 1992): steer along the arc through the look-ahead point."""

    def __init__(self, planning_config: PlanningConfig, robot_config: RobotConfig):
        self.config = planning_config
        self.robot = robot_config

    def command(self, T_map_robot: np.ndarray, path_xy: np.ndarray) -> tuple[float, float]:
        """(v_mps, omega_radps) towards the look-ahead point of path_xy (last point = goal)."""
        cfg, robot = self.config, self.robot
        progress = project_on_path(path_xy, T_map_robot[:2])
        target_xy = point_at_arc_length(path_xy, progress.arc_length_m + cfg.lookahead_m)
        target_robot_xy = rotation(T_map_robot[2]).T @ (target_xy - T_map_robot[:2])
        dist_m = float(np.hypot(*target_robot_xy))
        if dist_m < 1e-6:
            return 0.0, 0.0
        alpha_rad = float(wrap_angle(np.arctan2(target_robot_xy[1], target_robot_xy[0])))
        omega_turn = float(np.clip(cfg.heading_gain * alpha_rad, -robot.max_omega_radps,
                                   robot.max_omega_radps))
        if abs(alpha_rad) > cfg.rotate_in_place_rad:
            return 0.0, omega_turn
        to_goal_m = progress.remaining_m + progress.distance_to_path_m
        v = robot.max_speed_mps * min(1.0, to_goal_m / cfg.slowdown_distance_m)
        v = max(v, min(cfg.min_speed_mps, robot.max_speed_mps))
        # curvature of the arc through the target: kappa = 2 sin(alpha) / L
        kappa = 2.0 * np.sin(alpha_rad) / dist_m
        omega = v * kappa
        if abs(omega) > robot.max_omega_radps:  # keep the arc, slow down
            v *= robot.max_omega_radps / abs(omega)
            omega = float(np.sign(omega) * robot.max_omega_radps)
        return float(v), float(omega)
