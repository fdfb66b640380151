"""Gap data passed from the gap sensor and tracker to the Gap Navigation Tree."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np


class Side(StrEnum):
    """Which side of the tangent point the occluded region lies on, seen from the robot
    looking at the gap (anticlockwise bearing order): L = left, R = right."""

    L = "L"
    R = "R"


class EventKind(StrEnum):
    APPEAR = "appear"
    DISAPPEAR = "disappear"
    SPLIT = "split"
    MERGE = "merge"


@dataclass(frozen=True)
class GapDetection:
    """One depth discontinuity of rho(theta) at this step (map frame)."""

    tangent_xy: np.ndarray  # near side of the discontinuity, map frame [m]
    bearing_rad: float  # bearing of the tangent point, map frame
    side: Side
    depth_m: float  # size of the jump in rho
    far_xy: np.ndarray  # far side of the discontinuity, map frame [m]
    passable: bool = True


@dataclass
class TrackedGap:
    id: int
    mean_xy: np.ndarray  # filter state: tangent point, map frame [m]
    cov: np.ndarray  # 2x2 state covariance [m^2]
    side: Side
    bearing_rad: float  # map-frame bearing from the current pose estimate
    passable: bool = True
    depth_m: float = 0.0


@dataclass(frozen=True)
class GapEvent:
    """``appear(id, neighbours)``, ``disappear(id)``, ``split(id -> id1, id2)``,
    ``merge(id1, id2 -> id)``. ``before`` are the ids that end, ``after`` those that begin."""

    kind: EventKind
    step: int
    before: tuple[int, ...] = ()
    after: tuple[int, ...] = ()
    neighbours: tuple[int | None, int | None] = (None, None)  # appear: sensor-order neighbours
    extra: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        return {
            "step": self.step,
            "kind": self.kind.value,
            "before": list(self.before),
            "after": list(self.after),
            "neighbours": list(self.neighbours),
        }
