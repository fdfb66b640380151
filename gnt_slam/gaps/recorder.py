"""Per-step record of the gap tracker, for figures and notebooks (like filterpy's ``Saver``).

``GapRecorder.record(result, T_map_robot)`` after every ``GapTracker.update``; afterwards
``recorder.steps``, ``recorder.poses``, ``recorder.gaps``, ``recorder.detections`` and
``recorder.events`` are aligned lists, ``track(gap_id)`` gives one gap's history as arrays and
``event_log()`` the JSON-ready event list (the ``gnt_events.jsonl`` line format).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from gnt_slam.gaps.tracker import TrackerResult
from gnt_slam.gaps.types import EventKind, GapDetection, GapEvent, TrackedGap


@dataclass
class GapTrack:
    """The recorded history of one gap id."""

    gap_id: int
    steps: np.ndarray  # (K,)
    means_xy: np.ndarray  # (K, 2)
    covs: np.ndarray  # (K, 2, 2)


@dataclass
class GapRecorder:
    steps: list[int] = field(default_factory=list)
    poses: list[np.ndarray] = field(default_factory=list)  # T_map_robot per step
    gaps: list[list[TrackedGap]] = field(default_factory=list)
    detections: list[list[GapDetection]] = field(default_factory=list)
    events: list[list[GapEvent]] = field(default_factory=list)

    def record(self, result: TrackerResult, T_map_robot: np.ndarray) -> None:
        self.steps.append(result.step)
        self.poses.append(np.array(T_map_robot, dtype=float))
        self.gaps.append(list(result.gaps))
        self.detections.append(list(result.detections))
        self.events.append(list(result.events))

    def __len__(self) -> int:
        return len(self.steps)

    def index_of(self, step: int) -> int:
        return self.steps.index(step)

    @property
    def trajectory_xy(self) -> np.ndarray:
        return np.array([T[:2] for T in self.poses]).reshape(-1, 2)

    def track(self, gap_id: int) -> GapTrack:
        rows = [(s, g) for s, gs in zip(self.steps, self.gaps, strict=True) for g in gs
                if g.id == gap_id]
        return GapTrack(
            gap_id,
            np.array([s for s, _ in rows], dtype=int),
            np.array([g.mean_xy for _, g in rows]).reshape(-1, 2),
            np.array([g.cov for _, g in rows]).reshape(-1, 2, 2),
        )

    def all_events(self) -> list[GapEvent]:
        return [e for es in self.events for e in es]

    def event_counts(self) -> dict[str, int]:
        counts = {k.value: 0 for k in EventKind}
        for e in self.all_events():
            counts[e.kind.value] += 1
        return counts

    def event_log(self) -> list[dict]:
        return [e.to_json() for e in self.all_events()]
