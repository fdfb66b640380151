"""Simulator (ground truth side): laser raycaster, robot kinematics, odometry noise, clock."""

from gnt_slam.sim.laser import Laser
from gnt_slam.sim.simulator import SimObservation, Simulator

__all__ = ["Laser", "SimObservation", "Simulator"]
