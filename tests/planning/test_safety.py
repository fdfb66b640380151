"""The live-scan check of forward commands (planning/safety.py)."""

import numpy as np
import pytest

from gnt_slam.planning.safety import admissible_command, admissible_speed

RADIUS_M, HORIZON_S, OMEGA_MAX = 0.25, 1.0, 1.2


def _wall_ahead(distance_m: float, half_width_m: float = 1.0) -> np.ndarray:
    y = np.linspace(-half_width_m, half_width_m, 81)
    return np.column_stack([np.full_like(y, distance_m), y])


def _check(v, omega, points):
    return admissible_command(v, omega, points, RADIUS_M, HORIZON_S, OMEGA_MAX)


def test_a_clear_arc_keeps_the_command():
    assert _check(0.5, 0.2, _wall_ahead(3.0)) == (0.5, 0.2, False)


def test_a_wall_beside_a_straight_path_does_not_slow_it():
    x = np.linspace(0.0, 2.0, 81)
    side = np.column_stack([x, np.full_like(x, 0.3)])  # 0.3 m to the left, disc 0.25
    assert _check(0.5, 0.0, side) == (0.5, 0.0, False)


def test_the_robot_slows_to_stop_short_of_a_wall_ahead():
    wall_m = 0.6
    v, omega, blocked = _check(0.5, 0.0, _wall_ahead(wall_m, half_width_m=3.0))
    free_m = wall_m - RADIUS_M  # the disc touches the wall after this much straight travel
    assert not blocked and omega == 0.0
    assert 0.25 <= v < 0.5
    assert v * HORIZON_S <= free_m + 1e-9  # it could stop in time at the admissible speed


def test_a_wall_too_close_to_pass_or_swerve_blocks_the_robot():
    v, omega, blocked = _check(0.5, 0.3, _wall_ahead(0.4, half_width_m=3.0))
    assert blocked and v == 0.0 and omega == 0.3  # turns on the spot toward its path


def test_a_post_ahead_is_passed_on_the_nearest_free_arc():
    post = np.array([[0.48, -0.02], [0.48, 0.0], [0.48, 0.02]])  # a leg: three beams
    v, omega, blocked = _check(0.5, 0.0, post)
    assert not blocked and omega != 0.0 and v >= 0.25
    # the arc chosen keeps its speed when checked again
    assert admissible_speed(v, omega, post, RADIUS_M, HORIZON_S) == pytest.approx(v)


def test_backing_up_and_an_empty_scan_are_not_limited():
    assert _check(-0.1, 0.0, _wall_ahead(0.1)) == (-0.1, 0.0, False)
    assert _check(0.5, 0.0, np.zeros((0, 2))) == (0.5, 0.0, False)


def test_near_a_wall_the_robot_may_move_along_or_away_but_not_closer():
    x = np.linspace(-1.0, 2.0, 121)
    wall = np.column_stack([x, np.full_like(x, 0.22)])  # inside the 0.25 clearance already
    assert _check(0.3, 0.0, wall)[2] is False  # along it
    assert _check(0.3, -0.5, wall)[2] is False  # turning away (to the right)
    v, omega, _ = _check(0.3, 1.2, wall)  # turning into it: another arc of the window
    assert omega < 1.2


def test_near_a_wall_the_robot_does_not_creep_closer_step_by_step():
    """Inside the clearance, an arc that comes only a little nearer than now (within the range
    noise tolerance) passes -- unless it comes below the floor (radius + half the margin):
    repeated, the small steps would bring the robot into the wall."""
    x = np.linspace(-1.0, 2.0, 121)
    wall = np.column_stack([x, np.full_like(x, 0.232)])  # inside the 0.25 clearance already
    creep = (0.15, 0.12)  # bends 9 mm towards the wall over the horizon: to 0.223 m
    assert _check(*creep, wall) == (*creep, False)
    v, omega, blocked = admissible_command(*creep, wall, RADIUS_M, HORIZON_S, OMEGA_MAX,
                                           floor_m=0.225)
    assert not blocked and omega < creep[1]  # another arc of the window, no nearer


def test_a_lone_spurious_return_does_not_stop_the_robot_but_a_surface_does():
    dust = np.array([[0.3, 0.0]])  # one beam's short return, no neighbour (z_short)
    assert _check(0.5, 0.0, dust) == (0.5, 0.0, False)
    wall = _wall_ahead(0.3)  # many beams
    assert _check(0.5, 0.0, wall)[2] is True


def test_two_short_returns_of_a_wall_beside_the_robot_do_not_stop_it_three_do():
    """A place of the arc is blocked by ``min_points`` returns within the clearance (Nav2's
    collision_monitor): range noise puts one or two of a surface's returns short, an obstacle
    is hit by several beams."""
    x = np.linspace(-0.5, 1.0, 61)
    wall = np.column_stack([x, np.full_like(x, 0.26)])  # beside a passage the robot fits
    floor_m = 0.215
    for n_short, stopped in ((2, False), (3, True)):
        noisy = wall.copy()
        noisy[20:20 + n_short, 1] = 0.21  # returns read 5 cm short, under the floor
        along = admissible_command(0.15, 0.0, noisy, RADIUS_M, HORIZON_S, OMEGA_MAX,
                                   floor_m=floor_m, min_points=3)
        assert along[2] is stopped
    # the nearest return alone (min_points = 1) stops it at the first short return
    one_short = wall.copy()
    one_short[20, 1] = 0.21
    assert admissible_command(0.15, 0.0, one_short, RADIUS_M, HORIZON_S, OMEGA_MAX,
                              floor_m=floor_m)[2] is True


def test_a_three_beam_post_and_a_wall_ahead_still_count_with_three_points():
    post = np.array([[0.48, -0.02], [0.48, 0.0], [0.48, 0.02]])
    v, omega, blocked = admissible_command(0.5, 0.0, post, RADIUS_M, HORIZON_S, OMEGA_MAX,
                                           min_points=3)
    assert not blocked and omega != 0.0  # swerves round it as with the nearest return
    assert admissible_command(0.5, 0.0, _wall_ahead(0.3), RADIUS_M, HORIZON_S, OMEGA_MAX,
                              min_points=3)[2] is True
