"""Occupancy grid from synthetic keyframes in analytic rooms."""

from types import SimpleNamespace

import numpy as np

from gnt_slam.planning.grid_builder import GridBuilder
from gnt_slam.planning.occupancy import FREE, OCCUPIED, UNKNOWN, OccupancyGrid


def _room_grid(scene, planning_config, poses=((5.0, 5.0, 0.0),), **kw):
    # walls mid-cell (x = 0.05 ... 9.95) so a wall is one row of cells, not a cell boundary
    kfs = scene.keyframes(scene.box(0.05, 0.05, 9.95, 9.95), poses, **kw)
    return OccupancyGrid.from_keyframes(kfs, planning_config, 8.0, 0.2), kfs


def test_square_room_free_inside_occupied_walls_unknown_outside(scene, planning_config):
    grid, _ = _room_grid(scene, planning_config, n_beams=720)
    rng = np.random.default_rng(0)
    inside_xy = rng.uniform(0.2, 9.8, size=(500, 2))
    assert grid.free_mask(inside_xy).all()
    t = rng.uniform(0.05, 9.95, size=200)
    walls_xy = np.concatenate([np.column_stack([t, np.full_like(t, 0.05)]),
                               np.column_stack([np.full_like(t, 9.95), t])])
    cells = grid.world_to_cell(walls_xy)
    assert (grid.state[cells[:, 0], cells[:, 1]] == OCCUPIED).all()
    outside_xy = np.column_stack([rng.uniform(10.5, 14, 200), rng.uniform(-3, 13, 200)])
    assert not grid.known_mask(outside_xy).any()
    assert set(np.unique(grid.state)) == {UNKNOWN, FREE, OCCUPIED}


def test_max_range_beams_clear_and_nan_beams_do_not(scene, planning_config):
    n = 720
    angles = -np.pi + 2 * np.pi * np.arange(n) / n
    nan_sector = np.abs(angles - np.pi / 2) < 0.3  # looking +y: dropped
    kfs = scene.keyframes(scene.box(-20, -20, 20, 20), [(0.0, 0.0, 0.0)], max_range_m=6.0,
                          n_beams=n, nan_mask=nan_sector)
    grid = OccupancyGrid.from_keyframes(kfs, planning_config, 6.0, 0.2)
    assert not grid.occupied.any()  # nothing within range: no hits at all
    ring_xy = 5.5 * np.column_stack([np.cos(angles), np.sin(angles)])
    open_ring = ~(np.abs(angles - np.pi / 2) < 0.4)
    assert grid.free_mask(ring_xy[open_ring]).all()
    assert not grid.known_mask(ring_xy[np.abs(angles - np.pi / 2) < 0.2]).any()
    far_xy = 6.6 * np.column_stack([np.cos(angles), np.sin(angles)])
    assert not grid.known_mask(far_xy).any()


def test_inflation_uses_robot_radius_plus_margin(scene, planning_config):
    grid, _ = _room_grid(scene, planning_config, n_beams=720)
    inflation_m = 0.2 + planning_config.inflation_margin_m
    lethal_m = 0.2 + planning_config.narrow_passage_margin_m
    assert np.isclose(grid.inflation_m, inflation_m)
    assert np.isclose(grid.lethal_m, lethal_m)
    assert (grid.clearance_m[grid.traversable] > lethal_m).all()
    assert (grid.clearance_m[grid.traversable & ~grid.narrow] > inflation_m).all()
    ys = np.full(9, 5.05)
    lethal_xy = np.column_stack([np.linspace(0.1, 0.2, 9), ys])  # < 0.25 from the x=0.05 wall
    narrow_xy = np.column_stack([np.full(2, 0.35), ys[:2]])  # cell centre 0.3 from the wall
    far_xy = np.column_stack([np.linspace(0.5, 1.0, 9), ys])
    assert not grid.traversable_mask(lethal_xy).any()
    assert grid.traversable_mask(narrow_xy).all()
    assert grid.narrow[tuple(grid.world_to_cell(narrow_xy).T)].all()
    assert grid.traversable_mask(far_xy).all() and not grid.narrow[
        tuple(grid.world_to_cell(far_xy).T)].any()
    assert grid.free_mask(lethal_xy).all()


def test_cell_conversions_round_trip(scene, planning_config):
    grid, _ = _room_grid(scene, planning_config)
    rng = np.random.default_rng(1)
    h, w = grid.shape
    cells = np.column_stack([rng.integers(0, h, 50), rng.integers(0, w, 50)])
    assert np.array_equal(grid.world_to_cell(grid.cell_to_world(cells)), cells)


def test_map_server_rows_top_is_max_y(scene, planning_config):
    grid, _ = _room_grid(scene, planning_config)
    image, res, origin_xy = grid.to_map_server()
    assert image.dtype == np.int8 and set(np.unique(image)) <= {-1, 0, 100}
    assert res == planning_config.grid_resolution_m
    assert np.allclose(origin_xy, grid.origin_xy)
    row, col = grid.world_to_cell([[5.0, 9.5]])[0]
    assert image[grid.shape[0] - 1 - row, col] == grid.state[row, col] == FREE
    assert np.array_equal(image[-1], grid.state[0])


def _fake_mapper(keyframes, rebuilds=0):
    return SimpleNamespace(keyframes=keyframes, stats=SimpleNamespace(map_rebuilds=rebuilds))


def test_builder_incremental_matches_batch_and_grows(scene, planning_config):
    poses = [(1.0 + 0.8 * i, 1.0 + 0.5 * i, 0.3 * i) for i in range(10)]
    kfs = scene.keyframes(scene.box(-1, -1, 18, 12), poses, n_beams=181, fov_rad=np.pi)
    builder = GridBuilder(planning_config, 8.0, 0.2)
    shapes = []
    for k in range(1, len(kfs) + 1):
        grid = builder.update(_fake_mapper(kfs[:k]))
        shapes.append(grid.shape)
    assert builder.full_rebuilds == 0 and builder.n_integrated == len(kfs)
    assert builder.update(_fake_mapper(kfs)) is grid  # nothing new: cached
    batch = OccupancyGrid.from_keyframes(kfs, planning_config, 8.0, 0.2)
    off = np.rint((batch.origin_xy - grid.origin_xy) / grid.resolution_m).astype(int)
    h, w = batch.shape
    assert np.array_equal(grid.state[off[1]:off[1] + h, off[0]:off[0] + w], batch.state)
    assert shapes[-1][1] > shapes[0][1]  # grew along +x


def test_builder_reintegrates_only_moved_keyframes_after_loop_closure(scene, planning_config):
    """A loop closure moved two of three keyframes: taking their old contribution away and
    adding the new one gives the grid built from scratch with the corrected poses."""
    poses = [(3.0, 3.0, 0.0), (6.0, 6.0, 0.0), (4.0, 7.0, 1.0)]
    kfs = scene.keyframes(scene.box(0, 0, 10, 10), poses)
    builder = GridBuilder(planning_config, 8.0, 0.2)
    first = builder.update(_fake_mapper(kfs, rebuilds=0))
    for kf in kfs[:2]:  # the mapper corrected these poses in place
        kf.T_map_robot = kf.T_map_robot + np.array([0.5, 0.0, 0.02])
    second = builder.update(_fake_mapper(kfs, rebuilds=1))
    assert builder.moved_reintegrated == 2 and second.version > first.version
    assert second.free_mask([[10.3, 5.0]])[0] and not first.known_mask([[10.3, 5.0]])[0]
    batch = OccupancyGrid.from_keyframes(kfs, planning_config, 8.0, 0.2)
    off = np.rint((batch.origin_xy - second.origin_xy) / second.resolution_m).astype(int)
    h, w = batch.shape
    mine = second.state[off[1]:off[1] + h, off[0]:off[0] + w]
    assert np.mean(mine != batch.state) < 0.002  # equal but for cell-edge rounding


def _state_room():
    """10 x 6 m at 0.1 m: free room x < 5 m, a 0.6 m thick wall at x 5.0-5.6 m whose inside
    was never seen (unknown, with one missing surface cell), a doorway at y 2.5-3.5 m, and
    unknown space beyond."""
    from gnt_slam.planning.occupancy import FREE, OCCUPIED, UNKNOWN

    state = np.full((60, 100), UNKNOWN, dtype=np.int8)
    state[:, :50] = FREE
    state[:, 50] = OCCUPIED  # the wall's mapped surface ...
    state[:, 55] = OCCUPIED
    state[[0, -1], 50:56] = OCCUPIED
    state[25:35, 50:56] = FREE  # ... with a doorway through it
    state[10, 50] = FREE  # a hole in the surface: the wall's inside shows as a frontier
    state[0, :50] = state[-1, :50] = OCCUPIED
    state[:, 0] = OCCUPIED
    return state


def test_unseen_space_counts_only_where_a_robot_could_get_to():
    from gnt_slam.planning.occupancy import OccupancyGrid

    grid = OccupancyGrid(_state_room(), np.zeros(2), 0.1, 0.3, lethal_m=0.25)
    label = grid.open_label_at(np.array([2.0, 3.0]))
    unseen = grid.unseen_reachable(label)
    assert label > 0
    assert unseen[30, 80]  # beyond the doorway
    assert not unseen[15, 52:55].any()  # inside the wall, behind its hole
    assert not unseen[30, 20]  # known free is not unseen


def test_a_bumper_contact_makes_cells_costly_not_walls(scene, planning_config):
    from gnt_slam.planning.grid_builder import GridBuilder
    from gnt_slam.planning.paths import cost_factor

    class Mapper:
        keyframes = scene.keyframes(scene.box(-3, -3, 3, 3), [(0.0, 0.0, 0.0)], max_range_m=6.0)

        class stats:
            map_rebuilds = 0

    builder = GridBuilder(planning_config, 6.0, 0.2)
    before = builder.update(Mapper())
    assert builder.update(Mapper()) is before  # nothing new: the same snapshot
    builder.add_contact(np.array([0.0, 0.0, 0.0]), forward=True)
    after = builder.update(Mapper())
    assert after is not before and after.version > before.version
    ahead = after.world_to_cell(np.array([[0.25, 0.0]]))[0]
    behind = after.world_to_cell(np.array([[-0.25, 0.0]]))[0]
    assert after.contact[tuple(ahead)] and not after.contact[tuple(behind)]
    assert after.state[tuple(ahead)] == before.state[tuple(ahead)]  # not made a wall
    factor = cost_factor(after, planning_config)
    assert factor[tuple(ahead)] >= 1.0 + planning_config.contact_penalty


def test_builder_layers_kept_in_windows_equal_a_whole_grid_computation(scene, planning_config):
    """The builder recomputes states and clearance only where counts changed (new keyframes,
    moved ones after a loop closure, growth): after every update they equal the computation
    over the whole grid of the same counts, and a from-scratch build of the same keyframes."""
    from gnt_slam.planning.grid_layers import capped_clearance, state_from_counts
    from gnt_slam.planning.paths import cost_factor

    walls = np.vstack([scene.box(-1, -1, 30, 12), [[8, -1, 8, 5], [8, 6, 8, 12]],
                       [[3, 3, 5, 3], [15, 8, 19, 8], [22, 2, 22, 6]]])
    poses = [(0.5 + 0.6 * i, 5.0 + 2.0 * np.sin(0.4 * i), 0.35 * i) for i in range(45)]
    kfs = scene.keyframes(walls, poses, n_beams=181, fov_rad=np.pi)
    builder = GridBuilder(planning_config, 8.0, 0.2)
    rebuilds = 0
    for k in range(1, len(kfs) + 1):
        if k in (20, 35):  # a loop closure moves a few old keyframes a little
            rebuilds += 1
            for kf in kfs[k - 12:k - 6]:
                kf.T_map_robot = kf.T_map_robot + np.array([0.08, -0.05, 0.01])
        grid = builder.update(_fake_mapper(kfs[:k], rebuilds=rebuilds))
        state = state_from_counts(builder._hits, builder._passes, planning_config,
                                  builder._driven)
        assert np.array_equal(grid.state, state), k
        cap_m = builder._layers.cap_m
        clearance = capped_clearance(state == OCCUPIED, grid.resolution_m, cap_m)
        assert np.array_equal(grid.clearance_m, clearance), k
    assert builder._layers.window_updates > builder._layers.full_updates > 0
    assert builder.moved_reintegrated > 0
    # the planning layers equal those of a build from scratch (uncapped clearance)
    batch = OccupancyGrid.from_keyframes(kfs, planning_config, 8.0, 0.2)
    off = np.rint((batch.origin_xy - grid.origin_xy) / grid.resolution_m).astype(int)
    h, w = batch.shape
    window = np.s_[off[1]:off[1] + h, off[0]:off[0] + w]
    assert np.mean(grid.state[window] != batch.state) < 0.002  # cell-edge rounding only
    exact = OccupancyGrid(grid.state, grid.origin_xy, grid.resolution_m, grid.inflation_m,
                          lethal_m=grid.lethal_m, driven=grid.driven)  # uncapped clearance
    assert np.array_equal(grid.driven[window], batch.driven)
    for layer in ("traversable", "narrow", "free", "known"):
        assert np.array_equal(getattr(grid, layer), getattr(exact, layer)), layer
    assert np.array_equal(cost_factor(grid, planning_config), cost_factor(exact, planning_config))


def test_moved_keyframes_wait_in_a_backlog_and_drain_to_the_unbounded_grid(scene, planning_config):
    """With at most two re-integrations per update, a closure that moved six keyframes takes
    three updates (largest shifts first); drained, the grid is the one an unbounded builder
    makes, and the epoch (most of the map moved) changes once, when the grid has caught up."""
    poses = [(2.0 + 0.7 * i, 3.0 + 0.3 * i, 0.2 * i) for i in range(8)]
    kfs = scene.keyframes(scene.box(0, 0, 12, 9), poses, n_beams=181, fov_rad=np.pi)
    bounded = GridBuilder(planning_config.model_copy(update={"max_reintegrated_per_update": 2}),
                          8.0, 0.2)
    unbounded = GridBuilder(planning_config, 8.0, 0.2)
    for builder in (bounded, unbounded):
        builder.update(_fake_mapper(kfs, rebuilds=0))
    for k, kf in enumerate(kfs[:6]):  # the closure: shifts growing with k
        kf.T_map_robot = kf.T_map_robot + np.array([0.05 * (k + 1), 0.0, 0.01])
    expected = unbounded.update(_fake_mapper(kfs, rebuilds=1))
    grids, done = [], []
    for _ in range(4):
        grids.append(bounded.update(_fake_mapper(kfs, rebuilds=1)))
        done.append([bool(np.allclose(bounded._integrated_T[i], kfs[i].T_map_robot))
                     for i in range(6)])
    assert done[0] == [False] * 4 + [True] * 2  # the largest shifts first
    assert done[1] == [False] * 2 + [True] * 4 and all(done[2])
    assert [g.version for g in grids] == [2, 3, 4, 4]  # three batches, then nothing to do
    assert bounded.moved_reintegrated == unbounded.moved_reintegrated == 6
    assert [g.epoch for g in grids] == [0, 0, 1, 1] and expected.epoch == 1
    assert np.array_equal(bounded._hits, unbounded._hits)
    assert np.array_equal(bounded._passes, unbounded._passes)
    assert np.array_equal(grids[-1].state, expected.state)
    assert np.array_equal(grids[-1].clearance_m, expected.clearance_m)


def test_the_doorway_the_robot_drove_through_stays_a_way_back(scene, planning_config):
    """A 0.45 m doorway for a 0.4 m robot: its grid walls sit a quarter metre from the door's
    middle, inside the planner's lethal radius, so a map seen from afar shuts it. The keyframes
    of a robot that drove through keep the cells under its centre free and traversable (and a
    stray return in the door is not a wall there), so the room it came from stays reachable;
    a step longer than ``driven_max_gap_m`` (a relocalisation) is not drawn."""
    from gnt_slam.planning.paths import DistanceField

    door = np.array([[5.05, 0.05, 5.05, 4.775], [5.05, 5.225, 5.05, 9.95]])
    walls = np.vstack([scene.box(0.05, 0.05, 9.95, 9.95), door])
    seen_from_afar = scene.keyframes(walls, [(2.0, 5.0, 0.0), (8.0, 5.0, np.pi)], n_beams=720)
    shut = OccupancyGrid.from_keyframes(seen_from_afar, planning_config, 8.0, 0.2)
    driven = [(2.0 + 0.4 * i, 5.0, 0.0) for i in range(16)]
    kfs = scene.keyframes(walls, driven, n_beams=720)
    kfs[7].points_robot_xy = np.vstack([kfs[7].points_robot_xy, [[0.25, 0.0]]])  # in the door
    opened = OccupancyGrid.from_keyframes(kfs, planning_config, 8.0, 0.2)
    door_rc = opened.world_to_cell(np.array([5.05, 5.0]))[0]
    for grid, reach in ((shut, False), (opened, True)):
        field = DistanceField(grid, planning_config, np.array([2.0, 5.0]))
        far_rc = grid.world_to_cell(np.array([8.0, 5.0]))[0]
        assert np.isfinite(field.cost[tuple(far_rc)]) == reach
    assert opened.state[tuple(door_rc)] == FREE and opened.driven[tuple(door_rc)]
    assert opened.narrow[tuple(door_rc)]  # traversable at the narrow-passage cost
    jumped = [kfs[0], kfs[-1]]  # 6 m apart: no path drawn between them
    assert OccupancyGrid.from_keyframes(jumped, planning_config, 8.0, 0.2).driven.sum() == 2


def test_the_step_between_two_keyframes_is_cleared_in_the_incremental_grid(scene,
                                                                            planning_config):
    """A stray return on the step between two keyframes 1 m apart, which the later keyframe's
    forward-looking beams do not reach back to: the builder's grid, which updates only the
    windows that changed, clears it as the build from scratch does."""
    kfs = scene.keyframes(scene.box(-1, -1, 9, 5), [(2.0, 2.0, 0.0), (3.0, 2.0, 0.0)],
                          n_beams=181, fov_rad=np.pi)
    kfs[0].points_robot_xy = np.vstack([kfs[0].points_robot_xy, np.full((30, 2), [0.15, 0.0])])
    builder = GridBuilder(planning_config, 8.0, 0.2)
    builder.update(_fake_mapper(kfs[:1]))
    stray_rc = builder.grid.world_to_cell(np.array([2.15, 2.0]))[0]
    assert builder.grid.state[tuple(stray_rc)] == OCCUPIED  # one keyframe: a wall for now
    grid = builder.update(_fake_mapper(kfs))
    batch = OccupancyGrid.from_keyframes(kfs, planning_config, 8.0, 0.2)
    batch_rc = batch.world_to_cell(np.array([2.15, 2.0]))[0]
    assert grid.state[tuple(stray_rc)] == batch.state[tuple(batch_rc)] == FREE
    assert grid.traversable[tuple(stray_rc)]


def _joining(planning_config):
    """The configuration with the join on, at Borges & Aldon's worst incidence."""
    return planning_config.model_copy(update={"surface_max_incidence_deg": 10.0})


def _wall_cells(grid, x0_m, x1_m, y_m):
    x = np.arange(x0_m, x1_m, 0.05)
    cells = grid.world_to_cell(np.column_stack([x, np.full_like(x, y_m)]))
    return grid.state[cells[:, 0], cells[:, 1]]


def test_a_wall_seen_at_a_grazing_angle_is_drawn_without_holes(scene, planning_config):
    """A wall 2 m beside the robot, seen to 7.7 m along it with 1 degree beams: its returns
    lie up to half a metre apart, and without the join the cells between them stay unknown
    (holes that join the unknown behind the wall to the free space in front: a frontier along
    the wall). At 15-90 degrees of incidence every pair is on one surface (Borges & Aldon's
    worst incidence: 10 degrees), so the wall is continuous up to its last pair of returns
    (whose chord has no neighbour beyond to run on into)."""
    from gnt_slam.planning.frontiers import frontier_mask

    wall = np.array([[-9.0, 2.05, 9.0, 2.05]])
    kfs = scene.keyframes(wall, [(0.0, 0.0, 0.0)], n_beams=360)
    joined = OccupancyGrid.from_keyframes(kfs, _joining(planning_config), 8.0, 0.2,
                                          range_sigma_m=0.02)
    bare = OccupancyGrid.from_keyframes(
        kfs, planning_config.model_copy(update={"surface_max_incidence_deg": 0.0}), 8.0, 0.2,
        range_sigma_m=0.02)
    assert (_wall_cells(joined, 0.5, 7.1, 2.05) == OCCUPIED).all()
    assert (_wall_cells(bare, 0.5, 7.1, 2.05) == UNKNOWN).sum() >= 10
    for grid, edges in ((joined, False), (bare, True)):
        rows = grid.world_to_cell(np.array([[0.0, 1.55], [0.0, 2.0]]))[:, 0]
        cols = grid.world_to_cell(np.array([[1.0, 0.0], [7.0, 0.0]]))[:, 1]
        in_front = np.s_[rows[0]:rows[1] + 1, cols[0]:cols[1] + 1]
        assert frontier_mask(grid)[in_front].any() == edges


def test_an_opening_a_beam_looked_through_is_not_walled_up(scene, planning_config):
    """A 1 m doorway in that wall, a room behind it: the beams through it return from the room's
    back wall, far behind the returns beside the door, so the surface breaks there and the
    door's cells stay free."""
    walls = np.array([[-9.0, 1.05, 2.0, 1.05], [3.0, 1.05, 9.0, 1.05], [-9.0, 3.05, 9.0, 3.05]])
    kfs = scene.keyframes(walls, [(0.0, 0.0, 0.0)], n_beams=360)
    grid = OccupancyGrid.from_keyframes(kfs, _joining(planning_config), 8.0, 0.2,
                                        range_sigma_m=0.02)
    assert (_wall_cells(grid, 2.2, 2.8, 1.05) == FREE).all()
    assert (_wall_cells(grid, 0.5, 1.8, 1.05) == OCCUPIED).all()
    assert (_wall_cells(grid, 3.2, 5.0, 1.05) == OCCUPIED).all()


def test_a_depth_step_within_the_breakpoint_distance_is_not_walled_up(scene, planning_config):
    """A plate 0.4 m in front of a back wall: past the plate's end the next beam returns from
    the back wall, close enough for the breakpoint distance alone to join the two, which
    would wall up the notch behind the plate's end. The chord turns there (along the plate,
    then back towards the wall), so the pair is not joined."""
    walls = np.array([[3.65, 0.25, 3.65, 2.0], [4.05, -3.0, 4.05, 3.0]])
    kfs = scene.keyframes(walls, [(0.0, 0.0, 0.0)], n_beams=360)
    p = kfs[0].points_robot_xy
    end = p[(np.abs(p[:, 0] - 3.65) < 1e-6)][np.argmin(p[np.abs(p[:, 0] - 3.65) < 1e-6, 1])]
    wall = p[(np.abs(p[:, 0] - 4.05) < 1e-6) & (p[:, 1] < end[1])]
    nxt = wall[np.argmax(wall[:, 1])]  # the back wall's return of the next beam down
    r = float(np.hypot(*end))
    d_max = r * np.sin(np.radians(1.0)) / np.sin(np.radians(9.0)) + 0.06
    assert np.hypot(*(nxt - end)) <= d_max  # the breakpoint distance alone joins them
    grid = OccupancyGrid.from_keyframes(kfs, _joining(planning_config), 8.0, 0.2,
                                        range_sigma_m=0.02)
    notch_rc = grid.world_to_cell(0.5 * (end + nxt).reshape(1, 2))[0]
    assert grid.state[tuple(notch_rc)] != OCCUPIED
