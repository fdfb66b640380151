"""The rooms of the robot's map, so that the chase can finish the room it is in first.

Holz, Basilico, Amigoni & Behnke ("Evaluating the efficiency of frontier-based exploration
strategies", ISR/ROBOTIK 2010) found that a robot which explores the room it stands in before
it leaves drives less than one that goes to the nearest or best target wherever it lies: the
target left behind in a room costs a return trip later. The tree's version of the rule is the
issue's "finish the branch you are in before crossing the building"; the branch of a building
is a room.

The rooms come from a morphological segmentation of the map's free space (the simplest of
those surveyed by Bormann, Jordan, Hampp & Hägele, "Room segmentation: survey, implementation,
and analysis", ICRA 2016): the traversable cells farther than half a door's width from every
wall fall apart at the doorways into room cores, and every cell belongs to the core nearest to
it. The door width is a building code's, not a world's: a door's clear opening is 0.8-0.9 m
(ISO 21542, DIN 18040), so free space a metre wide or more is a room or a corridor, and an
opening narrower than that parts two of them. A cell with no core anywhere (a map without free
space that wide) is in no room (label 0).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy import ndimage

from gnt_slam.explore.chase import Candidate
from gnt_slam.planning.grid_layers import EIGHT_NEIGHBOURS

DOOR_WIDTH_M = 1.0  # openings narrower than this part two rooms


class RoomMap:
    """The room label (1, 2, ...; 0: none) of every cell of one grid."""

    def __init__(self, grid, door_width_m: float = DOOR_WIDTH_M):
        self.grid = grid
        core = grid.traversable & (grid.clearance_m >= 0.5 * door_width_m)
        cores, n = ndimage.label(core, structure=EIGHT_NEIGHBOURS)
        if n == 0:
            self.labels = np.zeros(grid.shape, dtype=np.int32)
            return
        _, (rows, cols) = ndimage.distance_transform_edt(cores == 0, return_indices=True)
        self.labels = cores[rows, cols]

    def room_of(self, points_xy: np.ndarray) -> np.ndarray:
        """(N,) room labels of points (N, 2) in the map frame; 0 off the grid."""
        cells = self.grid.world_to_cell(np.asarray(points_xy, float).reshape(-1, 2))
        inside = self.grid.in_bounds(cells)
        out = np.zeros(len(cells), dtype=np.int32)
        out[inside] = self.labels[cells[inside, 0], cells[inside, 1]]
        return out


class RoomsOfGrid:
    """The rooms of the latest grid (segmented once per grid version), flagging candidates."""

    def __init__(self) -> None:
        self._key: tuple[int, int] | None = None
        self._rooms: RoomMap | None = None

    def mark(self, grid, robot_xy: np.ndarray, candidates: list[Candidate]) -> list[Candidate]:
        """The candidates, each with ``in_room`` set when its goal lies in the robot's room."""
        if not candidates:
            return candidates
        key = (grid.epoch, grid.version)
        if self._rooms is None or self._key != key:
            self._key, self._rooms = key, RoomMap(grid)
        here = self._rooms.room_of(np.asarray(robot_xy, float)[:2])[0]
        rooms = self._rooms.room_of(np.array([c.goal_xy for c in candidates]))
        return [replace(c, in_room=bool(here and room == here))
                for c, room in zip(candidates, rooms, strict=True)]
