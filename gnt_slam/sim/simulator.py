"""The simulator clock: unicycle robot, collision checking, odometry noise, the laser, faults.

Everything random draws from one numpy Generator seeded at construction, so a seed fixes a run.
Each ``step`` advances one fixed ``dt_s``: commands are clipped to the robot's limits, the exact
unicycle arc is integrated, and a move whose swept disc would touch a wall is not applied
(the robot stays put and the collision is counted).

Faults (``config.faults``, issue 14) draw from child generators spawned from that Generator (one
per fault; spawning does not advance its stream), so ``none`` reproduces the clean run bit for
bit and each fault alone changes only its own effect: the beam mixture and lost scans
(:mod:`~gnt_slam.sim.laser_faults`), wheel bias, slip spikes and a blocked robot's spinning
wheels (:mod:`~gnt_slam.sim.odometry_faults`), the laser's time offset (the scan is taken
``time_offset_s`` before the odometry reading it comes with) and the kidnap
(:mod:`~gnt_slam.sim.kidnap`).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from gnt_slam.config import SimConfig
from gnt_slam.geometry import unicycle_arc
from gnt_slam.scan import LaserScan
from gnt_slam.sim.kidnap import kidnapped_pose
from gnt_slam.sim.laser import Laser
from gnt_slam.sim.laser_faults import scan_is_lost
from gnt_slam.sim.odometry import apply_delta, odometry_delta, sample_delta
from gnt_slam.sim.odometry_faults import (
    collision_slip,
    odometry_faults_active,
    reported_arc,
    slip_spike,
)
from gnt_slam.sim.raycast import make_raycaster
from gnt_slam.world.model import World

log = logging.getLogger(__name__)

# one child generator each; "closures" is drawn by the mission's false-closure injector
FAULT_STREAMS = ("beams", "scans", "odometry", "kidnap", "closures")


@dataclass(frozen=True)
class SimObservation:
    scan: LaserScan
    T_odom_robot: np.ndarray  # noisy odometry pose (four-alpha model), starts at the true start
    T_world_robot: np.ndarray  # TRUE pose: never give to robot-side code
    collided: bool
    t_s: float
    # TRUE ranges along the evaluation's fan (Simulator.eval_fan_rad) from T_world_robot, cast
    # with the scan; None when not asked for, or the scan was taken elsewhere (time offset)
    eval_ranges_m: np.ndarray | None = None


@dataclass(frozen=True)
class KidnapEvent:
    """Ground truth of a kidnap, for the evaluation: after ``step`` the robot was moved."""

    step: int
    T_world_before: np.ndarray
    T_world_after: np.ndarray


class Simulator:
    """Simulator(world, config.sim, seed).reset() / .step(v_mps, omega_radps) -> SimObservation."""

    def __init__(self, world: World, config: SimConfig, seed: int = 0):
        self.world = world
        self.config = config
        self.seed = seed
        self.raycaster = make_raycaster(world)  # built once: a raster's distance field
        self.eval_fan_rad: np.ndarray | None = None  # bearings cast for the evaluation (Laser)
        self.reset()

    def reset(self) -> SimObservation:
        self.rng = np.random.default_rng(self.seed)
        self.fault_rng = dict(zip(FAULT_STREAMS, self.rng.spawn(len(FAULT_STREAMS)), strict=True))
        faults = self.config.faults
        self.laser = Laser(self.world, self.config.laser, self.rng, self.raycaster,
                           faults.laser, self.fault_rng["beams"])
        self.laser.eval_fan_rad = self.eval_fan_rad
        self.T_world_robot = self.world.start.copy()
        self.T_odom_robot = self.world.start.copy()
        self.t_s = 0.0
        self.steps = 0
        self.collisions = 0
        self.path_length_m = 0.0
        self.scans_lost = 0
        self.slip_spikes = 0
        self.kidnaps: list[KidnapEvent] = []
        return self._observe(collided=False, T_scan=self.T_world_robot)

    def step(self, v_mps: float, omega_radps: float) -> SimObservation:
        robot, dt_s = self.config.robot, self.config.dt_s
        v = float(np.clip(v_mps, -robot.max_speed_mps, robot.max_speed_mps))
        omega = float(np.clip(omega_radps, -robot.max_omega_radps, robot.max_omega_radps))
        # sample the swept arc at most half a radius apart so no wall slips between checks
        n_checks = max(1, int(np.ceil(abs(v) * dt_s / (0.5 * robot.radius_m))))
        t_check_s = dt_s * np.arange(1, n_checks + 1) / n_checks
        T_prev = self.T_world_robot
        arc = unicycle_arc(T_prev, v, omega, t_check_s)
        collided = not bool(self.world.is_free(arc[:, :2], robot.radius_m).all())
        if collided:
            self.collisions += 1
            log.debug("collision at t=%.2f s, pose %s", self.t_s, self.T_world_robot)
            self._odometry_blocked(v, omega)
        else:
            T_new = arc[-1]
            self._odometry_free(T_prev, T_new, v, omega)
            self.path_length_m += abs(v) * dt_s  # arc length of the unicycle path
            self.T_world_robot = T_new
        self.t_s += dt_s
        self.steps += 1
        kidnapped = self._maybe_kidnap()
        T_scan = self._scan_pose(T_prev, v, omega, moved=not collided and not kidnapped)
        return self._observe(collided, T_scan)

    # --- odometry ------------------------------------------------------------------------
    def _odometry_free(self, T_prev: np.ndarray, T_new: np.ndarray, v: float,
                       omega: float) -> None:
        """Integrate the noisy odometry of a free step (with the wheel faults, if any)."""
        f, dt_s = self.config.faults.odometry, self.config.dt_s
        if not odometry_faults_active(f):
            delta = odometry_delta(T_prev, T_new)  # the clean simulator, bit for bit
        else:
            arc_m, dtheta_rad = reported_arc(v * dt_s, omega * dt_s, f)
            extra_m, extra_rad = slip_spike(abs(v) * dt_s, f, self.fault_rng["odometry"])
            self.slip_spikes += int(extra_m != 0.0 or extra_rad != 0.0)
            arc_m += np.sign(v) * extra_m
            delta = self._reported_delta(T_prev, arc_m, dtheta_rad + extra_rad)
        noisy = sample_delta(delta, self.config.odometry, self.rng)
        self.T_odom_robot = apply_delta(self.T_odom_robot, noisy)

    def _odometry_blocked(self, v: float, omega: float) -> None:
        """A blocked robot stays put; with ``collision_slip_fraction`` its wheels still turn
        and the odometry reports part of the commanded motion."""
        f, dt_s = self.config.faults.odometry, self.config.dt_s
        if f.collision_slip_fraction <= 0.0:
            return
        arc_m, dtheta_rad = collision_slip(v * dt_s, omega * dt_s, f, self.fault_rng["odometry"])
        delta = self._reported_delta(self.T_world_robot, *reported_arc(arc_m, dtheta_rad, f))
        noisy = sample_delta(delta, self.config.odometry, self.fault_rng["odometry"])
        self.T_odom_robot = apply_delta(self.T_odom_robot, noisy)

    def _reported_delta(self, T_prev: np.ndarray, arc_m: float, dtheta_rad: float) -> np.ndarray:
        """[rot1, trans, rot2] of the unicycle arc (arc_m, dtheta_rad) from T_prev."""
        dt_s = self.config.dt_s
        T_reported = unicycle_arc(T_prev, arc_m / dt_s, dtheta_rad / dt_s, np.array([dt_s]))[0]
        return odometry_delta(T_prev, T_reported)

    # --- events and the laser --------------------------------------------------------------
    def _maybe_kidnap(self) -> bool:
        ev = self.config.faults.events
        if ev.kidnap_at_step is None or self.steps != ev.kidnap_at_step:
            return False
        T_after = kidnapped_pose(self.world, self.T_world_robot, ev, self.config.robot.radius_m,
                                 self.fault_rng["kidnap"])
        if T_after is None:
            return False
        log.info("kidnap after step %d: %s -> %s", self.steps, self.T_world_robot, T_after)
        self.kidnaps.append(KidnapEvent(self.steps, self.T_world_robot.copy(), T_after.copy()))
        self.T_world_robot = T_after
        return True

    def _scan_pose(self, T_prev: np.ndarray, v: float, omega: float, moved: bool) -> np.ndarray:
        """Where the laser was when the scan was taken: ``time_offset_s`` before now."""
        offset_s = self.config.faults.laser.time_offset_s
        if offset_s <= 0.0 or not moved:
            return self.T_world_robot
        dt_s = self.config.dt_s
        return unicycle_arc(T_prev, v, omega, np.array([dt_s - offset_s]))[0]

    def _observe(self, collided: bool, T_scan: np.ndarray) -> SimObservation:
        scan = self.laser.scan(T_scan, stamp_s=self.t_s)
        if scan_is_lost(self.config.faults.laser, self.fault_rng["scans"]):
            self.scans_lost += 1
            scan = LaserScan(np.full_like(scan.ranges_m, np.nan), scan.angles_rad,
                             scan.max_range_m, scan.stamp_s)
        at_robot = self.eval_fan_rad is not None and np.array_equal(T_scan, self.T_world_robot)
        return SimObservation(
            scan=scan, T_odom_robot=self.T_odom_robot.copy(),
            T_world_robot=self.T_world_robot.copy(), collided=collided, t_s=self.t_s,
            eval_ranges_m=self.laser.eval_ranges_m if at_robot else None,
        )
