"""What a gap hides is the unknown space behind it, not the outside of the building.

A corridor whose far end is still unexplored, with a doorway into an unseen room. Unknown
space joins the outside of the building to the corridor's open end, so the outside of the
seen wall counts as reachable unknown; a faux gap on that wall (SLAM doubling it) must still
hide nothing, while the doorway's jamb hides the room.
"""

from types import SimpleNamespace

import numpy as np

from gnt_slam.config import PlanningConfig
from gnt_slam.explore.hidden import far_side, hidden_region, in_shadow, space_behind
from gnt_slam.gaps.types import Side
from gnt_slam.planning.grid_builder import GridBuilder
from tests.planning.conftest import grid_from_state, make_keyframes

WALLS = np.array([
    [0, 2, 20, 2],  # corridor top, open at x = 20
    [0, 0, 0, 2],  # the corridor's closed end
    [0, 0, 8, 0], [9, 0, 20, 0],  # corridor bottom with a doorway at x 8-9
    [6, 0, 6, -5], [6, -5, 12, -5], [12, -5, 12, 0],  # the room below the doorway
], dtype=float)


def _grid():
    poses = [(1.0 + 0.5 * k, 1.0, 0.0) for k in range(10)]  # x 1 .. 5.5, facing +x
    kfs = make_keyframes(WALLS, poses, n_beams=181, fov_rad=np.pi)
    builder = GridBuilder(PlanningConfig(), 8.0, 0.2)
    return builder.update(SimpleNamespace(keyframes=kfs, stats=SimpleNamespace(map_rebuilds=0)))


def test_a_gap_on_a_seen_wall_hides_nothing_a_doorway_hides_the_room():
    grid = _grid()
    robot_xy = np.array([5.5, 1.0])
    unseen = grid.unseen_reachable(grid.open_label_at(robot_xy))
    # the premise: the outside below the wall is reachable unknown (through the open end)
    below_wall = grid.world_to_cell(np.array([[4.0, -1.0]]))[0]
    assert unseen[below_wall[0], below_wall[1]]

    faux_xy = np.array([3.0, 0.0])  # a point of the seen bottom wall, the outside behind it
    faux = hidden_region(grid, faux_xy, robot_xy, Side.L, 8.0, unseen_mask=unseen)
    assert faux.unseen_m2 < 0.25  # ChaseConfig's min_hidden_area_m2: closed by the map
    behind = space_behind(grid, faux_xy, far_side(faux_xy, robot_xy, 8.0), 8.0)
    assert not behind.at(grid, below_wall[None])[0]

    jamb_xy = np.array([8.0, 0.0])  # the doorway's near jamb; the room lies below-left
    jamb = hidden_region(grid, jamb_xy, robot_xy, Side.R, 8.0, unseen_mask=unseen)
    assert jamb.unseen_m2 > 5.0  # most of the 6 x 5 m room is unseen
    room_cell = grid.world_to_cell(np.array([[7.0, -3.0]]))[0]
    far_xy = far_side(jamb_xy, robot_xy, 8.0)
    assert space_behind(grid, jamb_xy, far_xy, 8.0).at(grid, room_cell[None])[0]


def test_a_gap_hides_the_shadow_of_its_occluder_not_space_out_of_range():
    """A post (0.3 m square) in unknown space, seen from 3 m: behind it lies its shadow;
    beside it the unknown is merely unobserved (out of range, not behind anything)."""
    state = np.full((100, 100), -1, dtype=np.int8)  # 10 x 10 m, 0.1 m cells, unknown
    state[48:51, 48:51] = 100  # the post round (4.95, 4.95)
    grid = grid_from_state(state)
    robot_xy = np.array([2.0, 4.95])
    points = np.array([[7.0, 4.95], [9.0, 4.9], [7.0, 8.0], [4.0, 4.95]])
    np.testing.assert_array_equal(in_shadow(grid, robot_xy, points, 8.0),
                                  [True, True, False, False])
    # the post's upper corner, the occluded side anticlockwise (L): only its narrow shadow
    # counts, not the quarter-disc of unknown the wedge sweeps
    corner_xy = np.array([4.95, 5.1])
    region = hidden_region(grid, corner_xy, robot_xy, Side.L, 8.0)
    assert region.unseen_m2 < 0.5 * hidden_region(grid, corner_xy, robot_xy, Side.L, 8.0,
                                                  shadow=False).unseen_m2


def test_no_points_are_in_no_shadow():
    grid = grid_from_state(np.full((10, 10), -1, dtype=np.int8))
    assert in_shadow(grid, np.zeros(2), np.zeros((0, 2)), 8.0).shape == (0,)


def _in_shadow_by_hand(grid, from_xy, points_xy, r_max_m):
    """in_shadow's definition, point by point: march the ray of the point's angular bin at
    half-cell steps from two cells out; shadowed if it meets a wall more than a cell short."""
    res = grid.resolution_m
    n_bins = max(8, int(np.ceil(2.0 * np.pi * r_max_m / res)))
    out = []
    for p in points_xy:
        rel = p - from_xy
        dist = float(np.hypot(*rel))
        b = int(np.floor((np.arctan2(rel[1], rel[0]) + np.pi) / (2 * np.pi) * n_bins)) % n_bins
        theta = (b + 0.5) / n_bins * 2 * np.pi - np.pi
        hit = np.inf
        n_samples = int(np.floor((dist - 2 * res) / (0.5 * res))) + 1
        for radius in 2 * res + 0.5 * res * np.arange(max(n_samples, 0)):
            row, col, inside = grid.cells_of(np.array(from_xy[0] + radius * np.cos(theta)),
                                             np.array(from_xy[1] + radius * np.sin(theta)))
            if inside and grid.occupied[row, col]:
                hit = radius
                break
        out.append(dist > hit + res)
    return np.array(out)


def test_in_shadow_marches_far_rays_as_near_ones():
    """The rays are marched in rounds of doubling length: points out to 14 m, behind walls
    near and far, are judged as by one march per point."""
    rng = np.random.default_rng(3)
    state = np.where(rng.random((150, 150)) < 0.004, 100, 0).astype(np.int8)
    grid = grid_from_state(state)
    from_xy = grid.origin_xy + np.array([7.3, 7.1])
    points = from_xy + rng.uniform(-7.0, 7.0, size=(400, 2))
    points = np.vstack([points, from_xy + rng.uniform(-10.0, 10.0, size=(100, 2))])
    expected = _in_shadow_by_hand(grid, from_xy, points, 14.0)
    assert 0 < expected.sum() < len(expected)
    np.testing.assert_array_equal(in_shadow(grid, from_xy, points, 14.0), expected)


def test_the_space_behind_holds_in_the_cells_of_a_grown_grid():
    """Grids grow on one lattice (their origin moves by whole cells): the space behind a gap
    found on a grid reads the same room cells of a larger grid as a fresh search there."""
    grid = _grid()
    grown = type(grid)(np.pad(grid.state, ((12, 0), (7, 0)), constant_values=-1),
                       grid.origin_xy - 0.1 * np.array([7, 12]), grid.resolution_m,
                       grid.lethal_m)
    jamb_xy = np.array([8.03, 0.04])  # the doorway's jamb, off the cells' edges
    far_xy = far_side(jamb_xy, [5.5, 1.0], 8.0)
    found, fresh = space_behind(grid, jamb_xy, far_xy, 8.0), space_behind(grown, jamb_xy,
                                                                          far_xy, 8.0)
    cells = grown.world_to_cell(np.array([[7.0, -3.0], [10.5, -4.5], [4.0, 1.0]]))
    assert found.at(grown, cells).tolist() == fresh.at(grown, cells).tolist() == [
        True, True, False]  # the room, not the corridor
    assert (found.lo_in(grown) == fresh.lo_in(grown)).all()
