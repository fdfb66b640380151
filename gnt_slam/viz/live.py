"""A live view of a run (``--rrd FILE`` / ``--viewer``) behind one interface, with a do-nothing
view when none is asked for (kiss-icp's ``StubVisualizer``): the loops call it unconditionally
and never ask "is recording on?". ``rerun`` is imported only by :func:`make_live_view` when a
recording is requested, so a run without one pays nothing for it.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import numpy as np

if TYPE_CHECKING:
    from gnt_slam.config import RerunConfig
    from gnt_slam.explore.mission import Mission
    from gnt_slam.io.laser_log import LogScan
    from gnt_slam.planning.occupancy import OccupancyGrid
    from gnt_slam.slam.mappers import KeyframeMapperBase


class LiveView(Protocol):
    """What the explore loop and the log SLAM show while they run."""

    def log_mission_step(self, mission: Mission) -> None:
        """The step the mission has just recorded (``mission.recorder.steps[-1]``)."""

    def log_slam_scan(self, index: int, item: LogScan, slam: KeyframeMapperBase) -> None:
        """Scan ``index`` of a log, after the SLAM has taken it."""

    def log_slam_result(self, index: int, stamps_s: np.ndarray, est_poses: np.ndarray,
                        odom_poses: np.ndarray, slam: KeyframeMapperBase,
                        grid: OccupancyGrid | None) -> None:
        """The log's final per-scan trajectories, map and grid (at scan ``index``)."""

    def close(self) -> None:
        """Flush and close the recording."""


class NullView:
    """The live view when none is asked for: every call does nothing."""

    def log_mission_step(self, mission) -> None:
        pass

    def log_slam_scan(self, index, item, slam) -> None:
        pass

    def log_slam_result(self, index, stamps_s, est_poses, odom_poses, slam, grid) -> None:
        pass

    def close(self) -> None:
        pass


def make_live_view(rrd_path: Path | None, viewer: bool, config: RerunConfig,
                   name: str = "gnt_slam") -> LiveView:
    """A rerun recording to ``rrd_path`` and/or a spawned viewer, or the NullView."""
    if rrd_path is None and not viewer:
        return NullView()
    from gnt_slam.viz.rerun_log import RerunView

    return RerunView(config, rrd_path=rrd_path, spawn_viewer=viewer, name=name)


@contextmanager
def live_closed(live: LiveView) -> Iterator[LiveView]:
    """Close the live view (flush the .rrd) however the run ends."""
    try:
        yield live
    finally:
        live.close()
