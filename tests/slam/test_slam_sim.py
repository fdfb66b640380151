"""SLAM in simulation: scripted loops on `loop` and `office` (the helper drives with true poses;
the mappers see only scans and odometry)."""

import numpy as np
import pytest

from gnt_slam.config import GntSlamConfig
from gnt_slam.eval.trajectory import ate_rmse
from gnt_slam.geometry import between, wrap_angle
from gnt_slam.slam import OdometryMapper, SlamMapper

LOOP_WAYPOINTS = [(0.9, 13.1), (19.1, 13.1), (19.1, 0.9), (0.9, 0.9), (0.9, 9.0)]
# office: east along the corridor to its end, back west, a loop through the middle room's two
# doorways, west to the start, then east again over the start (a same-direction revisit)
OFFICE_WAYPOINTS = [(22.5, 6.8), (14.5, 6.8), (14.5, 4.5), (9.5, 4.5), (9.5, 6.8), (1.5, 6.8),
                    (12.0, 6.8)]


def drive(world_name, waypoints, seed=0, max_steps=1500, inject=None):
    from gnt_slam.sim import Simulator
    from gnt_slam.world import load_world

    cfg = GntSlamConfig()
    world = load_world(world_name)
    sim = Simulator(world, cfg.sim, seed=seed)
    obs = sim.reset()
    slam = SlamMapper(cfg.slam, cfg.sim.laser.max_range_m)
    odom = OdometryMapper(cfg.slam, cfg.sim.laser.max_range_m)
    truth = []
    wp = 0
    for _ in range(max_steps):
        if slam.update(obs.scan, obs.T_odom_robot):
            truth.append(obs.T_world_robot.copy())
            if inject is not None and len(slam.keyframes) == inject[0]:
                inject[1](slam)
        odom.update(obs.scan, obs.T_odom_robot)
        goal = np.asarray(waypoints[wp])
        d = goal - obs.T_world_robot[:2]
        if np.hypot(*d) < 0.3:
            wp += 1
            if wp == len(waypoints):
                break
            continue
        err = wrap_angle(np.arctan2(d[1], d[0]) - obs.T_world_robot[2])
        v = 0.5 * max(0.0, np.cos(err)) ** 4
        obs = sim.step(v, 2.0 * err)
    truth = np.array(truth)
    est = np.array([k.T_map_robot for k in slam.keyframes])
    est_odom = np.array([k.T_map_robot for k in odom.keyframes])[: len(truth)]
    return slam, ate_rmse(est, truth), ate_rmse(est_odom[: len(truth)], truth[: len(est_odom)])


@pytest.mark.slow
@pytest.mark.parametrize("world_name, waypoints",
                         [("loop", LOOP_WAYPOINTS), ("office", OFFICE_WAYPOINTS)])
def test_slam_beats_odometry_and_closes_loop(world_name, waypoints):
    slam, ate, ate_odom = drive(world_name, waypoints)
    assert slam.stats.loop_closures_accepted >= 1
    assert ate <= 0.15
    assert ate <= 0.3 * ate_odom


@pytest.mark.slow
def test_injected_false_closure_is_absorbed():
    _, ate_clean, _ = drive("loop", LOOP_WAYPOINTS)

    def inject(slam):
        j = len(slam.keyframes) - 1
        info = np.diag([1 / 0.02**2, 1 / 0.02**2, 1 / 0.01**2])
        slam.add_loop_constraint(j - 40, j, between(np.zeros(3), np.array([2.0, 1.0, 1.0])),
                                 info)
        slam.optimise_and_rebuild()

    _, ate_bad, _ = drive("loop", LOOP_WAYPOINTS, inject=(100, inject))
    assert ate_bad <= 2 * max(ate_clean, 0.05)
