"""The simulator clock: unicycle robot, collision checking, odometry noise and the laser.

Everything random draws from one numpy Generator seeded at construction, so a seed fixes a run.
Each ``step`` advances one fixed ``dt_s``: commands are clipped to the robot's limits, the exact
unicycle arc is integrated, and a move whose swept disc would touch a wall is not applied
(the robot stays put and the collision is counted).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from gnt_slam.config import SimConfig
from gnt_slam.geometry import unicycle_arc
from gnt_slam.scan import LaserScan
from gnt_slam.sim.laser import Laser
from gnt_slam.sim.odometry import apply_delta, odometry_delta, sample_delta
from gnt_slam.sim.raycast import make_raycaster
from gnt_slam.world.model import World

log = logging.getLogger(__name__)

@dataclass(frozen=True)
class SimObservation:
    scan: LaserScan
    T_odom_robot: np.ndarray  # noisy odometry pose (four-alpha model), starts at the true start
    T_world_robot: np.ndarray  # TRUE pose: never give to robot-side code
    collided: bool
    t_s: float


class Simulator:
    """Simulator(world, config.sim, seed).reset() / .step(v_mps, omega_radps) -> SimObservation."""

    def __init__(self, world: World, config: SimConfig, seed: int = 0):
        self.world = world
        self.config = config
        self.seed = seed
        self.raycaster = make_raycaster(world)  # built once: a raster's distance field
        self.reset()

    def reset(self) -> SimObservation:
        self.rng = np.random.default_rng(self.seed)
        self.laser = Laser(self.world, self.config.laser, self.rng, self.raycaster)
        self.T_world_robot = self.world.start.copy()
        self.T_odom_robot = self.world.start.copy()
        self.t_s = 0.0
        self.steps = 0
        self.collisions = 0
        self.path_length_m = 0.0
        return self._observe(collided=False)

    def step(self, v_mps: float, omega_radps: float) -> SimObservation:
        robot, dt_s = self.config.robot, self.config.dt_s
        v = float(np.clip(v_mps, -robot.max_speed_mps, robot.max_speed_mps))
        omega = float(np.clip(omega_radps, -robot.max_omega_radps, robot.max_omega_radps))
        # sample the swept arc at most half a radius apart so no wall slips between checks
        n_checks = max(1, int(np.ceil(abs(v) * dt_s / (0.5 * robot.radius_m))))
        t_check_s = dt_s * np.arange(1, n_checks + 1) / n_checks
        arc = unicycle_arc(self.T_world_robot, v, omega, t_check_s)
        collided = not bool(self.world.is_free(arc[:, :2], robot.radius_m).all())
        if collided:
            self.collisions += 1
            log.debug("collision at t=%.2f s, pose %s", self.t_s, self.T_world_robot)
        else:
            T_new = arc[-1]
            delta = odometry_delta(self.T_world_robot, T_new)
            noisy = sample_delta(delta, self.config.odometry, self.rng)
            self.T_odom_robot = apply_delta(self.T_odom_robot, noisy)
            self.path_length_m += abs(v) * dt_s  # arc length of the unicycle path
            self.T_world_robot = T_new
        self.t_s += dt_s
        self.steps += 1
        return self._observe(collided)

    def _observe(self, collided: bool) -> SimObservation:
        scan = self.laser.scan(self.T_world_robot, stamp_s=self.t_s)
        return SimObservation(
            scan=scan, T_odom_robot=self.T_odom_robot.copy(),
            T_world_robot=self.T_world_robot.copy(), collided=collided, t_s=self.t_s,
        )
