"""Grids shared by the exploration tests."""

import numpy as np
import pytest

from gnt_slam.planning.occupancy import FREE, OCCUPIED, UNKNOWN, OccupancyGrid

RES_M = 0.1


def room_grid(with_pocket: bool = True) -> OccupancyGrid:
    """A seen 6 x 4 m walled room (x 1-7, y 1-5); with_pocket: through a 1.2 m opening in its
    top wall (x 2.9-4.1), an unseen 3 x 2 m pocket (x 2-5, y 5-7) walled on its other sides.
    Outside the walls: unknown. 10 cm cells, inflation 0.3 m."""
    state = np.full((90, 90), UNKNOWN, dtype=np.int8)
    state[9:52, 9:72] = OCCUPIED
    state[10:50, 10:70] = FREE
    if with_pocket:
        state[49:72, 19:52] = OCCUPIED  # the pocket's walls ...
        state[50:70, 20:50] = UNKNOWN  # ... round its unseen inside
        state[49:51, 29:41] = UNKNOWN  # the opening
    return OccupancyGrid(state, np.zeros(2), RES_M, 0.3)


@pytest.fixture
def walled_room():
    """``room_grid`` as a fixture: walled_room(with_pocket) -> OccupancyGrid."""
    return room_grid
