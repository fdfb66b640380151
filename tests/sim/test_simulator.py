"""Unicycle simulator: kinematics, limits, collisions, odometry noise statistics, seeding."""

import numpy as np
import pytest

from gnt_slam.config import OdometryNoiseConfig, SimConfig
from gnt_slam.geometry import unicycle_arc
from gnt_slam.sim import Simulator
from gnt_slam.sim.odometry import apply_delta, delta_std, odometry_delta, sample_delta
from gnt_slam.world import world_from_dict

ROOM = {"boundary": [[0, 0], [10, 0], [10, 4], [0, 4], [0, 0]], "start": [1.0, 2.0, 0.0]}


def test_straight_drive_path_length_and_collision_at_the_wall():
    sim = Simulator(world_from_dict(ROOM), SimConfig(), seed=0)
    sim.reset()
    for _ in range(200):  # 0.5 m/s * 0.2 s = 0.1 m per step; the wall stops it at x = 9.8
        obs = sim.step(1.0, 0.0)  # clipped to max_speed_mps = 0.5
    assert 9.7 <= obs.T_world_robot[0] <= 10.0 - 0.2  # radius 0.2 m
    assert sim.collisions > 100 and obs.collided
    assert sim.path_length_m == pytest.approx(obs.T_world_robot[0] - 1.0, abs=1e-9)
    assert obs.t_s == pytest.approx(200 * 0.2)


def test_unicycle_arc_closes_a_circle():
    T0 = np.array([1.0, 2.0, 0.3])
    T = unicycle_arc(T0, 0.5, 1.0, np.array([2 * np.pi]))[0]
    np.testing.assert_allclose(T, T0, atol=1e-12)


def test_odometry_delta_round_trip():
    T0, T1 = np.array([1.0, 2.0, 0.3]), np.array([1.5, 2.4, 1.0])
    np.testing.assert_allclose(apply_delta(T0, odometry_delta(T0, T1)), T1, atol=1e-12)
    back = np.array([0.5, 2.0, 0.0])  # reversing: small rotations, negative translation
    d = odometry_delta(np.array([1.0, 2.0, 0.0]), back)
    np.testing.assert_allclose(d, [0.0, -0.5, 0.0], atol=1e-12)


def test_odometry_noise_statistics_match_alphas():
    noise = OdometryNoiseConfig(alpha1=0.1, alpha2=0.05, alpha3=0.08, alpha4=0.02)
    delta = np.array([0.2, 0.5, -0.1])
    samples = sample_delta(delta, noise, np.random.default_rng(3), size=40000)
    expected = [0.1 * 0.2 + 0.05 * 0.5, 0.08 * 0.5 + 0.02 * 0.3, 0.1 * 0.1 + 0.05 * 0.5]
    np.testing.assert_allclose(delta_std(delta, noise), expected)
    np.testing.assert_allclose((samples - delta).std(axis=0), expected, rtol=0.02)
    np.testing.assert_allclose((samples - delta).mean(axis=0), 0.0, atol=0.002)


def test_odometry_drifts_but_truth_does_not():
    sim = Simulator(world_from_dict(ROOM), SimConfig(), seed=5)
    sim.reset()
    for _ in range(40):
        obs = sim.step(0.4, 0.1)
    truth = unicycle_arc(np.array([1.0, 2.0, 0.0]), 0.4, 0.1, np.array([8.0]))[0]
    np.testing.assert_allclose(obs.T_world_robot, truth, atol=1e-9)
    assert 0.0 < np.linalg.norm(obs.T_odom_robot[:2] - truth[:2]) < 1.0


def test_same_seed_same_run_and_reset_restarts():
    world = world_from_dict(ROOM)
    runs = []
    for _ in range(2):
        sim = Simulator(world, SimConfig(), seed=11)
        sim.reset()
        runs.append([sim.step(0.3, 0.2).T_odom_robot for _ in range(10)])
    np.testing.assert_array_equal(runs[0], runs[1])
    first = sim.reset()
    np.testing.assert_array_equal(first.T_odom_robot, world.start)
    assert sim.collisions == 0 and sim.path_length_m == 0.0
    np.testing.assert_array_equal(sim.step(0.3, 0.2).T_odom_robot, runs[0][0])


def test_the_evaluation_fan_is_cast_with_the_scan_and_gives_the_same_ranges():
    world = world_from_dict(ROOM)
    plain = Simulator(world, SimConfig(), seed=3)
    fanned = Simulator(world, SimConfig(), seed=3)
    fanned.eval_fan_rad = np.linspace(-np.pi / 2, np.pi / 2, 301)
    obs_plain, obs_fanned = plain.reset(), fanned.reset()
    for _ in range(15):
        obs_plain, obs_fanned = plain.step(0.4, 0.3), fanned.step(0.4, 0.3)
        # the scan's noise draws are untouched by the extra rays ...
        np.testing.assert_array_equal(obs_plain.scan.ranges_m, obs_fanned.scan.ranges_m)
        T = obs_fanned.T_world_robot
        alone = fanned.raycaster.cast(T[:2], fanned.eval_fan_rad + T[2],
                                      SimConfig().laser.max_range_m)
        # ... and the fan's ranges are those of a cast of its own
        np.testing.assert_array_equal(obs_fanned.eval_ranges_m, alone)
    assert obs_plain.eval_ranges_m is None


def test_the_evaluation_fan_is_not_offered_for_a_scan_taken_elsewhere():
    config = SimConfig()
    config.faults.laser.time_offset_s = 0.05  # the scan is taken before the robot's pose
    sim = Simulator(world_from_dict(ROOM), config, seed=3)
    sim.eval_fan_rad = np.linspace(-np.pi / 2, np.pi / 2, 31)
    sim.reset()
    assert sim.step(0.4, 0.0).eval_ranges_m is None
