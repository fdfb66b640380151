"""The raster raycaster (grid marching) against the segment raycaster on the same cells."""

import numpy as np
import pytest

from gnt_slam.sim.grid_raycast import GridRaycaster
from gnt_slam.sim.raycast import SegmentRaycaster, make_raycaster
from gnt_slam.world import load_world


def _free_poses(world, n, seed=0):
    rng = np.random.default_rng(seed)
    xmin, ymin, xmax, ymax = world.bounds
    pts = np.column_stack([rng.uniform(xmin, xmax, 40 * n), rng.uniform(ymin, ymax, 40 * n)])
    pts = pts[world.is_free(pts, 0.2)][:n]
    return np.column_stack([pts, rng.uniform(-np.pi, np.pi, len(pts))])


def test_raster_world_gets_the_grid_raycaster_and_polygons_the_segments():
    assert isinstance(make_raycaster(load_world("apartment")), GridRaycaster)
    assert isinstance(make_raycaster(load_world("office")), SegmentRaycaster)


@pytest.mark.parametrize("n_beams", [181, 1006])
def test_grid_marching_agrees_with_segment_intersection_on_a_raster_world(n_beams):
    """Both see the same wall cells (the segments are the boundary of the free cells): ranges
    agree exactly for almost every beam; the few that differ graze a cell corner."""
    world = load_world("apartment")
    grid = make_raycaster(world)
    segments = SegmentRaycaster(world.segments_xy)
    angles = np.linspace(-np.pi / 2, np.pi / 2, n_beams)
    errors = []
    for T in _free_poses(world, 30):
        errors.append(np.abs(grid.cast(T[:2], angles + T[2], 8.0)
                             - segments.cast(T[:2], angles + T[2], 8.0)))
    err = np.concatenate(errors)
    assert np.median(err) < 1e-9
    assert np.mean(err > 0.01) < 0.03  # beams off by more than 1 cm
    assert np.mean(err > 0.10) < 0.005


def test_open_room_ranges_are_exact_distances_to_the_cell_edges():
    occupied = np.ones((40, 60), dtype=bool)
    occupied[10:30, 10:50] = False  # free: x in [1, 5) m, y in [1, 3) m at 0.1 m cells
    caster = GridRaycaster(occupied, np.zeros(2), 0.1)
    origin = np.array([2.0, 2.0])
    r = caster.cast(origin, np.array([0.0, np.pi / 2, np.pi, -np.pi / 2, np.pi / 4]), 8.0)
    np.testing.assert_allclose(r[:4], [3.0, 1.0, 1.0, 1.0], atol=1e-9)
    assert r[4] == pytest.approx(np.sqrt(2.0), abs=1e-9)  # the corner cell at (3, 3)
    assert caster.cast(origin, np.array([0.0]), 2.5)[0] == 2.5  # capped at max range
    outside = caster.cast(np.array([-1.0, -1.0]), np.array([0.0]), 8.0)
    assert outside[0] == 0.0  # an origin outside the raster is inside a wall


def test_raster_clearance_is_the_distance_to_the_nearest_wall_cell():
    world = load_world("apartment")
    poses = _free_poses(world, 50, seed=3)[:, :2]
    from gnt_slam.world.model import point_segment_distance

    exact = point_segment_distance(poses, world.segments_xy)
    np.testing.assert_allclose(world.clearance(poses), exact, atol=1e-6)
