"""Simulator faults (issue 14): each against an independent computation or a known answer."""

import numpy as np
import pytest
from scipy import stats

from gnt_slam.config import (
    FaultsConfig,
    LaserConfig,
    LaserFaultsConfig,
    OdometryNoiseConfig,
    SimConfig,
    SlamConfig,
)
from gnt_slam.geometry import unicycle_arc
from gnt_slam.scan import LaserScan
from gnt_slam.sim import Simulator
from gnt_slam.sim.laser import Laser
from gnt_slam.sim.laser_faults import sample_short_range
from gnt_slam.slam import SlamMapper
from gnt_slam.world import world_from_dict

ROOM = {"boundary": [[0, 0], [10, 0], [10, 4], [0, 4], [0, 0]], "start": [1.0, 2.0, 0.0]}
HALL = {"boundary": [[0, 0], [60, 0], [60, 20], [0, 20], [0, 0]], "start": [2.0, 10.0, 0.0]}
NOISELESS = OdometryNoiseConfig(alpha1=0.0, alpha2=0.0, alpha3=0.0, alpha4=0.0)


def sim_config(**faults) -> SimConfig:
    """Noise-free odometry and laser, with the given FaultsConfig sections."""
    return SimConfig(odometry=NOISELESS, laser=LaserConfig(range_noise_std_m=0.0),
                     faults=FaultsConfig.model_validate(faults))


def test_no_return_beams_report_max_range_and_never_enter_the_point_map():
    world = world_from_dict(ROOM)
    for as_inf, expected in ((False, 8.0), (True, np.inf)):
        cfg = sim_config(laser={"no_return_prob": 1.0, "no_return_as_inf": as_inf})
        obs = Simulator(world, cfg, seed=1).reset()
        assert np.all(obs.scan.ranges_m == expected)  # every beam of the 10 x 4 room hits
        assert obs.scan.points_robot_xy().shape == (0, 2)
        slam = SlamMapper(SlamConfig(), 8.0)
        slam.update(obs.scan, obs.T_odom_robot)
        assert len(slam.keyframes) == 1 and len(slam.point_map.points_xy) == 0


def test_no_return_share_is_the_mixture_weight():
    """z_max share of beams that hit: the component drawn after z_short and z_rand."""
    world = world_from_dict(ROOM)
    faults = LaserFaultsConfig(no_return_prob=0.2, short_prob=0.1, random_prob=0.05)
    laser = Laser(world, LaserConfig(), np.random.default_rng(0), faults=faults,
                  fault_rng=np.random.default_rng(1))
    ranges = np.concatenate([laser.scan(np.array([5.0, 2.0, 0.3])).ranges_m for _ in range(200)])
    share = np.mean(ranges == 8.0)
    assert share == pytest.approx(0.2, abs=0.01)  # 36200 beams: 1 sigma = 0.002


def test_short_returns_follow_the_truncated_exponential():
    """Eq. 6.7 of Probabilistic Robotics, checked with scipy's truncexpon (KS test)."""
    rate, r = 0.5, 5.0
    z = sample_short_range(np.full(20000, r), rate, np.random.default_rng(4))
    assert z.max() <= r and z.min() >= 0.0
    ks = stats.kstest(z, stats.truncexpon(b=rate * r, scale=1.0 / rate).cdf)
    assert ks.pvalue > 0.01


def test_short_returns_are_shorter_than_the_wall():
    world = world_from_dict(ROOM)
    clean = Simulator(world, sim_config(), seed=2).reset().scan.ranges_m
    short = Simulator(world, sim_config(laser={"short_prob": 1.0}), seed=2).reset().scan.ranges_m
    assert np.all(short <= clean + 1e-12) and np.mean(short < clean - 0.05) > 0.5


def test_wheel_radius_bias_drifts_straight_odometry_by_the_configured_percentage():
    sim = Simulator(world_from_dict(HALL), sim_config(odometry={"wheel_radius_error": 0.02}), 0)
    sim.reset()
    for _ in range(200):
        obs = sim.step(0.5, 0.0)  # 20 m straight along +x
    travelled_m = obs.T_world_robot[0] - 2.0
    assert travelled_m == pytest.approx(20.0, abs=1e-9)
    assert obs.T_odom_robot[0] - 2.0 == pytest.approx(1.02 * travelled_m, rel=1e-9)
    assert obs.T_odom_robot[1] == pytest.approx(10.0, abs=1e-9)


def test_track_width_error_scales_rotation_and_radius_difference_curves():
    world = world_from_dict(HALL)
    sim = Simulator(world, sim_config(odometry={"wheel_radius_error": 0.01,
                                                "track_width_error": 0.03}), 0)
    sim.reset()
    for _ in range(10):
        obs = sim.step(0.0, 0.5)  # 1 rad on the spot
    assert obs.T_world_robot[2] == pytest.approx(1.0, abs=1e-12)
    assert obs.T_odom_robot[2] == pytest.approx(1.01 / 1.03, rel=1e-9)
    # E_d: the right wheel travels (1 + e_d / 2) s, the left (1 - e_d / 2) s: heading e_d s / b
    sim = Simulator(world, sim_config(odometry={"wheel_radius_difference": 0.01,
                                                "track_width_m": 0.4}), 0)
    sim.reset()
    for _ in range(20):
        obs = sim.step(0.5, 0.0)  # 2 m
    assert obs.T_odom_robot[2] == pytest.approx(0.01 * 2.0 / 0.4, rel=1e-9)


def test_a_blocked_robot_reports_slip_not_zero_motion():
    world = world_from_dict(ROOM)
    for fraction in (0.0, 0.5):
        sim = Simulator(world, sim_config(odometry={"collision_slip_fraction": fraction}), 0)
        sim.reset()
        for _ in range(120):  # the wall stops it at x = 9.8 after ~88 steps
            obs = sim.step(0.5, 0.0)
        assert obs.collided and obs.T_world_robot[0] <= 9.8
        slip_m = obs.T_odom_robot[0] - obs.T_world_robot[0]
        if fraction == 0.0:
            assert slip_m == pytest.approx(0.0, abs=1e-9)
        else:  # ~30 blocked steps, each U(0, 0.5) x 0.1 m: about 0.75 m
            assert 0.3 < slip_m < 1.5


def test_slip_spikes_only_add_travel():
    sim = Simulator(world_from_dict(HALL), sim_config(odometry={"slip_prob": 0.2,
                                                               "slip_rotation_std_rad": 0.0}), 3)
    sim.reset()
    for _ in range(100):
        obs = sim.step(0.5, 0.0)
    extra_m = obs.T_odom_robot[0] - obs.T_world_robot[0]
    assert sim.slip_spikes > 5
    assert 0.0 < extra_m <= sim.slip_spikes * 0.5 * 0.1 + 1e-9  # each at most f x 0.1 m


def test_time_offset_scans_from_the_earlier_pose():
    world = world_from_dict(ROOM)
    cfg = sim_config(laser={"time_offset_s": 0.05})
    sim = Simulator(world, cfg, seed=0)
    sim.reset()
    obs = sim.step(0.5, 0.8)
    T_then = unicycle_arc(world.start, 0.5, 0.8, np.array([0.15]))[0]  # 0.2 s - 0.05 s
    expected = Laser(world, cfg.laser, np.random.default_rng(0)).true_ranges(T_then)
    np.testing.assert_allclose(obs.scan.ranges_m, expected, atol=1e-12)
    assert obs.t_s == pytest.approx(0.2)


def test_time_offset_must_be_less_than_a_step():
    with pytest.raises(ValueError, match="time_offset_s"):
        SimConfig(faults=FaultsConfig(laser=LaserFaultsConfig(time_offset_s=0.2)))


def test_lost_scans_are_skipped_and_odometry_carries_the_estimate():
    sim = Simulator(world_from_dict(ROOM), SimConfig(), seed=0)
    obs = sim.reset()
    slam = SlamMapper(SlamConfig(), 8.0)
    slam.update(obs.scan, obs.T_odom_robot)
    for _ in range(30):  # 3 m: seven keyframes would be due
        obs = sim.step(0.5, 0.05)
        lost = LaserScan(np.full_like(obs.scan.ranges_m, np.nan), obs.scan.angles_rad, 8.0)
        assert not lost.has_readings()
        slam.update(lost, obs.T_odom_robot)
    assert len(slam.keyframes) == 1 and slam.stats.scans_skipped == 30
    np.testing.assert_allclose(slam.T_map_robot, obs.T_odom_robot, atol=1e-9)


def test_scan_dropout_delivers_empty_scans():
    sim = Simulator(world_from_dict(ROOM), sim_config(laser={"scan_dropout_prob": 0.3}), 0)
    sim.reset()
    lost = [not sim.step(0.1, 0.0).scan.has_readings() for _ in range(400)]
    assert np.mean(lost) == pytest.approx(0.3, abs=0.07)


def test_kidnap_moves_the_truth_not_the_odometry():
    world = world_from_dict(HALL)
    cfg = sim_config(events={"kidnap_at_step": 5, "kidnap_distance_m": 1.5})
    sim = Simulator(world, cfg, seed=7)
    sim.reset()
    poses = [(o.T_world_robot, o.T_odom_robot) for o in (sim.step(0.5, 0.0) for _ in range(6))]
    (true4, odom4), (true5, odom5) = poses[3], poses[4]
    assert np.hypot(*(true5[:2] - true4[:2])) == pytest.approx(1.5, abs=0.2)  # 1.5 m +- a step
    assert np.hypot(*(odom5[:2] - odom4[:2])) == pytest.approx(0.1, abs=1e-9)
    assert len(sim.kidnaps) == 1 and sim.kidnaps[0].step == 5
