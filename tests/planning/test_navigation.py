"""Pure pursuit and the navigator driving a unicycle model integrated here."""

import numpy as np
import pytest

from gnt_slam.planning.controller import PurePursuit, project_on_path
from gnt_slam.planning.navigator import Navigator, NavStatus
from gnt_slam.planning.occupancy import OccupancyGrid

DT_S = 0.2


def _unicycle(T, v_mps, omega_radps, dt_s=DT_S):
    x, y, th = T
    return np.array([x + v_mps * np.cos(th) * dt_s, y + v_mps * np.sin(th) * dt_s,
                     th + omega_radps * dt_s])


def _within_limits(v, omega, robot):
    return 0.0 <= v <= robot.max_speed_mps + 1e-9 and abs(omega) <= robot.max_omega_radps + 1e-9


def test_pure_pursuit_follows_L_path(planning_config, robot_config):
    path_xy = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 4.0]])
    ctrl = PurePursuit(planning_config, robot_config)
    T = np.array([0.0, 0.0, 0.0])
    max_dev_m, speeds = 0.0, []
    for _ in range(300):
        if np.hypot(*(T[:2] - path_xy[-1])) < planning_config.goal_tolerance_m:
            break
        v, omega = ctrl.command(T, path_xy)
        assert _within_limits(v, omega, robot_config)
        speeds.append(v)
        T = _unicycle(T, v, omega)
        max_dev_m = max(max_dev_m, project_on_path(path_xy, T[:2]).distance_to_path_m)
    assert np.hypot(*(T[:2] - path_xy[-1])) < planning_config.goal_tolerance_m
    assert max_dev_m < 0.3
    assert max(speeds) == pytest.approx(robot_config.max_speed_mps)
    assert speeds[-1] < 0.5 * robot_config.max_speed_mps  # slowed down near the goal


def test_pure_pursuit_turns_on_the_spot_when_facing_away(planning_config, robot_config):
    ctrl = PurePursuit(planning_config, robot_config)
    v, omega = ctrl.command(np.array([0.0, 0.0, np.pi]), np.array([[0.0, 0.0], [3.0, 0.0]]))
    assert v == 0.0 and abs(omega) == pytest.approx(robot_config.max_omega_radps)


def _walled_room_grid(scene, planning_config):
    segs = np.vstack([scene.box(0.05, 0.05, 9.95, 9.95), [[5.05, 0.05, 5.05, 7.05]]])
    poses = [(2, 2, 0), (8, 2, 0), (5, 8.5, 0), (2, 8, 0), (8, 8, 0)]
    kfs = scene.keyframes(segs, poses, n_beams=720)
    return OccupancyGrid.from_keyframes(kfs, planning_config, 8.0, 0.2)


def test_navigator_drives_around_wall_to_goal(scene, planning_config, robot_config):
    grid = _walled_room_grid(scene, planning_config)
    nav = Navigator(planning_config, robot_config)
    goal_xy = np.array([8.0, 2.0])
    expected_m = nav.path_cost_from(np.array([2.0, 2.0, 0.0]), grid)(goal_xy)[0]
    nav.set_goal(goal_xy)
    T = np.array([2.0, 2.0, np.pi / 2])
    status, travelled_m, min_clear_m = None, 0.0, np.inf
    for _ in range(500):
        cmd = nav.step(T, grid, DT_S)
        status = cmd.status
        if status != NavStatus.MOVING:
            break
        assert _within_limits(cmd.v_mps, cmd.omega_radps, robot_config)
        T_next = _unicycle(T, cmd.v_mps, cmd.omega_radps)
        travelled_m += np.hypot(*(T_next[:2] - T[:2]))
        T = T_next
        min_clear_m = min(min_clear_m, grid.clearance_at(T[None, :2])[0])
    assert status == NavStatus.REACHED
    assert np.hypot(*(T[:2] - goal_xy)) <= planning_config.goal_tolerance_m
    assert min_clear_m > robot_config.radius_m  # never touched a wall
    assert travelled_m == pytest.approx(expected_m, rel=0.15)
    assert nav.replans == 1  # same grid, robot on the path: planned once
    assert nav.step(T, grid, DT_S).status == NavStatus.REACHED  # goal kept until replaced


def test_navigator_detects_stuck_and_blacklists(scene, planning_config, robot_config):
    grid = _walled_room_grid(scene, planning_config)
    nav = Navigator(planning_config, robot_config)
    goal_xy = np.array([8.0, 2.0])
    nav.set_goal(goal_xy)
    T = np.array([2.0, 2.0, np.pi / 2])  # the robot never moves (blocked)
    statuses = [nav.step(T, grid, DT_S).status for _ in range(80)]
    n_steps = int(np.ceil(planning_config.stuck_time_s / DT_S))
    assert statuses[:n_steps - 1] == [NavStatus.MOVING] * (n_steps - 1)
    assert NavStatus.STUCK in statuses[n_steps - 2:n_steps + 2]
    assert statuses[-1] == NavStatus.IDLE
    assert nav.is_blacklisted(goal_xy + [0.3, 0.0])
    assert not nav.is_blacklisted(goal_xy + [1.0, 0.0])
    nav.set_goal(goal_xy + [0.2, 0.0])  # inside the blacklist radius
    assert nav.step(T, grid, DT_S).status == NavStatus.UNREACHABLE
    assert nav.goals_given_up == 1  # a goal already blacklisted is not given up again


def test_navigator_unreachable_goal_is_blacklisted(scene, planning_config, robot_config):
    grid = _walled_room_grid(scene, planning_config)
    nav = Navigator(planning_config, robot_config)
    T = np.array([2.0, 2.0, 0.0])
    cost = nav.path_cost_from(T, grid)
    far, snapped = cost([[12.0, 5.0], [0.15, 5.0]])
    assert np.isinf(far)
    assert np.isfinite(snapped)  # in the inflation: snapped, still reachable
    nav.set_goal([12.0, 5.0])
    assert nav.step(T, grid, DT_S).status == NavStatus.UNREACHABLE
    assert nav.is_blacklisted([12.0, 5.0]) and nav.goal_xy is None
    assert nav.goals_given_up == 1
    assert nav.step(T, grid, DT_S).status == NavStatus.IDLE


def test_navigator_replans_on_goal_shift_and_new_grid(scene, planning_config, robot_config):
    grid = _walled_room_grid(scene, planning_config)
    nav = Navigator(planning_config, robot_config)
    T = np.array([2.0, 2.0, 0.0])
    nav.set_goal([2.0, 6.0])
    nav.step(T, grid, DT_S)
    nav.set_goal([2.1, 6.0])  # under replan_goal_shift_m: same goal, same path
    nav.step(T, grid, DT_S)
    assert nav.replans == 1
    nav.set_goal([3.0, 6.0])
    nav.step(T, grid, DT_S)
    assert nav.replans == 2 and np.allclose(nav.path_xy[-1], [3.05, 6.05], atol=0.1)
    nav.step(T, _walled_room_grid(scene, planning_config), DT_S)  # a new grid snapshot
    assert nav.replans == 3


def test_navigator_gives_a_goal_up_after_max_bumps_backing_up_is_no_progress(
        scene, planning_config, robot_config):
    """The bumper's recovery (back up, replan) is tried max_bumps_per_goal times, then the
    goal is stuck: replans after a contact do not reset the progress measure."""
    grid = _walled_room_grid(scene, planning_config)
    nav = Navigator(planning_config, robot_config)
    goal_xy = np.array([8.0, 2.0])
    nav.set_goal(goal_xy)
    T = np.array([2.0, 2.0, 0.0])
    statuses = []
    for _ in range(planning_config.max_bumps_per_goal):
        statuses.append(nav.step(T, grid, DT_S).status)
        nav.bumped()  # blocked going forward
        backing = [nav.step(T, grid, DT_S) for _ in range(
            int(round(planning_config.backup_time_s / DT_S)))]
        assert all(c.v_mps < 0.0 for c in backing)
    assert NavStatus.STUCK not in statuses
    assert nav.step(T, grid, DT_S).status == NavStatus.STUCK
    assert nav.is_blacklisted(goal_xy)


def test_the_backup_recovery_does_not_reverse_into_a_wall_of_the_map(
        scene, planning_config, robot_config):
    """The laser looks forward: backing up after a contact is blind but for the map, so the
    recovery stops where the map's wall behind the robot comes within radius + margin, and
    backs away freely from the obstacle in front."""
    grid = _walled_room_grid(scene, planning_config)  # the west wall at x = 0.05 m
    nav = Navigator(planning_config, robot_config)
    nav.set_goal(np.array([8.0, 2.0]))
    T = np.array([0.05 + robot_config.radius_m + planning_config.safety_margin_m + 0.03,
                  2.0, 0.0])  # facing east, the wall 3 cm beyond the safe distance behind
    nav.step(T, grid, DT_S)
    nav.bumped()
    first = nav.step(T, grid, DT_S)
    assert first.v_mps >= 0.0 and nav.bumps == 1
    T_facing_wall = np.array([T[0], 2.0, np.pi])  # the wall ahead: backing away from it
    nav.bumped()
    assert nav.step(T_facing_wall, grid, DT_S).v_mps < 0.0


def test_navigator_oscillation_check_gives_up_a_goal_it_circles_in_one_place(
        scene, planning_config, robot_config):
    """Progress along the path can be gamed by replans; staying within
    oscillation_distance_m of one place for oscillation_timeout_s cannot."""
    config = planning_config.model_copy(update={"stuck_time_s": 1e6})
    grid = _walled_room_grid(scene, config)
    nav = Navigator(config, robot_config)
    nav.set_goal(np.array([8.0, 2.0]))
    n = int(np.ceil(config.oscillation_timeout_s / DT_S))
    statuses = []
    for k in range(n + 2):  # wobble 0.2 m back and forth: never 0.5 m from where it began
        T = np.array([2.0 + 0.2 * (k % 2), 2.0, 0.0])
        statuses.append(nav.step(T, grid, DT_S).status)
    assert statuses[:n - 1] == [NavStatus.MOVING] * (n - 1)
    assert NavStatus.STUCK in statuses[n - 1:]



@pytest.mark.parametrize("limit", [4.0, 40.0])
def test_replan_on_a_cut_field_gives_the_full_fields_path(scene, planning_config,
                                                          robot_config, limit):
    """A goal well inside the cost limit is planned on the cut Dijkstra (its cells settle in
    cost order, so the path is the full field's); a goal beyond it on the full field."""
    grid = _walled_room_grid(scene, planning_config)
    T = np.array([2.0, 2.0, 0.0])
    goal_xy = np.array([8.0, 2.0])  # round the wall
    config = planning_config.model_copy(update={"local_field_cost": limit})
    full = Navigator(config, robot_config).distance_field(T, grid)
    full_rc = full.snap_goal(goal_xy, config.goal_snap_radius_m)
    nav = Navigator(config, robot_config)
    nav.set_goal(goal_xy)
    field, goal_rc = nav._goal_field(T, grid)
    assert full.cost[full_rc[0], full_rc[1]] > 10.0  # 4 m is short of it, 40 m well past it
    assert field.limit == (np.inf if limit == 4.0 else limit)
    np.testing.assert_array_equal(goal_rc, full_rc)
    np.testing.assert_array_equal(field.path_to_cell(goal_rc), full.path_to_cell(full_rc))


def test_path_lengths_carried_to_the_robots_new_position(scene, planning_config, robot_config):
    """Priced from an old pose, carried to the robot's position of now by the heading of each
    path at the start: within a cell of a fresh Dijkstra, where the old lengths are off by the
    robot's displacement for targets ahead and behind; the path round the wall leaves north."""
    grid = _walled_room_grid(scene, planning_config)
    nav = Navigator(planning_config, robot_config)
    old_T, now_xy = np.array([2.0, 2.0, 0.0]), np.array([2.4, 2.0])
    goals_xy = np.array([[4.5, 2.0], [0.6, 2.0], [2.0, 6.0], [8.0, 2.0]])
    fresh = nav.path_cost_from(np.array([*now_xy, 0.0]), grid)(goals_xy)
    stale = nav.path_cost_from(old_T, grid)(goals_xy)
    carried = nav.path_cost_from(old_T, grid, now_xy=now_xy)(goals_xy)
    res_m, moved_m = planning_config.grid_resolution_m, 0.4
    assert np.abs(carried - fresh)[:2].max() <= res_m  # ahead and behind: to the first order
    assert np.abs(stale - fresh)[:2].min() >= 0.3
    # across the motion the 8-neighbour graph's lengths (octile, not Euclidean) differ more
    assert np.abs(carried - fresh).max() <= 0.5 * moved_m + res_m
    assert np.array_equal(nav.path_cost_from(old_T, grid, now_xy=old_T[:2])(goals_xy), stale)
    field = nav.distance_field(old_T, grid)
    cells = grid.world_to_cell(goals_xy)
    heading = field.headings(cells, 1.0)
    assert heading[0] @ [1.0, 0.0] > 0.95 and heading[1] @ [-1.0, 0.0] > 0.95
    assert heading[3][1] > 0.7  # round the divider's far end: away north first
