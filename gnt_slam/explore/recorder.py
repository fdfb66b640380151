"""Per-step state of a mission, kept for figures, the GIF and notebooks (like filterpy's Saver)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from gnt_slam.gaps.types import GapDetection, TrackedGap


@dataclass
class StepRecord:
    step: int
    t_s: float
    T_world_robot: np.ndarray
    T_odom_robot: np.ndarray
    T_map_robot: np.ndarray
    coverage: float
    path_length_m: float
    target: str = ""
    goal_xy: np.ndarray | None = None


@dataclass
class Snapshot:
    """A heavier picture of the robot's belief, taken every few steps (GIF frames, notebooks)."""

    step: int
    T_map_robot: np.ndarray
    points_map_xy: np.ndarray
    trajectory_map_xy: np.ndarray
    gaps: list[TrackedGap]
    detections: list[GapDetection]
    tree: dict | None
    target: str
    chased_id: int | None = None


@dataclass
class MissionRecorder:
    snapshot_every: int = 0  # 0: no snapshots
    steps: list[StepRecord] = field(default_factory=list)
    snapshots: list[Snapshot] = field(default_factory=list)

    def wants_snapshot(self, step: int) -> bool:
        return self.snapshot_every > 0 and step % self.snapshot_every == 0

    def array(self, attr: str) -> np.ndarray:
        """Stack one pose attribute over all steps, e.g. ``array("T_world_robot")`` -> (N, 3)."""
        return np.array([getattr(r, attr) for r in self.steps])
