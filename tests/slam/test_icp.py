"""ICP: known transforms, in-plane normals, data-driven covariance (corridor degeneracy)."""

import numpy as np
import pytest

from gnt_slam.config import GntSlamConfig
from gnt_slam.geometry import between, compose, transform_points
from gnt_slam.slam.icp import overlap_fraction, planar_normals, register_planar


def _room(rng, n=400):
    t = rng.uniform(0, 1, n)
    side = rng.integers(0, 4, n)
    corners = np.array([[0, 0], [6, 0], [6, 4], [0, 4], [0, 0]], float)
    pts = corners[side] + (corners[side + 1] - corners[side]) * t[:, None]
    box = np.column_stack([rng.uniform(2, 3, 60), np.full(60, 1.5)])  # an inner feature
    return np.vstack([pts, box]) + rng.normal(0, 0.003, (n + 60, 2))


def test_planar_normals_are_in_plane_and_perpendicular_to_a_wall():
    x = np.linspace(0, 5, 100)
    pts = np.column_stack([x, 0.3 * x + 1.0])
    n = planar_normals(pts, k=8)
    wall_dir = np.array([1.0, 0.3]) / np.hypot(1.0, 0.3)
    assert np.allclose(np.abs(n @ wall_dir), 0.0, atol=1e-6)
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0)


def test_icp_recovers_known_transform_on_simulated_scans():
    from gnt_slam.sim.laser import Laser
    from gnt_slam.world import load_world

    cfg = GntSlamConfig()
    world = load_world("office")
    laser = Laser(world, cfg.sim.laser, np.random.default_rng(3))
    T_w_a = np.array([3.0, 3.0, 0.5])  # inside a room: well constrained
    T_a_b = np.array([0.25, -0.08, np.radians(6.0)])
    T_w_b = compose(T_w_a, T_a_b)
    scan_a, scan_b = laser.scan(T_w_a), laser.scan(T_w_b)
    res = register_planar(scan_b.points_robot_xy(), scan_a.points_robot_xy(),
                          np.array([0.15, 0.0, 0.0]), [1.0, 0.5], 50)
    err = between(T_a_b, res.T_target_source)
    assert np.hypot(err[0], err[1]) < 0.01
    assert abs(np.degrees(err[2])) < 0.5
    assert res.fitness > 0.8


def test_covariance_from_data_not_constant_and_larger_along_corridor():
    rng = np.random.default_rng(0)
    x = rng.uniform(-10, 10, 600)
    y = np.where(rng.random(600) < 0.5, -1.0, 1.0)
    corridor = np.column_stack([x, y]) + rng.normal(0, 0.01, (600, 2))
    T = np.array([0.05, 0.02, 0.01])
    source = transform_points(np.array([0.0, 0.0, 0.0]), corridor[::2])
    res = register_planar(source, corridor, T, 0.5)
    var = np.diag(res.covariance)
    assert var[0] > 100 * var[1]  # along the corridor (x) far less certain than across (y)
    room = _room(rng)
    res_room = register_planar(room[::2], room, np.zeros(3), 0.5)
    assert not np.allclose(res_room.covariance, res_room.covariance[0, 0] * np.eye(3))
    assert np.all(np.linalg.eigvalsh(res_room.covariance) > 0)


def test_covariance_scales_with_residual_noise():
    rng = np.random.default_rng(1)
    clean = _room(rng)
    noisy_src = clean[::2] + rng.normal(0, 0.03, clean[::2].shape)
    r_clean = register_planar(clean[::2], clean, np.zeros(3), 0.5, sigma_floor_m=1e-4)
    r_noisy = register_planar(noisy_src, clean, np.zeros(3), 0.5, sigma_floor_m=1e-4)
    assert np.trace(r_noisy.covariance) > 10 * np.trace(r_clean.covariance)
    assert r_noisy.rmse_m > r_clean.rmse_m


def test_overlap_fraction_symmetric():
    rng = np.random.default_rng(2)
    room = _room(rng)
    assert overlap_fraction(room, room, np.zeros(3), 0.05) == pytest.approx(1.0)
    half = room[room[:, 0] < 3.0]
    assert overlap_fraction(half, room, np.zeros(3), 0.05) < 0.7


def test_simulated_corridor_covariance_larger_along_corridor():
    from gnt_slam.sim.laser import Laser
    from gnt_slam.world import load_world

    cfg = GntSlamConfig()
    world = load_world("office")  # the start pose looks along an east-west corridor
    laser = Laser(world, cfg.sim.laser, np.random.default_rng(4))
    T_a_b = np.array([0.2, 0.0, 0.0])
    a, b = laser.scan(world.start), laser.scan(compose(world.start, T_a_b))
    res = register_planar(b.points_robot_xy(), a.points_robot_xy(), T_a_b, 0.5)
    assert res.covariance[0, 0] > 4 * res.covariance[1, 1]


def test_tukey_kernel_ignores_points_the_target_never_saw():
    """A piece of wall only the source sees, 0.3-0.6 m in front of the target's wall,
    pairs with that wall's plane inside the search distance: least squares is pulled off the
    true pose, Tukey's biweight (weight 0 beyond c) is not."""
    rng = np.random.default_rng(4)
    target = _room(rng)
    T_true = np.array([0.1, -0.05, np.radians(3.0)])
    s = np.linspace(0.0, 1.0, 150)
    unseen = np.column_stack([0.3 + 0.3 * s, 0.5 + 2.5 * s]) + rng.normal(0, 0.003, (150, 2))
    T_source_target = between(T_true, np.zeros(3))
    source = np.vstack([transform_points(T_source_target, target[::2]),
                        transform_points(T_source_target, unseen)])
    errs = {}
    c_default = GntSlamConfig().slam.front_end.icp.tukey_c_m
    for c in (0.0, c_default):
        res = register_planar(source, target, np.zeros(3), [1.0, 0.5], 50, tukey_c_m=c)
        e = between(T_true, res.T_target_source)
        errs[c] = (np.hypot(*e[:2]), abs(np.degrees(e[2])))
    assert errs[c_default][0] < 0.01 and errs[c_default][1] < 0.2
    assert errs[0.0][0] > 0.05
