"""The live-scan check of forward commands (planning/safety.py)."""

import numpy as np
import pytest

from gnt_slam.planning.safety import admissible_command

RADIUS_M, HORIZON_S = 0.25, 1.0


def _wall_ahead(distance_m: float) -> np.ndarray:
    y = np.linspace(-1.0, 1.0, 81)
    return np.column_stack([np.full_like(y, distance_m), y])


def test_a_clear_arc_keeps_the_command():
    assert admissible_command(0.5, 0.2, _wall_ahead(3.0), RADIUS_M, HORIZON_S) == (0.5, 0.2)


@pytest.mark.parametrize("wall_m", [0.4, 0.55, 0.7])
def test_the_robot_can_stop_short_of_a_wall_ahead(wall_m):
    v, omega = admissible_command(0.5, 0.0, _wall_ahead(wall_m), RADIUS_M, HORIZON_S)
    free_m = wall_m - RADIUS_M  # the disc touches the wall after this much straight travel
    assert 0.0 <= v < 0.5
    assert v * HORIZON_S <= free_m + 1e-9  # it could stop in time at the admissible speed
    assert v * HORIZON_S >= free_m - 0.5 * HORIZON_S / 10 - 1e-9  # and not much slower
    assert omega == 0.0


def test_a_blocked_arc_turns_on_the_spot_and_keeps_the_arc_otherwise():
    v, omega = admissible_command(0.5, 0.8, _wall_ahead(0.2), RADIUS_M, HORIZON_S)
    assert v == 0.0 and omega == 0.8
    v, omega = admissible_command(0.5, 0.1, _wall_ahead(0.6), RADIUS_M, HORIZON_S)
    assert 0.0 < v < 0.5 and omega == pytest.approx(0.1 * v / 0.5)  # same curvature


def test_backing_up_and_an_empty_scan_are_not_limited():
    assert admissible_command(-0.1, 0.0, _wall_ahead(0.1), RADIUS_M, HORIZON_S) == (-0.1, 0.0)
    assert admissible_command(0.5, 0.0, np.zeros((0, 2)), RADIUS_M, HORIZON_S) == (0.5, 0.0)


def test_a_wall_beside_a_straight_path_does_not_slow_it():
    x = np.linspace(0.0, 2.0, 81)
    side = np.column_stack([x, np.full_like(x, 0.3)])  # 0.3 m to the left, disc 0.25
    assert admissible_command(0.5, 0.0, side, RADIUS_M, HORIZON_S) == (0.5, 0.0)
