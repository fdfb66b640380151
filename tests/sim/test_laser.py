"""Laser raycaster: exact geometry, noise statistics, doorway, max range, dropouts."""

import numpy as np
import pytest

from gnt_slam.config import LaserConfig
from gnt_slam.sim.laser import Laser, beam_angles
from gnt_slam.world import world_from_dict

SQUARE = {"boundary": [[0, 0], [6, 0], [6, 6], [0, 6], [0, 0]], "start": [3.0, 3.0, 0.0]}


def expected_square_ranges(T, angles_world, size=6.0):
    """Distance from (x, y) to the walls of [0, size]^2 along each bearing (ray-box exit)."""
    c, s = np.cos(angles_world), np.sin(angles_world)
    with np.errstate(divide="ignore"):
        tx = np.where(c > 0, (size - T[0]) / c, np.where(c < 0, -T[0] / c, np.inf))
        ty = np.where(s > 0, (size - T[1]) / s, np.where(s < 0, -T[1] / s, np.inf))
    return np.minimum(tx, ty)


@pytest.mark.parametrize("T", [[3.0, 3.0, 0.0], [1.2, 4.7, 2.1], [5.5, 0.4, -1.0]])
def test_square_room_ranges_exact_without_noise(T):
    world = world_from_dict(SQUARE)
    cfg = LaserConfig(range_noise_std_m=0.0, fov_rad=2 * np.pi, n_beams=720, max_range_m=20.0)
    scan = Laser(world, cfg, np.random.default_rng(0)).scan(np.array(T))
    expected = expected_square_ranges(np.array(T), scan.angles_rad + T[2])
    np.testing.assert_allclose(scan.ranges_m, expected, rtol=0, atol=1e-9)


def test_beam_angles_cover_fov():
    angles = beam_angles(LaserConfig())
    assert len(angles) == 181 and angles[0] == pytest.approx(-np.pi / 2)
    assert np.diff(angles) == pytest.approx(np.full(180, np.pi / 180))
    full = beam_angles(LaserConfig(fov_rad=2 * np.pi, n_beams=360))
    assert full[-1] - full[0] == pytest.approx(2 * np.pi - np.pi / 180)


def test_noise_std_matches_sigma():
    world = world_from_dict(SQUARE)
    cfg = LaserConfig(range_noise_std_m=0.03, n_beams=181)
    laser = Laser(world, cfg, np.random.default_rng(42))
    T = np.array([3.0, 3.0, 0.3])
    truth = laser.true_ranges(T)
    errors = np.stack([laser.scan(T).ranges_m - truth for _ in range(300)])
    assert abs(errors.mean()) < 0.03 * 5 / np.sqrt(errors.size)
    assert errors.std() == pytest.approx(0.03, rel=0.02)


def test_max_range_returns_and_dropouts():
    world = world_from_dict(SQUARE)
    cfg = LaserConfig(max_range_m=2.0, dropout_prob=0.3)
    scan = Laser(world, cfg, np.random.default_rng(1)).scan(np.array([3.0, 3.0, 0.0]))
    finite = scan.ranges_m[np.isfinite(scan.ranges_m)]
    assert np.all(finite == 2.0)  # every wall is 3 m or more away: "no return" exactly
    assert np.isnan(scan.ranges_m).mean() == pytest.approx(0.3, abs=0.1)
    assert len(scan.points_robot_xy()) == 0


def test_beam_through_doorway_returns_far_wall():
    # two 4 x 4 rooms side by side; a 0.15 m wall at x = 4 with a 1 m door at y in [1.5, 2.5]
    doc = {
        "boundary": [[0, 0], [8, 0], [8, 4], [0, 4], [0, 0]],
        "obstacles": [
            [[3.925, 0], [4.075, 0], [4.075, 1.5], [3.925, 1.5], [3.925, 0]],
            [[3.925, 2.5], [4.075, 2.5], [4.075, 4], [3.925, 4], [3.925, 2.5]],
        ],
        "start": [1.0, 2.0, 0.0],
    }
    world = world_from_dict(doc)
    cfg = LaserConfig(range_noise_std_m=0.0)
    laser = Laser(world, cfg, np.random.default_rng(0))
    ranges = laser.true_ranges(np.array([1.0, 2.0, 0.0]))
    assert ranges[90] == pytest.approx(7.0, abs=1e-9)  # through the door to the far wall x = 8
    blocked = laser.true_ranges(np.array([1.0, 1.0, 0.0]))
    assert blocked[90] == pytest.approx(2.925, abs=1e-9)  # the wall beside the door


def test_scan_is_seeded():
    world = world_from_dict(SQUARE)
    a = Laser(world, LaserConfig(), np.random.default_rng(7)).scan(np.array([3.0, 3.0, 0.0]))
    b = Laser(world, LaserConfig(), np.random.default_rng(7)).scan(np.array([3.0, 3.0, 0.0]))
    np.testing.assert_array_equal(a.ranges_m, b.ranges_m)
