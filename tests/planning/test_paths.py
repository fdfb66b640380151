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

