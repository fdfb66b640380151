"""The strategy interface: GNT and frontier exploration are interchangeable behind it."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from gnt_slam.gaps.types import GapEvent, TrackedGap
from gnt_slam.planning.navigator import NavStatus
from gnt_slam.planning.occupancy import OccupancyGrid
from gnt_slam.planning.paths import DistanceField


@dataclass
class DecisionContext:
    """What a strategy may look at: the robot's estimate and its own map, never ground truth."""

    step: int
    T_map_robot: np.ndarray
    grid: OccupancyGrid
    nav_status: NavStatus
    path_cost: Callable[[np.ndarray], np.ndarray]  # xy (N, 2) -> path lengths (N,) [m], inf:
    # unreachable; from the robot's pose at the first decision on this grid (priced once per
    # map, Mission._pricing_pose)
    dist_field: Callable[[], DistanceField]  # Dijkstra field from the robot (lazy, cached)
    is_blacklisted: Callable[[np.ndarray], bool]  # goals the navigator gave up on
    forgive_blacklist: Callable[[], bool] = lambda: False  # one more chance for each (once)
    gaps: list[TrackedGap] = field(default_factory=list)
    events: list[GapEvent] = field(default_factory=list)


@dataclass(frozen=True)
class Decision:
    """``done`` ends the mission: ``complete`` when the strategy's own test of completion holds
    (every GNT leaf primitive, no frontier left), otherwise the robot is stuck."""

    goal_xy: np.ndarray | None
    done: bool = False
    complete: bool = False
    target: str = ""  # human-readable: "gap 12" or "frontier (3.1, 4.0)"


class Strategy(Protocol):
    name: str
    uses_gaps: bool

    def decide(self, ctx: DecisionContext) -> Decision: ...
