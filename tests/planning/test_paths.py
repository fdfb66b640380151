"""Dijkstra distance field, path extraction and shortcutting against geometric answers."""

import numpy as np
import pytest

from gnt_slam.planning.occupancy import OccupancyGrid
from gnt_slam.planning.paths import DistanceField, simplify_path

RES = 0.1


def _octile_m(d_xy):
    d = np.abs(np.asarray(d_xy, dtype=float))
    return d.max(axis=-1) + (np.sqrt(2) - 1) * d.min(axis=-1)


def _length(path_xy):
    return float(np.hypot(*np.diff(path_xy, axis=0).T).sum())


def _tangent_arc_tangent_m(p_xy, q_xy, centre_xy, r_m):
    """Shortest path from p to q over the top of a disc (both tangent points on its top)."""
    def tangent(a_xy):
        v = a_xy - centre_xy
        d = np.hypot(*v)
        return np.sqrt(d * d - r_m * r_m), np.arctan2(v[1], v[0]), np.arccos(r_m / d)

    t1, a1, b1 = tangent(p_xy)
    t2, a2, b2 = tangent(q_xy)
    arc_rad = ((a1 - b1) - (a2 + b2)) % (2 * np.pi)
    return t1 + t2 + r_m * arc_rad


def _walled_room(scene, planning_config):
    """10 x 10 room with a wall x = 5.05 from y = 0 up to y = 7; seen from five poses."""
    segs = np.vstack([scene.box(0.05, 0.05, 9.95, 9.95), [[5.05, 0.05, 5.05, 7.05]]])
    poses = [(2, 2, 0), (8, 2, 0), (5, 8.5, 0), (2, 8, 0), (8, 8, 0)]
    kfs = scene.keyframes(segs, poses, n_beams=720)
    return OccupancyGrid.from_keyframes(kfs, planning_config, 8.0, 0.2)


def test_open_room_lengths_are_octile_distances(scene, planning_config):
    state = np.zeros((60, 60), dtype=np.int8)
    grid = scene.grid_from_state(state)
    start_xy = np.array([1.05, 1.05])
    field = DistanceField(grid, planning_config, start_xy)
    targets_xy = np.array([[5.05, 1.05], [5.05, 5.05], [2.05, 4.55], [4.05, 1.55]])
    assert np.allclose(field.at(targets_xy), _octile_m(targets_xy - start_xy), atol=1e-6)


def test_path_around_wall_matches_geometry(scene, planning_config):
    cfg = planning_config.model_copy(update={"wall_penalty": 0.0})
    grid = _walled_room(scene, cfg)
    start_xy, goal_xy = np.array([2.0, 2.0]), np.array([8.0, 2.0])
    field = DistanceField(grid, cfg, start_xy)
    # shortest way round the wall end (5.05, 7.05) at the inflation distance (cells count as
    # traversable strictly beyond it: half a cell more on average)
    corner_xy = np.array([5.05, 7.05 + grid.inflation_m + 0.5 * RES])
    octile = _octile_m(corner_xy - start_xy) + _octile_m(goal_xy - corner_xy)
    assert field.at(goal_xy[None])[0] == pytest.approx(octile, abs=2 * RES)
    path_xy = simplify_path(field.path_to_cell(field.snap_goal(goal_xy, 0.5)), grid, cfg)
    # Euclidean shortest path: tangent, arc over the inflated wall end, tangent
    euclid = _tangent_arc_tangent_m(start_xy, goal_xy, np.array([5.05, 7.05]),
                                    grid.inflation_m + 0.5 * RES)
    assert _length(path_xy) == pytest.approx(euclid, abs=2 * RES)
    assert len(path_xy) <= 8  # from ~120 raw cells


def _dense(path_xy, step_m=0.02):
    pieces = [np.linspace(a, b, max(2, int(np.ceil(np.hypot(*(b - a)) / step_m))))
              for a, b in zip(path_xy[:-1], path_xy[1:], strict=True)]
    return np.concatenate(pieces)


def test_path_never_crosses_occupied_or_inflated_cells(scene, planning_config):
    grid = _walled_room(scene, planning_config)
    field = DistanceField(grid, planning_config, np.array([1.0, 1.0]))
    rng = np.random.default_rng(3)
    goals_xy = rng.uniform(0.5, 9.5, size=(30, 2))
    n_checked = 0
    for goal_xy in goals_xy:
        cell = field.snap_goal(goal_xy, planning_config.goal_snap_radius_m)
        if cell is None:
            continue
        raw_xy = field.path_to_cell(cell)
        path_xy = simplify_path(raw_xy, grid, planning_config)
        assert grid.traversable_mask(_dense(raw_xy[1:])).all()
        assert grid.traversable_mask(_dense(path_xy[1:])).all()
        assert _length(path_xy) <= _length(raw_xy) + 1e-9
        n_checked += 1
    assert n_checked >= 20


def test_wall_penalty_keeps_path_off_the_inflation_boundary(scene, planning_config):
    grid = _walled_room(scene, planning_config)
    start_xy, goal_xy = np.array([2.0, 2.0]), np.array([8.0, 2.0])
    clearances = {}
    for penalty in (0.0, 2.0):
        cfg = planning_config.model_copy(update={"wall_penalty": penalty})
        field = DistanceField(grid, cfg, start_xy)
        path_xy = simplify_path(field.path_to_cell(field.snap_goal(goal_xy, 0.5)), grid, cfg)
        clearances[penalty] = grid.clearance_at(_dense(path_xy)).min()
    assert clearances[2.0] > clearances[0.0] + RES


def test_start_inside_inflation_escapes(scene, planning_config):
    grid = _walled_room(scene, planning_config)
    start_xy = np.array([0.25, 5.0])  # 0.2 m from the wall: inside the 0.3 m inflation
    assert not grid.traversable_mask(start_xy[None])[0]
    field = DistanceField(grid, planning_config, start_xy)
    assert field.valid
    assert np.isfinite(field.at([[3.0, 5.0]])[0])
    path_xy = field.path_to_cell(field.snap_goal(np.array([3.0, 5.0]), 0.5))
    assert np.allclose(path_xy[0], start_xy)


def test_unreachable_and_outside(scene, planning_config):
    grid = _walled_room(scene, planning_config)
    field = DistanceField(grid, planning_config, np.array([2.0, 2.0]))
    assert np.isinf(field.at([[12.0, 5.0], [100.0, 100.0]])).all()
    assert field.snap_goal(np.array([12.0, 5.0]), 0.6) is None
    # a goal just inside the inflation snaps onto a reachable cell nearby
    cell = field.snap_goal(np.array([0.2, 5.0]), 0.6)
    assert cell is not None and grid.traversable[cell[0], cell[1]]


def test_walked_length_equals_pointer_jumping_field(scene, planning_config):
    grid = _walled_room(scene, planning_config)
    start_xy = np.array([2.0, 2.0])
    rng = np.random.default_rng(7)
    cells = grid.world_to_cell(rng.uniform(0.5, 9.5, size=(20, 2)))
    walked = [DistanceField(grid, planning_config, start_xy).length_to_cell(c) for c in cells]
    field = DistanceField(grid, planning_config, start_xy)
    full = [field.length_m[r, c] for r, c in cells]
    assert np.allclose(walked, full, equal_nan=True)
    assert np.isfinite(full).sum() >= 15
    # many cells at once (the field) and a few (walked) give the same lengths
    assert np.allclose(DistanceField(grid, planning_config, start_xy).lengths_to_cells(cells),
                       walked, equal_nan=True)
    few = DistanceField(grid, planning_config, start_xy).lengths_to_cells(cells[:3])
    assert np.allclose(few, walked[:3], equal_nan=True)


def test_a_robot_inside_the_inflation_searches_from_every_free_way_out():
    """In a slot of a wall the robot stands on non-traversable cells. The search starts from
    every traversable cell that free space joins to the robot (nearest first), and the path to
    the open floor starts at the robot and is as long as the field says."""
    from gnt_slam.config import PlanningConfig
    from gnt_slam.planning.occupancy import FREE, OCCUPIED, OccupancyGrid
    from gnt_slam.planning.paths import DistanceField, escape_cells

    res = 0.1
    state = np.full((60, 60), FREE, dtype=np.int8)
    state[0, :] = state[-1, :] = state[:, 0] = state[:, -1] = OCCUPIED
    state[28:33, 20] = OCCUPIED  # a wall with a slot the robot stands in ...
    state[20:27, 20] = OCCUPIED
    state[34:41, 20] = OCCUPIED
    state[27:34, 17] = OCCUPIED  # ... and a closed pocket on its left
    state[27, 17:21] = OCCUPIED
    state[33, 17:21] = OCCUPIED
    grid = OccupancyGrid(state, np.zeros(2), res, inflation_m=0.3, lethal_m=0.25)
    config = PlanningConfig()
    start_xy = grid.cell_to_world(np.array([[30, 21]]))[0]  # hugging the slot's wall
    assert not grid.traversable[30, 21]
    sources = escape_cells(grid, config, start_xy)
    assert len(sources) > 1 and grid.traversable[sources[:, 0], sources[:, 1]].all()
    field = DistanceField(grid, config, start_xy)
    far_rc = np.array([30, 45])  # open floor on the right
    assert np.isfinite(field.cost[far_rc[0], far_rc[1]])
    path = field.path_to_cell(far_rc)
    assert np.allclose(path[0], start_xy) and len(path) > 2
    length = field.length_to_cell(far_rc)
    assert length == pytest.approx(float(field.length_m[far_rc[0], far_rc[1]]), rel=1e-6)


def test_snapping_many_goals_at_once_picks_each_goals_own_cell(scene, planning_config):
    """snap_goals against a cell-by-cell reference: the nearest reachable cell within the
    radius, a comfortable one preferred when one lies within half of it; goals off the grid,
    beside walls and in unreachable space included."""
    grid = _walled_room(scene, planning_config)
    field = DistanceField(grid, planning_config, np.array([1.0, 1.0]), limit=60.0)
    radius_m = planning_config.goal_snap_radius_m
    rng = np.random.default_rng(7)
    goals_xy = np.vstack([rng.uniform(-1.0, 11.0, size=(60, 2)),
                          [[5.05, 3.0], [0.1, 0.1], [12.0, 5.0], [9.9, 9.9], [2.0, 2.0],
                           [3.0, 6.05]]])  # on cell edges too

    def reference(goal_xy):
        n = int(np.ceil(radius_m / grid.resolution_m))
        centre = grid.world_to_cell(goal_xy)[0]
        best, best_comfortable = None, None
        for dr in range(-n, n + 1):
            for dc in range(-n, n + 1):
                rc = centre + [dr, dc]
                if not grid.in_bounds(rc[None])[0] or not np.isfinite(field.cost[rc[0], rc[1]]):
                    continue
                gap_m = float(np.hypot(*(grid.cell_to_world(rc[None])[0] - goal_xy)))
                if gap_m > radius_m + 1e-9:
                    continue
                if best is None or gap_m < best[0]:
                    best = (gap_m, rc)
                if (not grid.narrow[rc[0], rc[1]] and gap_m <= 0.5 * radius_m
                        and (best_comfortable is None or gap_m < best_comfortable[0])):
                    best_comfortable = (gap_m, rc)
        pick = best_comfortable or best
        return None if pick is None else pick[1]

    cells, found = field.snap_goals(goals_xy, radius_m)
    for goal_xy, cell, ok in zip(goals_xy, cells, found, strict=True):
        expected = reference(goal_xy)
        assert ok == (expected is not None)
        if ok:
            np.testing.assert_array_equal(cell, expected)
    assert 10 < found.sum() < len(goals_xy)
