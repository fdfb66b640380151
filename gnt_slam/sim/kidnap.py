"""The kidnapped robot (Thrun et al., Probabilistic Robotics, sec. 8.3.3): the TRUE robot is
carried somewhere else without its odometry noticing. Ground-truth side only."""

from __future__ import annotations

import logging

import numpy as np

from gnt_slam.config import EventFaultsConfig
from gnt_slam.geometry import wrap_angle
from gnt_slam.world.model import World

log = logging.getLogger(__name__)

KIDNAP_TRIES = 64  # seeded directions tried before the distance is halved
KIDNAP_HALVINGS = 4


def kidnapped_pose(world: World, T_world_robot: np.ndarray, config: EventFaultsConfig,
                   radius_m: float, rng: np.random.Generator) -> np.ndarray | None:
    """A free pose ``kidnap_distance_m`` away in a seeded direction, turned by +-
    ``kidnap_rotation_rad``; the distance is halved when no direction is free; None if even
    then no pose is free (the robot stays where it is)."""
    distance_m = config.kidnap_distance_m
    turn_rad = config.kidnap_rotation_rad * rng.choice([-1.0, 1.0])
    for _ in range(KIDNAP_HALVINGS + 1):
        bearings = rng.uniform(-np.pi, np.pi, KIDNAP_TRIES)
        xy = T_world_robot[:2] + distance_m * np.column_stack([np.cos(bearings), np.sin(bearings)])
        free = np.flatnonzero(world.is_free(xy, radius_m))
        if free.size:
            x, y = xy[free[0]]
            return np.array([x, y, float(wrap_angle(T_world_robot[2] + turn_rad))])
        distance_m *= 0.5
    log.warning("kidnap: no free pose near %s; the robot stays", T_world_robot)
    return None
